//! `interfaces_report` on the workspace's reference models through `Model<1>`
//! with the default parameter map (the `model!` declaration's names): the
//! hand-written `HandDissolutiveWetting` of `onsager-tests`, and the generated
//! `dissolutive-wetting` of the models registry once it has a 1D form there.
//!
//! Independent checks: the common tangent of three ideal solutions in closed
//! form (`x_k^α = a_k exp(−°G_k^α/RT)`, `Σ_k x_k^α = 1`, a 3 × 3 linear system
//! for the `a_k`); σ of the edge-constrained LV profile against the quadrature
//! `∫₀¹ sqrt(2κ ω(φ)) dφ` with the closed-form composition minimum
//! `−RT ln Σ_k exp(−(g_k(φ) − V_m μ_k)/RT)`; the §7 estimates from the
//! parameters; the Neumann angles' sum 360°.

#![allow(clippy::needless_range_loop)]

use onsager_runtime::interface::{
    interfaces_report, sigma_study, InterfaceOptions, ProfileOptions,
};
use onsager_runtime::Model;
use onsager_tests::hand::dissolutive_wetting::HandDissolutiveWetting;

/// The hand-written model, and the generated one from the models registry once
/// it is registered with a 1D form.
fn reference_models() -> Vec<(&'static str, Box<dyn Model<1>>)> {
    let mut models: Vec<(&'static str, Box<dyn Model<1>>)> =
        vec![("hand", Box::new(HandDissolutiveWetting::default()))];
    if let Some(new_1d) = onsager_models::find("dissolutive-wetting").and_then(|e| e.new_1d) {
        models.push(("generated", new_1d()));
    }
    models
}

const PHASES: [&str; 3] = ["L", "S", "V"];
const SPECIES: [&str; 3] = ["A", "B", "C"];

fn p(m: &dyn Model<1>, name: &str) -> f64 {
    m.param(name)
        .unwrap_or_else(|| panic!("the reference model has no parameter {name}"))
}

fn g0(m: &dyn Model<1>, phase: usize, species: usize) -> f64 {
    p(m, &format!("G_{}_{}", SPECIES[species], PHASES[phase]))
}

fn gauss3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for c in 0..3 {
        let piv = (c..3)
            .max_by(|&i, &j| a[i][c].abs().partial_cmp(&a[j][c].abs()).unwrap())
            .unwrap();
        a.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            for k in c..3 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for c in (0..3).rev() {
        x[c] = (b[c] - (c + 1..3).map(|k| a[c][k] * x[k]).sum::<f64>()) / a[c][c];
    }
    x
}

/// Closed-form three-phase tangent: mole fractions per phase (L, S, V),
/// μ_A, μ_B per volume and ω per volume.
fn closed_form(m: &dyn Model<1>) -> ([[f64; 3]; 3], [f64; 2], f64) {
    let rt = p(m, "R") * p(m, "T");
    let vm = p(m, "V_m");
    let mut b = [[0.0; 3]; 3];
    for (i, row) in b.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = (-g0(m, i, k) / rt).exp();
        }
    }
    let a = gauss3(b, [1.0; 3]);
    let mut x = [[0.0; 3]; 3];
    for i in 0..3 {
        for k in 0..3 {
            x[i][k] = a[k] * b[i][k];
        }
    }
    (
        x,
        [rt * (a[0] / a[2]).ln() / vm, rt * (a[1] / a[2]).ln() / vm],
        rt * a[2].ln() / vm,
    )
}

fn interp(q: f64) -> f64 {
    q * q * q * (10.0 - 15.0 * q + 6.0 * q * q)
}

/// Excess grand potential per volume on the LV edge at phi_V = s.
fn lv_edge_omega(m: &dyn Model<1>, s: f64, mu: [f64; 2], omega: f64) -> f64 {
    let (phl, phv) = (1.0 - s, s);
    let w = [interp(phl), 0.0, 1.0 - interp(phl)];
    let rt = p(m, "R") * p(m, "T");
    let vm = p(m, "V_m");
    let mu_mol = [vm * mu[0], vm * mu[1], 0.0];
    let sum: f64 = (0..3)
        .map(|k| {
            let c = (0..3).map(|i| w[i] * g0(m, i, k)).sum::<f64>() - mu_mol[k];
            (-c / rt).exp()
        })
        .sum();
    (-rt * sum.ln() + p(m, "W_LV") * phl * phl * phv * phv) / vm - omega
}

fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, fa: f64, fm: f64, fb: f64, tol: f64) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (f(0.5 * (a + m)), f(0.5 * (m + b)));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    let left = (m - a) / 6.0 * (fa + 4.0 * lm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * rm + fb);
    if (left + right - whole).abs() <= 15.0 * tol || b - a < 1e-9 {
        left + right + (left + right - whole) / 15.0
    } else {
        simpson(f, a, m, fa, lm, fm, 0.5 * tol) + simpson(f, m, b, fm, rm, fb, 0.5 * tol)
    }
}

#[test]
fn reference_model_interfaces() {
    let mut sigmas = Vec::new();
    for (label, model) in reference_models() {
        let m = model.as_ref();
        let opts = InterfaceOptions::default();
        eprintln!("interfaces of the {label} reference model");
        let rep = interfaces_report(m, &opts).unwrap_or_else(|e| panic!("{label}: {e}"));
        let json = serde_json::to_value(&rep).unwrap();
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
            assert!(json.get(key).is_some(), "{label}: missing key {key}");
        }

        let (x, mu, omega) = closed_form(m);
        for (i, phase) in PHASES.iter().enumerate() {
            for (k, s) in SPECIES.iter().enumerate() {
                let got = rep.equilibrium[*phase][&format!("x_{s}")];
                assert!(
                    (got - x[i][k]).abs() <= 1e-10 * x[i][k].max(1e-3),
                    "{label}: x_{s} in {phase}: {got} vs {}",
                    x[i][k]
                );
            }
        }
        assert!((rep.grand_potential - omega).abs() <= 1e-9 * omega.abs());

        // Every pair converged, with order 2 in h.
        for pair in ["LS", "LV", "SV"] {
            let study = &rep.convergence[pair];
            let order = study.observed_order.expect("monotone convergence");
            assert!((order - 2.0).abs() < 0.2, "{label} {pair}: order {order}");
            assert!(rep.sigma[pair] > 0.0);
        }
        // σ_ij estimate and δ_ij estimate from the parameters.
        let vm = p(m, "V_m");
        for (pair, a, b) in [("LS", "L", "S"), ("LV", "L", "V"), ("SV", "S", "V")] {
            let w = p(m, &format!("W_{pair}"));
            let e = p(m, &format!("eps_{a}2")) + p(m, &format!("eps_{b}2"));
            let s = 0.25 * (w * e / vm).sqrt();
            assert!((rep.sigma_estimate[pair] - s).abs() <= 1e-14 * s);
            let d = 2.0 * (vm * e / w).sqrt();
            assert!((rep.delta_estimate[pair] - d).abs() <= 1e-14 * d);
        }
        let a = &rep.angles;
        if let (Some(l), Some(s), Some(v)) = (a.neumann_L, a.neumann_S, a.neumann_V) {
            assert!((l + s + v - 360.0).abs() < 1e-9, "{label}: {l} + {s} + {v}");
        }

        // The LV profile held on its edge against the edge quadrature.
        let eq = onsager_runtime::interface::solve_equilibrium(m, &opts.equilibrium).unwrap();
        let edge = ProfileOptions {
            binary_edge: true,
            ..Default::default()
        };
        let (study, _) = sigma_study(m, &eq, "L", "V", &edge).unwrap();
        let kappa = p(m, "eps_L2") + p(m, "eps_V2");
        let f = |s: f64| (2.0 * kappa * lv_edge_omega(m, s, mu, omega).max(0.0)).sqrt();
        let quad = simpson(&f, 0.0, 1.0, f(0.0), f(0.5), f(1.0), 1e-12 * f(0.5));
        assert!(
            ((study.sigma - quad) / quad).abs() < 1e-4,
            "{label}: edge σ_LV {} vs quadrature {quad}",
            study.sigma
        );
        // The free LV path may leave the edge, and then only lowers σ.
        assert!(rep.sigma["LV"] <= study.sigma * (1.0 + 1e-9));
        sigmas.push((label, rep.sigma.clone()));
    }
    // Generated and hand-written kernels of the same maths give the same σ.
    for (label, s) in &sigmas[1..] {
        for (pair, v) in s {
            let h = sigmas[0].1[pair];
            assert!(
                ((v - h) / h).abs() < 1e-8,
                "{label} σ_{pair} {v} vs hand {h}"
            );
        }
    }
}
