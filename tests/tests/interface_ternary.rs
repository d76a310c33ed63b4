//! The interface tool on the hand-written twin of the reference model
//! (`onsager_tests::hand::dissolutive_wetting`, spec §2, Table 1) through
//! `Model<1>`, against independent derivations:
//!
//! - the common tangent of ideal solutions in closed form: at a vertex
//!   `f^α = Σ_k x_k G_k^α + RT Σ_k x_k ln x_k` (per mole), and equal
//!   potentials and grand potentials give `x_k^α = a_k exp(−G_k^α/RT)` with
//!   `a_k = exp(M_k/RT)` (`M_k` the chemical potentials) and `Σ_k x_k^α = 1`: a
//!   linear system for the `a_k`;
//! - σ of a pair whose path stays on its binary edge by quadrature of
//!   `σ = ∫₀¹ sqrt(2κ ω(φ)) dφ`, where at fixed μ the composition minimum of an
//!   ideal mixture is closed-form: `min_x Σ x_k c_k + RT Σ x_k ln x_k =
//!   −RT ln Σ_k exp(−c_k/RT)`;
//! - the §7 estimates from the Table 1 numbers, and the Neumann angles' sum 360°.

#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

use onsager_runtime::interface::{
    interfaces_report, sigma_study, solve_equilibrium, Equilibrium, EquilibriumOptions,
    EquilibriumStart, InterfaceError, InterfaceOptions, ProfileOptions,
};
use onsager_runtime::model::Model;
use onsager_tests::hand::dissolutive_wetting::HandDissolutiveWetting;

/// The reference model with Table 1's parameters, seen in one dimension.
struct Reference(HandDissolutiveWetting);

fn reference() -> Reference {
    Reference(HandDissolutiveWetting::default())
}

/// The phase interpolation P(p) = p³(10 − 15p + 6p²).
fn interp(p: f64) -> f64 {
    p * p * p * (10.0 - 15.0 * p + 6.0 * p * p)
}

impl Reference {
    /// The model as the interface tool takes it.
    fn model(&self) -> &dyn Model<1> {
        &self.0
    }
    fn get(&self, name: &str) -> f64 {
        self.model()
            .param(name)
            .unwrap_or_else(|| panic!("the reference model has no parameter {name}"))
    }
    /// °G_k^i for phase i ∈ {L, S, V}, species k ∈ {A, B, C}.
    fn g0(&self, phase: usize, species: usize) -> f64 {
        let (i, k) = (["L", "S", "V"][phase], ["A", "B", "C"][species]);
        self.get(&format!("G_{k}_{i}"))
    }
    fn rt(&self) -> f64 {
        self.get("R") * self.get("T")
    }
    /// Phase weights (w_L, w_S, w_V) of the ideal solutions.
    fn weights(phl: f64, phs: f64) -> [f64; 3] {
        let (pl, ps) = (interp(phl), interp(phs));
        [pl, ps, 1.0 - pl - ps]
    }
    fn barrier(&self, phl: f64, phs: f64) -> f64 {
        let phv = 1.0 - phl - phs;
        self.get("W_LS") * phl * phl * phs * phs
            + self.get("W_LV") * phl * phl * phv * phv
            + self.get("W_SV") * phs * phs * phv * phv
            + self.get("W_LSV") * phl * phl * phs * phs * phv * phv
    }
}

/// Solve the 3 × 3 (or smaller) dense system by Gaussian elimination.
fn gauss(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().partial_cmp(&a[j][c].abs()).unwrap())
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        x[c] = (b[c] - (c + 1..n).map(|k| a[c][k] * x[k]).sum::<f64>()) / a[c][c];
    }
    x
}

/// The closed-form three-phase common tangent: per phase index (L, S, V) the
/// mole fractions (A, B, C), μ_A, μ_B per volume, and ω per volume.
fn analytic_three_phase(m: &Reference) -> ([[f64; 3]; 3], [f64; 2], f64) {
    let rt = m.rt();
    let b = |i: usize, k: usize| (-m.g0(i, k) / rt).exp();
    let a = gauss(
        (0..3).map(|i| (0..3).map(|k| b(i, k)).collect()).collect(),
        vec![1.0; 3],
    );
    assert!(
        a.iter().all(|&v| v > 0.0),
        "no three-phase equilibrium: {a:?}"
    );
    let mut x = [[0.0; 3]; 3];
    for i in 0..3 {
        for k in 0..3 {
            x[i][k] = a[k] * b(i, k);
        }
    }
    let vm = m.get("V_m");
    let mu = [rt * (a[0] / a[2]).ln() / vm, rt * (a[1] / a[2]).ln() / vm];
    (x, mu, rt * a[2].ln() / vm)
}

fn composition(eq: &Equilibrium, phase: &str) -> [f64; 3] {
    let sp = &eq.species[eq.index(phase).unwrap()];
    let get = |n: &str| sp.iter().find(|(k, _)| k == n).unwrap().1;
    [get("x_A"), get("x_B"), get("x_C")]
}

#[test]
fn three_phase_equilibrium_matches_the_closed_form_from_every_start() {
    let m = reference();
    let (x, mu, omega) = analytic_three_phase(&m);
    for start in [EquilibriumStart::PhaseMinima, EquilibriumStart::Centroid] {
        let opts = EquilibriumOptions {
            start: start.clone(),
            ..Default::default()
        };
        let eq = solve_equilibrium(m.model(), &opts).unwrap();
        assert_eq!(eq.phases, vec!["V", "L", "S"]);
        for (i, name) in ["L", "S", "V"].iter().enumerate() {
            let got = composition(&eq, name);
            for k in 0..3 {
                assert!(
                    (got[k] - x[i][k]).abs() <= 1e-10 * x[i][k].max(1e-3),
                    "{start:?} phase {name} species {k}: {} vs {}",
                    got[k],
                    x[i][k]
                );
            }
        }
        for j in 0..2 {
            assert!((eq.mu[j] - mu[j]).abs() <= 1e-9 * mu[j].abs().max(1e6));
        }
        assert!((eq.omega - omega).abs() <= 1e-9 * omega.abs());
    }
}

/// Two phases of a ternary leave one degree of freedom: with μ_A fixed, the
/// tangent is `a_A = a_C e^{V_m μ_A/RT}` and `Σ_k a_k b_k^α = 1` for α = L, S.
#[test]
fn two_phase_tie_line_at_fixed_potential_matches_the_closed_form() {
    let m = reference();
    let rt = m.rt();
    let vm = m.get("V_m");
    for mu_a in [-2.0e8, 0.0, 3.0e8] {
        let e_a = (vm * mu_a / rt).exp();
        let b = |i: usize, k: usize| (-m.g0(i, k) / rt).exp();
        // Unknowns (a_B, a_C).
        let sol = gauss(
            (0..2)
                .map(|i| vec![b(i, 1), e_a * b(i, 0) + b(i, 2)])
                .collect(),
            vec![1.0; 2],
        );
        let a = [sol[1] * e_a, sol[0], sol[1]];
        let opts = EquilibriumOptions {
            phases: vec!["L".into(), "S".into()],
            fixed_potentials: vec![("x_A".into(), mu_a)],
            ..Default::default()
        };
        let eq = solve_equilibrium(m.model(), &opts).unwrap();
        assert_eq!(eq.mu[0], mu_a);
        for (i, name) in ["L", "S"].iter().enumerate() {
            let got = composition(&eq, name);
            for k in 0..3 {
                let want = a[k] * b(i, k);
                assert!(
                    (got[k] - want).abs() <= 1e-10 * want.max(1e-3),
                    "μ_A = {mu_a:e}, phase {name}, species {k}: {} vs {want}",
                    got[k]
                );
            }
        }
    }
}

/// A start outside the domain (a negative mole fraction under `ln`) is refused
/// by name when the model checks its domain, instead of iterating on NaN.
#[test]
fn start_outside_the_domain_is_refused() {
    let m = reference();
    let opts = EquilibriumOptions {
        start: EquilibriumStart::Given {
            compositions: vec![vec![0.5, 0.6]; 3],
            mu: vec![0.0; 2],
        },
        ..Default::default()
    };
    match solve_equilibrium(m.model(), &opts) {
        Err(InterfaceError::BadOption(msg)) => assert!(msg.contains("outside"), "{msg}"),
        other => panic!("expected a domain error, got {other:?}"),
    }
}

#[test]
fn phase_rule_violations_are_named() {
    let m = reference();
    let too_few = EquilibriumOptions {
        phases: vec!["L".into(), "S".into()],
        ..Default::default()
    };
    match solve_equilibrium(m.model(), &too_few) {
        Err(InterfaceError::BadOption(msg)) => assert!(msg.contains("degree"), "{msg}"),
        other => panic!("expected a phase-rule error, got {other:?}"),
    }
}

/// ω(s) − ω_eq per volume on the edge between phases `i` and `j` at fraction
/// `s` of phase `j`, with the closed-form composition minimum.
fn edge_omega(m: &Reference, i: usize, j: usize, s: f64, mu: [f64; 2], omega: f64) -> f64 {
    let mut ph = [0.0; 3];
    ph[i] = 1.0 - s;
    ph[j] = s;
    let (phl, phs) = (ph[0], ph[1]);
    let w = Reference::weights(phl, phs);
    let vm = m.get("V_m");
    let rt = m.rt();
    let mu_mol = [vm * mu[0], vm * mu[1], 0.0];
    let sum: f64 = (0..3)
        .map(|k| {
            let c = (0..3).map(|p| w[p] * m.g0(p, k)).sum::<f64>() - mu_mol[k];
            (-c / rt).exp()
        })
        .sum();
    (-rt * sum.ln() + m.barrier(phl, phs)) / vm - omega
}

fn simpson(
    f: &dyn Fn(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    tol: f64,
    depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (f(0.5 * (a + m)), f(0.5 * (m + b)));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    let left = (m - a) / 6.0 * (fa + 4.0 * lm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * rm + fb);
    if depth == 0 || (left + right - whole).abs() <= 15.0 * tol {
        left + right + (left + right - whole) / 15.0
    } else {
        simpson(f, a, m, fa, lm, fm, 0.5 * tol, depth - 1)
            + simpson(f, m, b, fm, rm, fb, 0.5 * tol, depth - 1)
    }
}

fn edge_sigma(
    m: &Reference,
    i: usize,
    j: usize,
    kappa: f64,
    eq: &([[f64; 3]; 3], [f64; 2], f64),
) -> f64 {
    let f = |s: f64| (2.0 * kappa * edge_omega(m, i, j, s, eq.1, eq.2).max(0.0)).sqrt();
    simpson(&f, 0.0, 1.0, f(0.0), f(0.5), f(1.0), 1e-12 * f(0.5), 40)
}

/// With Table 1 (W_LSV = 0) the third phase adsorbs at every interface: moving
/// off the LS edge by φ_V = δ lowers `W_LS φ_L² φ_S²` linearly in δ (by
/// `W_LS δ/4` at the centre), so no pair's free path stays on its edge (see
/// the next test). Constrained to the edge, the relaxed σ must equal the
/// quadrature along it.
#[test]
fn binary_edge_sigma_matches_direct_quadrature() {
    let m = reference();
    let eq = solve_equilibrium(m.model(), &EquilibriumOptions::default()).unwrap();
    let analytic = analytic_three_phase(&m);
    let e = |n: &str| m.get(n);
    // (pair, phase indices in (L, S, V), κ of the edge).
    let cases = [
        ("L", "S", 0, 1, e("eps_L2") + e("eps_S2")),
        ("L", "V", 0, 2, e("eps_L2") + e("eps_V2")),
        ("S", "V", 1, 2, e("eps_S2") + e("eps_V2")),
    ];
    let opts = ProfileOptions {
        binary_edge: true,
        ..Default::default()
    };
    for (a, b, i, j, kappa) in cases {
        let (study, prof) = sigma_study(m.model(), &eq, a, b, &opts).unwrap();
        let quad = edge_sigma(&m, i, j, kappa, &analytic);
        eprintln!(
            "{a}{b} on the edge: σ levels {:?}, order {:?}, extrapolated {:.9e}, quadrature {quad:.9e}, steps {}, explicit-equivalent steps {:.0}",
            study.levels.iter().map(|l| l.sigma).collect::<Vec<_>>(),
            study.observed_order,
            study.sigma,
            study.implicit_steps,
            study.explicit_steps_equivalent
        );
        assert!(
            prof.third_phase_max < 1e-12,
            "{a}{b} leaves its edge: {}",
            prof.third_phase_max
        );
        assert!(
            ((study.sigma - quad) / quad).abs() < 1e-4,
            "{a}{b}: {} vs {quad}",
            study.sigma
        );
    }
}

/// Off the edge the relaxed path is a minimiser over a larger set than the
/// edge's, so its σ is below the edge quadrature; and it does not depend on the
/// seed or the amplitude of the perturbation that let it leave the edge.
#[test]
fn off_edge_path_lowers_sigma_and_is_seed_independent() {
    let m = reference();
    let eq = solve_equilibrium(m.model(), &EquilibriumOptions::default()).unwrap();
    let analytic = analytic_three_phase(&m);
    let kappa = m.get("eps_L2") + m.get("eps_S2");
    let quad = edge_sigma(&m, 0, 1, kappa, &analytic);
    let mut results = Vec::new();
    for (seed, amplitude) in [(7, 1e-3), (11, 1e-2)] {
        let opts = ProfileOptions {
            seed,
            perturbation: amplitude,
            levels: 2,
            ..Default::default()
        };
        let (study, _) = sigma_study(m.model(), &eq, "L", "S", &opts).unwrap();
        eprintln!(
            "LS seed {seed}: σ {:.9e} (edge {quad:.9e}), V max {:.4e}",
            study.sigma, study.third_phase_max
        );
        assert!(study.third_phase_max > 1e-2);
        assert!(
            study.sigma < quad * (1.0 - 1e-3),
            "{} vs edge {quad}",
            study.sigma
        );
        results.push((study.sigma, study.third_phase_max));
    }
    assert!(
        ((results[0].0 - results[1].0) / results[0].0).abs() < 1e-8,
        "{results:?}"
    );
    assert!((results[0].1 - results[1].1).abs() < 1e-6, "{results:?}");
}

#[test]
fn report_has_the_estimates_angles_and_time_scales() {
    let m = reference();
    let opts = InterfaceOptions::default();
    let rep = interfaces_report(m.model(), &opts).unwrap();
    let json = serde_json::to_value(&rep).unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&json).unwrap());
    for key in [
        "equilibrium",
        "sigma",
        "sigma_estimate",
        "delta_estimate",
        "diffusivity",
        "k_coeff",
        "angles",
        "t_c",
        "t_d",
    ] {
        assert!(json.get(key).is_some(), "missing key {key}");
    }
    let e = |n: &str| m.get(n);
    let vm = e("V_m");
    for (pair, w, a, b) in [
        ("LS", "W_LS", "eps_L2", "eps_S2"),
        ("LV", "W_LV", "eps_L2", "eps_V2"),
        ("SV", "W_SV", "eps_S2", "eps_V2"),
    ] {
        let s = 0.25 * (e(w) * (e(a) + e(b)) / vm).sqrt();
        let d = 2.0 * (vm * (e(a) + e(b)) / e(w)).sqrt();
        assert!((rep.sigma_estimate[pair] - s).abs() <= 1e-14 * s);
        assert!((rep.delta_estimate[pair] - d).abs() <= 1e-14 * d);
        let k = vm / (3.0 * e("R") * e("M_phiL") * d);
        assert!((rep.k_coeff[pair] - k).abs() <= 1e-12 * k);
    }
    // D_L = 2.67e-13 · 8.31 · 450 = 9.98e-10 m²/s (the paper's base D_L ≈ 1e-9).
    assert!((rep.diffusivity["L"] - 2.67e-13 * 8.31 * 450.0).abs() < 1e-22);
    assert!((rep.diffusivity["S"] - 1e-3 * rep.diffusivity["L"]).abs() < 1e-24);
    let r0 = opts.drop_radius;
    let t_d = rep.t_d.unwrap();
    assert!((t_d - r0 * r0 / rep.diffusivity["L"]).abs() <= 1e-14 * t_d);
    assert!(rep.not_estimated.is_empty(), "{:?}", rep.not_estimated);
    if let Some(lv) = rep.sigma.get("LV") {
        let tc = rep.t_c.unwrap();
        assert!((tc - e("eta_L") * r0 / lv).abs() <= 1e-14 * tc);
    }
    // Off the edge too, a 1D equilibrium has g = ω − ω_eq pointwise (the first
    // integral), so σ's two parts agree up to the discretisation, at O(h²).
    for (pair, study) in &rep.convergence {
        let d: Vec<f64> = study
            .levels
            .iter()
            .map(|l| l.equipartition_defect.abs())
            .collect();
        eprintln!(
            "{pair}: equipartition defects {d:?}, min phase {:.3e}",
            study.phase_min
        );
        assert!(d[2] < 1e-3 && d[2] < 0.3 * d[0], "{pair}: {d:?}");
    }
    // Angles: either finite, or absent with a reason; never clamped.
    let a = &rep.angles;
    for (key, v) in [
        ("young", a.young),
        ("neumann_L", a.neumann_L),
        ("neumann_S", a.neumann_S),
        ("neumann_V", a.neumann_V),
    ] {
        match v {
            Some(d) => {
                let c = a.cosine[key];
                assert!((-1.0..=1.0).contains(&c));
                assert!((d.to_radians().cos() - c).abs() < 1e-12);
            }
            None => assert!(a.reason.contains_key(key), "{key} absent without a reason"),
        }
    }
    // A Neumann triangle's three angles close the full turn.
    if let (Some(l), Some(s), Some(v)) = (a.neumann_L, a.neumann_S, a.neumann_V) {
        assert!((l + s + v - 360.0).abs() < 1e-9, "{l} + {s} + {v}");
    }
}

#[test]
fn a_missing_parameter_leaves_out_its_estimates_with_the_reason() {
    let m = reference();
    let mut opts = InterfaceOptions::default();
    opts.params.molar_volume = "Vm".into();
    let rep = interfaces_report(m.model(), &opts).unwrap();
    // σ from the profiles needs no parameter; the V_m estimates are left out, named.
    assert_eq!(rep.sigma.len(), 3, "{:?}", rep.sigma_failure);
    assert!(rep.sigma_estimate.is_empty() && rep.k_coeff.is_empty());
    let why = &rep.not_estimated["sigma_estimate LV"];
    assert!(
        why.contains("no parameter `Vm`") && why.contains("V_m"),
        "{why}"
    );
    assert!(rep.peclet.pe_phi.is_none());
    assert!(rep.not_estimated["peclet pe_phi"].contains("Vm"));
    // What needs no V_m is still there.
    assert!(rep.t_c.is_some() && rep.t_d.is_some() && rep.diffusivity.len() == 3);
    // Unmapped: every estimate out, each reason naming its role and the flag.
    opts.params = onsager_runtime::interface::ParameterMap::unmapped();
    let rep = interfaces_report(m.model(), &opts).unwrap();
    assert_eq!(rep.sigma.len(), 3);
    assert!(rep.t_c.is_none() && rep.t_d.is_none() && rep.diffusivity.is_empty());
    assert!(rep.not_estimated["diffusivity L"].contains("--param-map M_x.L=NAME"));
    assert!(rep.angles.reason["young"].contains("--param-map liquid=PHASE"));
}
