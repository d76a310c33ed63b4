//! The interface tool on the two variants of the reference model
//! (`onsager_models::{TripleJunctionWetting, EdgeInvariantWetting}`), against
//! independent results:
//!
//! - the edge-invariant variant's free relaxation (the third phase seeded and
//!   free to grow) stays on each binary edge to the relaxation's tolerance, and
//!   its σ equals the quadrature `σ = ∫₀¹ sqrt(2κ Δω(t)) dt`
//!   along the edge with the reference's edge restriction (weights `P(t)`,
//!   `1 − P(t)`, barrier `W_ij t²(1 − t)²`, `κ = eps_i² + eps_j²`, the ideal
//!   solutions' composition minimum `−RT ln Σ_j exp(−c_j/RT)` in closed form);
//! - the triple-junction penalty is ≥ 0 and zero on the edges, so its σ lies
//!   between the reference's and that edge quadrature;
//! - the hand twin of the edge-invariant variant gives the generated model's σ.

use onsager_models::{DissolutiveWetting, EdgeInvariantWetting, TripleJunctionWetting};
use onsager_runtime::interface::{
    sigma_study, solve_equilibrium, EquilibriumOptions, ProfileOptions, SigmaStudy,
};
use onsager_runtime::model::Model;
use onsager_tests::hand::edge_invariant_wetting::HandEdgeInvariantWetting;

/// The pairs: names, indices among (L, S, V).
const PAIRS: [(&str, &str, usize, usize); 3] =
    [("L", "S", 0, 1), ("L", "V", 0, 2), ("S", "V", 1, 2)];

fn p(m: &dyn Model<1>, name: &str) -> f64 {
    m.param(name).unwrap()
}

fn interp(t: f64) -> f64 {
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// σ of the pair (i, j) along its binary edge by adaptive Simpson quadrature of
/// `sqrt(2κ (ω(t) − ω_eq))`, with the three-phase common tangent in closed form
/// (`x_k^α = a_k exp(−°G_k^α/RT)`, `Σ_k x_k^α = 1` for α = L, S, V).
fn edge_quadrature(m: &dyn Model<1>, i: usize, j: usize) -> f64 {
    let rt = p(m, "R") * p(m, "T");
    let vm = p(m, "V_m");
    let g0 = |phase: usize, species: usize| {
        let (ph, sp) = (["L", "S", "V"][phase], ["A", "B", "C"][species]);
        p(m, &format!("G_{sp}_{ph}"))
    };
    // Solve Σ_k b_αk a_k = 1 (3 × 3, Cramer's rule).
    let b: Vec<[f64; 3]> = (0..3)
        .map(|a| std::array::from_fn(|k| (-g0(a, k) / rt).exp()))
        .collect();
    let det = |c: [[f64; 3]; 3]| {
        c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
            - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
            + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0])
    };
    let full = [b[0], b[1], b[2]];
    let a: [f64; 3] = std::array::from_fn(|k| {
        let mut c = full;
        for row in c.iter_mut() {
            row[k] = 1.0;
        }
        det(c) / det(full)
    });
    assert!(a.iter().all(|&v| v > 0.0), "no three-phase equilibrium");
    // Molar potentials relative to C and the molar grand potential.
    let mu = [rt * (a[0] / a[2]).ln(), rt * (a[1] / a[2]).ln(), 0.0];
    let omega_eq = rt * a[2].ln();
    let w_ij = p(
        m,
        ["W_LS", "W_LV", "W_SV"][match (i, j) {
            (0, 1) => 0,
            (0, 2) => 1,
            _ => 2,
        }],
    );
    let eps2 = ["eps_L2", "eps_S2", "eps_V2"];
    let kappa = p(m, eps2[i]) + p(m, eps2[j]);
    let delta_omega = |t: f64| {
        let mut w = [0.0; 3];
        w[i] = interp(t);
        w[j] = 1.0 - interp(t);
        let sum: f64 = (0..3)
            .map(|k| {
                let c: f64 = (0..3).map(|ph| w[ph] * g0(ph, k)).sum::<f64>() - mu[k];
                (-c / rt).exp()
            })
            .sum();
        (-rt * sum.ln() + w_ij * t * t * (1.0 - t) * (1.0 - t) - omega_eq) / vm
    };
    let f = |t: f64| (2.0 * kappa * delta_omega(t).max(0.0)).sqrt();
    simpson(&f, 0.0, 1.0, f(0.0), f(0.5), f(1.0), 1e-12 * f(0.5), 40)
}

#[allow(clippy::too_many_arguments)]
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

/// The free relaxation's σ study of every pair (default options: the third
/// phase seeded at 1e-3 and free to grow).
fn studies(m: &dyn Model<1>) -> Vec<SigmaStudy> {
    let eq = solve_equilibrium(m, &EquilibriumOptions::default()).unwrap();
    PAIRS
        .iter()
        .map(|&(a, b, _, _)| {
            sigma_study(m, &eq, a, b, &ProfileOptions::default())
                .unwrap_or_else(|e| panic!("{a}{b}: {e}"))
                .0
        })
        .collect()
}

#[test]
fn edge_invariant_sigma_is_the_binary_edge_quadrature() {
    let m = EdgeInvariantWetting::default();
    for (study, &(a, b, i, j)) in studies(&m).iter().zip(&PAIRS) {
        let quad = edge_quadrature(&m, i, j);
        let third: Vec<f64> = study.levels.iter().map(|l| l.third_phase_max).collect();
        let shown: Vec<String> = third.iter().map(|v| format!("{v:.3e}")).collect();
        eprintln!(
            "{a}{b}: σ {:.7} (levels {:?}), quadrature {quad:.7}, third phase per level {shown:?}",
            study.sigma,
            study.levels.iter().map(|l| l.sigma).collect::<Vec<_>>()
        );
        assert!(
            ((study.sigma - quad) / quad).abs() <= 1e-4,
            "{a}{b}: σ {} vs edge quadrature {quad}",
            study.sigma
        );
        // The path is the edge: the third phase seeded at 1e-3 relaxes away to
        // the relaxation's tolerance on every level (an unstable edge would let
        // it grow to O(1), as the reference's 6–31 %).
        assert!(third.iter().all(|&t| t <= 1e-7), "{a}{b}: {third:?}");
    }
}

#[test]
fn edge_invariant_hand_twin_gives_the_same_sigma() {
    let generated = studies(&EdgeInvariantWetting::default());
    let hand = studies(&HandEdgeInvariantWetting::default());
    for ((g, h), (a, b, _, _)) in generated.iter().zip(&hand).zip(PAIRS) {
        assert!(
            ((g.sigma - h.sigma) / h.sigma).abs() <= 1e-8,
            "{a}{b}: generated {} vs hand {}",
            g.sigma,
            h.sigma
        );
    }
}

#[test]
fn triple_junction_sigma_lies_between_the_reference_and_the_edge() {
    let reference = DissolutiveWetting::default();
    let variant = TripleJunctionWetting::default();
    assert!(p(&variant, "W_LSV") > 0.0);
    let (sr, sv) = (studies(&reference), studies(&variant));
    for ((r, v), (a, b, i, j)) in sr.iter().zip(&sv).zip(PAIRS) {
        let quad = edge_quadrature(&reference, i, j);
        eprintln!(
            "{a}{b}: reference {:.6} (third phase {:.3e}), W_LSV {:.6} ({:.3e}), edge {quad:.6}",
            r.sigma, r.third_phase_max, v.sigma, v.third_phase_max
        );
        // The penalty W_LSV φ_L² φ_S² φ_V² ≥ 0 raises Ω on every path (σ up) and
        // vanishes on the edge (σ at most the edge's); it shrinks the third phase.
        assert!(r.sigma < v.sigma && v.sigma < quad, "{a}{b}");
        assert!(v.third_phase_max < r.third_phase_max, "{a}{b}");
    }
}
