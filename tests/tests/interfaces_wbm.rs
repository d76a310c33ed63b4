//! The interface tool is generic: on the Wheeler–Boettinger–McFadden binary
//! alloy (one phase field `phi`, solid at 1, liquid at 0; one species `c`),
//! hand-written and generated, against closed forms.
//!
//! With `RTv = RT/V_m` and `f_i(c) = (1−c) G_A^i + c G_B^i + RTv (c ln c +
//! (1−c) ln(1−c))`, equal `μ = ∂f/∂c` and `ω = f − μc = G_A^i + RTv ln(1−c)`
//! give `a_A e^{−G_A^i/RTv} + a_B e^{−G_B^i/RTv} = 1` (i = L, S) for
//! `a_A = e^{ω/RTv}`, `a_B = e^{(ω+μ)/RTv}`. At fixed μ the composition
//! minimum of `f(c, φ) − μc` is closed-form too, as `f` is linear in c apart
//! from the mixing entropy: `ω(φ) = α(φ) − RTv ln(1 + e^{(μ − β(φ) + α(φ))/RTv})`
//! with `α = (1−p) G_A^L + p G_A^S + W_A g`, `β = (1−p) G_B^L + p G_B^S + W_B g`;
//! then `σ = ∫₀¹ sqrt(2 ε² (ω(φ) − ω)) dφ`.

use onsager_runtime::interface::{
    sigma_study, solve_equilibrium, EquilibriumOptions, ProfileOptions,
};
use onsager_runtime::Model;
use onsager_tests::hand::wbm::HandWbm;

fn models() -> Vec<(&'static str, Box<dyn Model<1>>)> {
    let mut models: Vec<(&'static str, Box<dyn Model<1>>)> =
        vec![("hand", Box::new(HandWbm::default()))];
    if let Some(new_1d) = onsager_models::find("wbm").and_then(|e| e.new_1d) {
        models.push(("generated", new_1d()));
    }
    models
}

fn p(m: &dyn Model<1>, n: &str) -> f64 {
    m.param(n).unwrap_or_else(|| panic!("no parameter {n}"))
}

/// (G_A^S, G_B^S); the liquid is the reference (G^L = 0).
fn solid_g(m: &dyn Model<1>) -> (f64, f64) {
    let t = p(m, "T");
    (
        p(m, "L_A") * (t - p(m, "T_A")) / p(m, "T_A"),
        p(m, "L_B") * (t - p(m, "T_B")) / p(m, "T_B"),
    )
}

fn interp(s: f64) -> f64 {
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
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
fn wbm_equilibrium_and_sigma_match_closed_forms() {
    let mut sigmas = Vec::new();
    for (label, model) in models() {
        let m = model.as_ref();
        let eq = solve_equilibrium(m, &EquilibriumOptions::default())
            .unwrap_or_else(|e| panic!("{label}: {e}"));
        assert_eq!(eq.phases, vec!["0", "phi"]);
        let rtv = p(m, "R") * p(m, "T") / p(m, "V_m");
        let (ga_s, gb_s) = solid_g(m);
        // a_A + a_B = 1 (liquid), a_A e^{−G_A^S/RTv} + a_B e^{−G_B^S/RTv} = 1.
        let (ea, eb) = ((-ga_s / rtv).exp(), (-gb_s / rtv).exp());
        let a_b = (1.0 - ea) / (eb - ea);
        let a_a = 1.0 - a_b;
        let omega = rtv * a_a.ln();
        let mu = rtv * (a_b / a_a).ln();
        let c_liquid = a_b;
        let c_solid = a_b * eb;
        let got_l = eq.compositions[0][0];
        let got_s = eq.compositions[1][0];
        assert!(
            (got_l - c_liquid).abs() < 1e-10,
            "{label}: c_L {got_l} vs {c_liquid}"
        );
        assert!(
            (got_s - c_solid).abs() < 1e-10,
            "{label}: c_S {got_s} vs {c_solid}"
        );
        assert!(
            ((eq.mu[0] - mu) / mu).abs() < 1e-9,
            "{label}: μ {} vs {mu}",
            eq.mu[0]
        );
        assert!(((eq.omega - omega) / omega).abs() < 1e-9);

        let (study, _) = sigma_study(m, &eq, "phi", "0", &ProfileOptions::default())
            .unwrap_or_else(|e| panic!("{label}: {e}"));
        let (wa, wb) = (p(m, "W_A"), p(m, "W_B"));
        let excess = |s: f64| {
            let (q, g) = (interp(s), s * s * (1.0 - s) * (1.0 - s));
            let alpha = q * ga_s + wa * g;
            let beta = q * gb_s + wb * g;
            let w = alpha - rtv * (1.0 + ((mu - beta + alpha) / rtv).exp()).ln();
            (w - omega).max(0.0)
        };
        let eps2 = p(m, "eps2");
        let f = |s: f64| (2.0 * eps2 * excess(s)).sqrt();
        let quad = simpson(&f, 0.0, 1.0, f(0.0), f(0.5), f(1.0), 1e-12 * f(0.5));
        eprintln!(
            "{label}: c_L {got_l:.6}, c_S {got_s:.6}, σ {:.9e} vs quadrature {quad:.9e}, order {:?}",
            study.sigma, study.observed_order
        );
        assert!(
            ((study.sigma - quad) / quad).abs() < 1e-4,
            "{label}: {} vs {quad}",
            study.sigma
        );
        sigmas.push(study.sigma);
    }
    for s in &sigmas[1..] {
        assert!(((s - sigmas[0]) / sigmas[0]).abs() < 1e-8, "{sigmas:?}");
    }
}
