//! The reference dissolutive-wetting model through `bundle::derive`: every kernel
//! against formulas written by hand here (plain f64 code, not the IR), at seeded
//! random states; the kernel layout and leaf vocabulary; and the named errors of
//! invalid specs.
//!
//! Tolerances are relative to the sum of the magnitudes of the terms a value is
//! built from (`scale`): both sides round each of O(30) operations to within ε of
//! such a term, so |symbolic − hand| ≤ ~60 ε·scale ≈ 1.3e-14·scale; the bound used,
//! 1e-12·scale, keeps two orders of margin and is still ten orders below the size
//! of any missing or wrong term.

// Matrix and component indices read as the formulas do.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{allen_cahn, cahn_hilliard, dissolutive_wetting, rng, uniform};
use onsager_codegen::bundle::{derive, Bundle, DeriveError, EquationRhs, KERNEL_NAMES};
use onsager_codegen::expr::{name, Expr, Node};
use onsager_codegen::interp::{eval_all, Env};
use onsager_codegen::model::{potential_name, Evolution, FieldKind, Mobility, ModelSpec};
use rand_chacha::ChaCha8Rng;

const REL: f64 = 1e-12;

/// The reference model's parameters as plain numbers.
struct Params {
    /// g[i][j]: phase i ∈ (L, S, V), species j ∈ (A, B, C).
    g: [[f64; 3]; 3],
    rt: f64,
    vm: f64,
    w_ls: f64,
    w_lv: f64,
    w_sv: f64,
    w_lsv: f64,
}

impl Params {
    fn from_env(env: &Env) -> Self {
        let p = |n: &str| env.param(n).unwrap();
        let mut g = [[0.0; 3]; 3];
        for (i, phase) in ["L", "S", "V"].iter().enumerate() {
            for (j, sp) in ["A", "B", "C"].iter().enumerate() {
                g[i][j] = p(&format!("G_{sp}_{phase}"));
            }
        }
        Params {
            g,
            rt: p("R") * p("T"),
            vm: p("V_m"),
            w_ls: p("W_LS"),
            w_lv: p("W_LV"),
            w_sv: p("W_SV"),
            w_lsv: p("W_LSV"),
        }
    }
}

/// P(p) = p³(10 − 15p + 6p²) and P'(p) = 30 p² (1 − p)².
fn interp_p(p: f64) -> f64 {
    p * p * p * (10.0 - 15.0 * p + 6.0 * p * p)
}
fn interp_dp(p: f64) -> f64 {
    30.0 * p * p * (1.0 - p) * (1.0 - p)
}

/// A state: (phi_L, phi_S, phi_V) and (x_A, x_B, x_C) on their simplices, the
/// fractions log-uniform down to 1e-8 so the entropy's logarithms are exercised.
struct State {
    phi: [f64; 3],
    x: [f64; 3],
}

fn random_state(r: &mut ChaCha8Rng) -> State {
    let (a, b) = (uniform(r, 0.0, 1.0), uniform(r, 0.0, 1.0));
    let (a, b) = if a + b <= 1.0 {
        (a, b)
    } else {
        (1.0 - a, 1.0 - b)
    };
    let w: Vec<f64> = (0..3).map(|_| 10f64.powf(uniform(r, -8.0, 0.0))).collect();
    let total: f64 = w.iter().sum();
    let (xa, xb) = (w[0] / total, w[1] / total);
    State {
        phi: [a, b, 1.0 - a - b],
        x: [xa, xb, 1.0 - xa - xb],
    }
}

fn bind(env: &mut Env, s: &State) {
    env.set_field("phi_L", s.phi[0])
        .set_field("phi_S", s.phi[1])
        .set_field("x_A", s.x[0])
        .set_field("x_B", s.x[1]);
}

/// (value, scale) of G_m / V_m.
fn bulk_by_hand(p: &Params, s: &State) -> (f64, f64) {
    let [l, so, v] = s.phi;
    let entropy: f64 = s.x.iter().map(|x| x * x.ln()).sum();
    let entropy_scale: f64 = s.x.iter().map(|x| (x * x.ln()).abs()).sum();
    let phase = |i: usize| (0..3).map(|j| s.x[j] * p.g[i][j]).sum::<f64>() + p.rt * entropy;
    let phase_scale =
        |i: usize| (0..3).map(|j| (s.x[j] * p.g[i][j]).abs()).sum::<f64>() + p.rt * entropy_scale;
    let (pl, ps) = (interp_p(l), interp_p(so));
    let w = [pl, ps, 1.0 - pl - ps];
    let wells = [
        p.w_ls * l * l * so * so,
        p.w_lv * l * l * v * v,
        p.w_sv * so * so * v * v,
        p.w_lsv * l * l * so * so * v * v,
    ];
    let value = (0..3).map(|i| w[i] * phase(i)).sum::<f64>() + wells.iter().sum::<f64>();
    let scale = (0..3).map(|i| w[i].abs() * phase_scale(i)).sum::<f64>()
        + wells.iter().map(|t| t.abs()).sum::<f64>();
    (value / p.vm, scale / p.vm)
}

/// (value, scale) of ∂(G_m/V_m)/∂ψ for ψ = phi_L, phi_S, x_A, x_B, with
/// phi_V = 1 − phi_L − phi_S and x_C = 1 − x_A − x_B.
fn bulk_derivatives_by_hand(p: &Params, s: &State) -> [(f64, f64); 4] {
    let [l, so, v] = s.phi;
    let [xa, xb, xc] = s.x;
    let entropy: f64 = s.x.iter().map(|x| x * x.ln()).sum();
    let phase = |i: usize| (0..3).map(|j| s.x[j] * p.g[i][j]).sum::<f64>() + p.rt * entropy;
    let phase_scale = |i: usize| {
        (0..3).map(|j| (s.x[j] * p.g[i][j]).abs()).sum::<f64>()
            + p.rt * s.x.iter().map(|x| (x * x.ln()).abs()).sum::<f64>()
    };
    let (gl, gs, gv) = (phase(0), phase(1), phase(2));

    // ∂/∂phi_L
    let t_l = [
        interp_dp(l) * (gl - gv),
        2.0 * p.w_ls * l * so * so,
        p.w_lv * (2.0 * l * v * v - 2.0 * l * l * v),
        -2.0 * p.w_sv * so * so * v,
        p.w_lsv * (2.0 * l * so * so * v * v - 2.0 * l * l * so * so * v),
    ];
    let s_l = interp_dp(l) * (phase_scale(0) + phase_scale(2))
        + (2.0 * p.w_ls * l * so * so).abs()
        + p.w_lv * (2.0 * l * v * v + 2.0 * l * l * v)
        + (2.0 * p.w_sv * so * so * v).abs()
        + p.w_lsv.abs() * (2.0 * l * so * so * v * v + 2.0 * l * l * so * so * v);
    // ∂/∂phi_S
    let t_s = [
        interp_dp(so) * (gs - gv),
        2.0 * p.w_ls * l * l * so,
        -2.0 * p.w_lv * l * l * v,
        p.w_sv * (2.0 * so * v * v - 2.0 * so * so * v),
        p.w_lsv * (2.0 * l * l * so * v * v - 2.0 * l * l * so * so * v),
    ];
    let s_s = interp_dp(so) * (phase_scale(1) + phase_scale(2))
        + (2.0 * p.w_ls * l * l * so).abs()
        + (2.0 * p.w_lv * l * l * v).abs()
        + p.w_sv * (2.0 * so * v * v + 2.0 * so * so * v)
        + p.w_lsv.abs() * (2.0 * l * l * so * v * v + 2.0 * l * l * so * so * v);
    // ∂/∂x_j = Σ_i w_i (°G_j^i − °G_C^i) + RT (ln x_j − ln x_C), Σ_i w_i = 1.
    let (pl, ps) = (interp_p(l), interp_p(so));
    let w = [pl, ps, 1.0 - pl - ps];
    let dx = |j: usize, xj: f64| {
        let value = (0..3).map(|i| w[i] * (p.g[i][j] - p.g[i][2])).sum::<f64>()
            + p.rt * (xj.ln() - xc.ln());
        let scale = (0..3)
            .map(|i| {
                w[i].abs()
                    * (p.g[i][j].abs()
                        + p.g[i][2].abs()
                        + p.rt * (xj.ln().abs() + xc.ln().abs() + 2.0))
            })
            .sum::<f64>();
        (value, scale)
    };
    let (va, sa) = dx(0, xa);
    let (vb, sb) = dx(1, xb);
    [
        (t_l.iter().sum::<f64>() / p.vm, s_l / p.vm),
        (t_s.iter().sum::<f64>() / p.vm, s_s / p.vm),
        (va / p.vm, sa / p.vm),
        (vb / p.vm, sb / p.vm),
    ]
}

fn close(got: f64, hand: f64, scale: f64, what: &str) {
    assert!(
        (got - hand).abs() <= REL * scale,
        "{what}: {got:e} vs hand {hand:e} (|diff| {:e}, bound {:e})",
        (got - hand).abs(),
        REL * scale
    );
}

fn outputs(b: &Bundle, kernel: &str, env: &Env) -> Vec<f64> {
    eval_all(&b.kernel(kernel).unwrap().outputs, env).unwrap()
}

#[test]
fn bulk_derivatives_match_hand_derivation() {
    let spec = dissolutive_wetting(2);
    let bundle = derive(&spec).unwrap();
    let local = &bundle.kernel("local_potential").unwrap().outputs;
    assert_eq!(local.len(), 4);
    let mut r = rng(0xd155_0107);
    for k in 0..2000 {
        let mut env = Env::with_param_defaults(&spec);
        // Half the states with the optional three-phase term switched on.
        if k % 2 == 1 {
            env.set_param("W_LSV", uniform(&mut r, -3e5, 3e5));
        }
        let s = random_state(&mut r);
        bind(&mut env, &s);
        let params = Params::from_env(&env);
        let hand = bulk_derivatives_by_hand(&params, &s);
        let got = eval_all(local, &env).unwrap();
        for (i, what) in ["∂/∂phi_L", "∂/∂phi_S", "∂/∂x_A", "∂/∂x_B"]
            .iter()
            .enumerate()
        {
            close(got[i], hand[i].0, hand[i].1, what);
        }
        let (f, fs) = bulk_by_hand(&params, &s);
        close(outputs(&bundle, "bulk_energy", &env)[0], f, fs, "G_m/V_m");
    }
}

#[test]
fn kernel_layout_and_leaf_vocabulary() {
    for dim in 1..=3 {
        let spec = dissolutive_wetting(dim);
        let b = derive(&spec).unwrap();
        let names: Vec<&str> = b.kernels.iter().map(|k| k.name).collect();
        assert_eq!(names, KERNEL_NAMES);
        let n = 4;
        let lens: Vec<usize> = b.kernels.iter().map(|k| k.outputs.len()).collect();
        assert_eq!(lens, [1, 1, n, n * dim, n, n * dim, n * n, 1, 1, dim, dim]);
        assert_eq!(b.flux_forms.len(), n);
        assert_eq!(b.has_gradient_energy(), [true, true, false, false]);
        let independent = ["phi_L", "phi_S", "x_A", "x_B"];
        let allowed = |node: &Node| match node {
            Node::Param(p) => spec.param_default(p).is_some(),
            Node::Field(f) | Node::Grad(f, _) => {
                independent.contains(&&**f) || independent.iter().any(|i| potential_name(i) == *f)
            }
            Node::Coord(a) => *a < dim,
            Node::Num(_)
            | Node::Unary(..)
            | Node::Binary(..)
            | Node::Powi(..)
            | Node::Select { .. } => true,
        };
        for k in &b.kernels {
            for e in &k.outputs {
                onsager_codegen::diff::visit_nodes(e, &mut |x| {
                    assert!(allowed(x.node()), "{} reads {:?}", k.name, x.node());
                    if let Node::Grad(_, a) = x.node() {
                        assert!(*a < dim);
                    }
                });
            }
        }
    }
}

#[test]
fn mobilities_fluxes_and_onsager_matrix_match_the_spec() {
    let dim = 2;
    let spec = dissolutive_wetting(dim);
    let b = derive(&spec).unwrap();
    let mut r = rng(77);
    for _ in 0..500 {
        let mut env = Env::with_param_defaults(&spec);
        // Distinct per-species mobilities so that every term of L is visible.
        for j in ["A", "B", "C"] {
            for i in ["L", "S", "V"] {
                env.set_param(
                    &format!("M_{j}_{i}"),
                    10f64.powf(uniform(&mut r, -16.0, -12.0)),
                );
            }
        }
        env.set_param("M_phiL", uniform(&mut r, 0.1, 5.0))
            .set_param("M_phiS", uniform(&mut r, 0.1, 5.0));
        let s = random_state(&mut r);
        bind(&mut env, &s);
        let mut gmu = [[0.0; 2]; 4];
        for (k, f) in ["phi_L", "phi_S", "x_A", "x_B"].iter().enumerate() {
            for a in 0..dim {
                gmu[k][a] = uniform(&mut r, -1e8, 1e8);
                env.set_grad(&potential_name(f), a, gmu[k][a]);
            }
        }
        let p = |n: &str| env.param(n).unwrap();
        let mob = |j: &str| {
            p(&format!("M_{j}_L")) * s.phi[0]
                + p(&format!("M_{j}_S")) * s.phi[1]
                + p(&format!("M_{j}_V")) * s.phi[2]
        };
        let (ma, mb, mc) = (mob("A"), mob("B"), mob("C"));
        let [xa, xb, xc] = s.x;
        let l_aa = (1.0 - xa).powi(2) * xa * ma + xa * xa * xb * mb + xa * xa * xc * mc;
        let l_bb = xb * xb * xa * ma + (1.0 - xb).powi(2) * xb * mb + xb * xb * xc * mc;
        let l_ab = -(1.0 - xa) * xa * xb * ma - xa * xb * (1.0 - xb) * mb + xa * xc * xb * mc;
        let l_scale = ma + mb + mc;

        let ac = outputs(&b, "allen_cahn_mobility", &env);
        assert_eq!(ac, [p("M_phiL"), p("M_phiS"), 0.0, 0.0]);

        let l = outputs(&b, "onsager_matrix", &env);
        for (idx, v) in l.iter().enumerate() {
            let (k, j) = (idx / 4, idx % 4);
            match (k, j) {
                (2, 2) => close(*v, l_aa, l_scale, "L_AA"),
                (3, 3) => close(*v, l_bb, l_scale, "L_BB"),
                (2, 3) | (3, 2) => close(*v, l_ab, l_scale, "L_AB"),
                _ => assert_eq!(*v, 0.0, "L[{k}][{j}] outside the conserved group"),
            }
        }

        let flux = outputs(&b, "conserved_flux", &env);
        let vm = p("V_m");
        for a in 0..dim {
            assert_eq!(flux[a], 0.0);
            assert_eq!(flux[dim + a], 0.0);
            let ja = -(l_aa * gmu[2][a] + l_ab * gmu[3][a]);
            let jb = -(l_ab * gmu[2][a] + l_bb * gmu[3][a]);
            let js = l_scale * (gmu[2][a].abs() + gmu[3][a].abs());
            close(flux[2 * dim + a], vm * ja, vm * js, "V_m J_A");
            close(flux[3 * dim + a], vm * jb, vm * js, "V_m J_B");
        }
    }
}

#[test]
fn energy_density_flow_and_forcing_match_the_spec() {
    let dim = 3;
    let spec = dissolutive_wetting(dim);
    let b = derive(&spec).unwrap();
    let mut r = rng(4242);
    let mut branches = [0usize; 2];
    for k in 0..600 {
        let mut env = Env::with_param_defaults(&spec);
        let mut s = random_state(&mut r);
        if k % 3 == 0 {
            // Solid-rich states exercise the viscosity's tanh branch.
            let so = uniform(&mut r, 0.8, 1.0);
            let l = uniform(&mut r, 0.0, 1.0 - so);
            s.phi = [l, so, 1.0 - l - so];
        }
        bind(&mut env, &s);
        let fields = ["phi_L", "phi_S", "x_A", "x_B"];
        let mut grad = [[0.0; 3]; 4];
        let mut mu = [0.0; 4];
        let mut gmu = [[0.0; 3]; 4];
        for (i, f) in fields.iter().enumerate() {
            mu[i] = uniform(&mut r, -1e9, 1e9);
            env.set_field(&potential_name(f), mu[i]);
            for a in 0..dim {
                grad[i][a] = uniform(&mut r, -1e9, 1e9);
                gmu[i][a] = uniform(&mut r, -1e17, 1e17);
                env.set_grad(f, a, grad[i][a])
                    .set_grad(&potential_name(f), a, gmu[i][a]);
            }
        }
        let p = |n: &str| env.param(n).unwrap();
        let params = Params::from_env(&env);
        let (f_bulk, f_scale) = bulk_by_hand(&params, &s);
        let e2 = |i: &str| p(&format!("eps_{i}2"));
        let sq = |g: &[f64]| g.iter().map(|x| x * x).sum::<f64>();
        let gv: Vec<f64> = (0..dim).map(|a| -grad[0][a] - grad[1][a]).collect();
        let f_grad = e2("L") / 2.0 * sq(&grad[0][..dim])
            + e2("S") / 2.0 * sq(&grad[1][..dim])
            + e2("V") / 2.0 * sq(&gv);
        close(
            outputs(&b, "energy_density", &env)[0],
            f_bulk + f_grad,
            f_scale + f_grad,
            "f",
        );

        let rho = p("rho_L") * s.phi[0] + p("rho_S") * s.phi[1] + p("rho_V") * s.phi[2];
        close(outputs(&b, "density", &env)[0], rho, rho, "ρ");
        let eta = if s.phi[1] <= 0.8 {
            branches[0] += 1;
            p("eta_L") * s.phi[0] + p("eta_V") * s.phi[2]
        } else {
            branches[1] += 1;
            p("eta_V")
                + 0.5
                    * (p("eta_S") - p("eta_V"))
                    * (1.0 + (2.0 * std::f64::consts::PI * (s.phi[1] - 0.8) / 0.6).tanh())
        };
        close(outputs(&b, "viscosity", &env)[0], eta, p("eta_S"), "η");

        let f1 = outputs(&b, "capillary_forcing_phi_grad_mu", &env);
        let f2 = outputs(&b, "capillary_forcing_mu_grad_phi", &env);
        let values = [s.phi[0], s.phi[1], s.x[0], s.x[1]];
        for a in 0..dim {
            let h1: f64 = -(0..4).map(|i| values[i] * gmu[i][a]).sum::<f64>();
            let s1: f64 = (0..4).map(|i| (values[i] * gmu[i][a]).abs()).sum();
            close(f1[a], h1, s1, "−Σ ψ∇μ");
            let h2: f64 = (0..4).map(|i| mu[i] * grad[i][a]).sum();
            let s2: f64 = (0..4).map(|i| (mu[i] * grad[i][a]).abs()).sum();
            close(f2[a], h2, s2, "Σ μ∇ψ");
        }
    }
    assert!(branches[0] > 100 && branches[1] > 100, "{branches:?}");
}

#[test]
fn cahn_hilliard_and_allen_cahn_models() {
    let ch = derive(&cahn_hilliard(2)).unwrap();
    let ac = derive(&allen_cahn(2)).unwrap();
    let mut env = Env::new();
    env.set_param("W", 1.0)
        .set_param("kappa", 2.0)
        .set_param("M", 0.5)
        .set_field("c", 0.3)
        .set_field("phi", 0.3)
        .set_grad("mu_c", 0, 4.0)
        .set_grad("mu_c", 1, -2.0)
        .set_grad("c", 0, 1.0)
        .set_grad("c", 1, 3.0)
        .set_grad("phi", 0, 1.0)
        .set_grad("phi", 1, 3.0);
    // J = −M ∇μ, scale 1.
    assert_eq!(outputs(&ch, "conserved_flux", &env), [-2.0, 1.0]);
    assert_eq!(outputs(&ch, "allen_cahn_mobility", &env), [0.0]);
    assert_eq!(outputs(&ch, "onsager_matrix", &env), [0.5]);
    assert_eq!(outputs(&ch, "gradient_flux", &env), [2.0, 6.0]);
    assert_eq!(outputs(&ac, "allen_cahn_mobility", &env), [0.5]);
    assert_eq!(outputs(&ac, "conserved_flux", &env), [0.0, 0.0]);
    assert_eq!(outputs(&ac, "onsager_matrix", &env), [0.0]);
    assert_eq!(outputs(&ac, "density", &env), [0.0]);
    assert_eq!(outputs(&ac, "viscosity", &env), [0.0]);
    let w = 2.0 * 0.3 * 0.7 * (1.0 - 0.6);
    let got = outputs(&ac, "local_potential", &env)[0];
    assert!((got - w).abs() <= 1e-15, "{got} vs {w}");
}

#[test]
fn equations_are_readable_and_deterministic() {
    let b = derive(&allen_cahn(2)).unwrap();
    let mu = b.equations.iter().find(|e| e.name == "δF/δphi").unwrap();
    assert!(matches!(mu.rhs, EquationRhs::FluxForm { .. }));
    assert_eq!(
        mu.text(),
        "δF/δphi = W * (2 * phi) * (1 - phi)^2 - W * phi^2 * (2 * (1 - phi)) - ∇·(kappa / 2 * (2 * ∂_x(phi)), kappa / 2 * (2 * ∂_y(phi)))"
    );
    let spec = dissolutive_wetting(2);
    let one: Vec<String> = derive(&spec)
        .unwrap()
        .equations
        .iter()
        .map(|e| e.text() + &e.latex())
        .collect();
    let two: Vec<String> = derive(&spec)
        .unwrap()
        .equations
        .iter()
        .map(|e| e.text() + &e.latex())
        .collect();
    assert_eq!(one, two);
    let eqs = derive(&spec).unwrap().equations;
    let plain: std::collections::BTreeSet<&str> = eqs.iter().map(|e| e.name.as_str()).collect();
    let tex: std::collections::BTreeSet<&str> = eqs.iter().map(|e| e.latex_name.as_str()).collect();
    assert_eq!(plain.len(), eqs.len(), "equation names repeat");
    assert_eq!(tex.len(), eqs.len(), "LaTeX equation names repeat");
    let names: Vec<String> = derive(&spec)
        .unwrap()
        .equations
        .into_iter()
        .map(|e| e.name)
        .collect();
    for wanted in [
        "δF/δphi_L",
        "δF/δphi_S",
        "δF/δx_A",
        "δF/δx_B",
        "L[x_A, x_A]",
        "L[x_A, x_B]",
        "L[x_B, x_B]",
        "J[x_A]",
        "J[x_B]",
        "ρ",
        "μ",
    ] {
        assert!(
            names.iter().any(|n| n == wanted),
            "{wanted} missing from {names:?}"
        );
    }
}

fn with<F: FnOnce(&mut ModelSpec)>(f: F) -> Result<Bundle, DeriveError> {
    let mut spec = dissolutive_wetting(2);
    f(&mut spec);
    derive(&spec)
}

#[test]
fn invalid_specs_are_named_errors() {
    let err = |r: Result<Bundle, DeriveError>| r.expect_err("must be rejected");
    assert_eq!(err(with(|s| s.dim = 0)), DeriveError::DimOutOfRange(0));
    assert_eq!(err(with(|s| s.dim = 4)), DeriveError::DimOutOfRange(4));
    assert_eq!(
        err(with(|s| s.evolution.push(Evolution::AllenCahn {
            field: name("phi_V"),
            mobility: Expr::num(1.0)
        }))),
        DeriveError::LawOnDependent(name("phi_V"))
    );
    assert_eq!(
        err(with(|s| {
            s.evolution.remove(1);
        })),
        DeriveError::MissingLaw(name("phi_S"))
    );
    assert_eq!(
        err(with(|s| s.evolution.push(s.evolution[0].clone()))),
        DeriveError::DuplicateLaw(name("phi_L"))
    );
    assert_eq!(
        err(with(|s| s.evolution[0] = Evolution::AllenCahn {
            field: name("x_A"),
            mobility: Expr::num(1.0)
        })),
        DeriveError::AllenCahnOnSpecies(name("x_A"))
    );
    assert_eq!(
        err(with(|s| {
            s.evolution.remove(0);
            s.evolution.push(Evolution::Conserved {
                fields: vec![name("phi_L")],
                mobility: Mobility::Scalar(Expr::num(1.0)),
                scale: Expr::num(1.0),
            });
        })),
        DeriveError::ConservedPhaseField(name("phi_L"))
    );
    assert_eq!(
        err(with(|s| {
            if let Evolution::Conserved {
                mobility: Mobility::Substitutional { mobilities, .. },
                ..
            } = &mut s.evolution[2]
            {
                mobilities.pop();
            }
        })),
        DeriveError::SubstitutionalLength {
            first: name("x_A"),
            fractions: 3,
            mobilities: 2,
            size: 2
        }
    );
    assert_eq!(
        err(with(|s| {
            if let Evolution::Conserved { mobility, .. } = &mut s.evolution[2] {
                *mobility = Mobility::Scalar(Expr::num(1.0));
            }
        })),
        DeriveError::ScalarMobilityOnGroup {
            first: name("x_A"),
            size: 2
        }
    );
    assert_eq!(
        err(with(|s| {
            if let Evolution::Conserved { mobility, .. } = &mut s.evolution[2] {
                *mobility = Mobility::Matrix(vec![vec![Expr::num(1.0)]]);
            }
        })),
        DeriveError::MatrixShape {
            first: name("x_A"),
            size: 2
        }
    );
    assert!(matches!(
        err(with(|s| s.bulk = s.bulk.clone() + Expr::field("x_D"))),
        DeriveError::UnknownField { .. }
    ));
    assert!(matches!(
        err(with(|s| s.bulk = s.bulk.clone() * Expr::param("nope"))),
        DeriveError::UnknownParam { .. }
    ));
    assert!(matches!(
        err(with(
            |s| s.gradient = s.gradient.clone() + Expr::grad("phi_L", 2)
        )),
        DeriveError::AxisOutOfRange { axis: 2, .. }
    ));
    assert_eq!(
        err(with(|s| s.fields[2].kind = FieldKind::Dependent(
            onsager_codegen::model::LinearConstraint {
                constant: 1.0,
                terms: vec![(-1.0, name("x_C"))],
            }
        ))),
        DeriveError::Constraint(
            onsager_codegen::constraint::ConstraintError::DependentOnDependent {
                dependent: name("phi_V"),
                via: name("x_C"),
            }
        )
    );
    assert_eq!(
        err(with(|s| s.params.push(s.params[0].clone()))),
        DeriveError::DuplicateName(name("G_A_L"))
    );
    // Every error has a message.
    assert!(!DeriveError::MissingLaw(name("phi_S"))
        .to_string()
        .is_empty());
}

#[test]
fn table_one_defaults() {
    let spec = dissolutive_wetting(2);
    let d = |n: &str| spec.param_default(n).unwrap();
    let g = -5.0e3;
    for (n, v) in [
        ("G_A_L", g),
        ("G_A_S", -0.5 * g),
        ("G_B_L", -0.5 * g),
        ("G_C_L", -0.5 * g),
        ("G_C_S", -0.5 * g),
        ("G_A_V", -g),
        ("G_B_S", 0.25 * g),
        ("G_B_V", -2.0 * g),
        ("G_C_V", 0.5 * g),
        ("T", 450.0),
        ("R", 8.31),
        ("V_m", 1.0e-5),
        ("W_LS", 1.24e5),
        ("W_LV", 1.54e5),
        ("W_SV", 3.22e5),
        ("W_LSV", 0.0),
        ("M_A_L", 2.67e-13),
        ("M_C_V", 2.67e-13),
        ("M_B_S", 2.67e-16),
        ("M_phiL", 5.0),
        ("M_phiS", 5.0),
        ("eta_L", 4.0e-3),
        ("eta_V", 4.0e-3),
        ("eta_S", 4.0e2),
        ("rho_L", 8.9e3),
        ("rho_S", 8.9e3),
        ("rho_V", 8.9e2),
    ] {
        let got = d(n);
        assert!((got - v).abs() <= 1e-15 * v.abs(), "{n}: {got} vs {v}");
    }
    for (n, v) in [
        ("eps_L2", 7.38e-11),
        ("eps_S2", 4.32e-9),
        ("eps_V2", 4.54e-9),
    ] {
        assert_eq!(d(n), v, "{n}");
    }
    let standard_gibbs = spec.params.iter().filter(|p| p.name.starts_with("G_"));
    assert_eq!(standard_gibbs.count(), 9);
}

#[test]
fn potentials_and_fluxes_are_derivatives_of_the_energy_kernel() {
    // Finite differences of the energy_density kernel along each independent value
    // and gradient component (Richardson, relative step 1e-4; tolerance 1e-7 of
    // the kernel's magnitude scale, many orders above the FD error and far below
    // any missing chain-rule term through phi_V or x_C).
    let dim = 2;
    let spec = dissolutive_wetting(dim);
    let b = derive(&spec).unwrap();
    let energy = &b.kernel("energy_density").unwrap().outputs[0];
    let local = &b.kernel("local_potential").unwrap().outputs;
    let flux = &b.kernel("gradient_flux").unwrap().outputs;
    let fields = ["phi_L", "phi_S", "x_A", "x_B"];
    let mut r = rng(31337);
    for _ in 0..200 {
        let mut env = Env::with_param_defaults(&spec);
        let mut s = random_state(&mut r);
        // Keep the fractions away from 0 so the FD stencil stays in the domain of ln.
        let floor = 0.02;
        s.x = [
            floor + (1.0 - 3.0 * floor) * s.x[0],
            floor + (1.0 - 3.0 * floor) * s.x[1],
            0.0,
        ];
        s.x[2] = 1.0 - s.x[0] - s.x[1];
        bind(&mut env, &s);
        for f in fields {
            for a in 0..dim {
                env.set_grad(f, a, uniform(&mut r, -1e9, 1e9));
            }
        }
        let got_local = eval_all(local, &env).unwrap();
        let got_flux = eval_all(flux, &env).unwrap();
        for (k, f) in fields.iter().enumerate() {
            let v = onsager_codegen::expr::Var::Field(name(f));
            let fd = common::richardson(energy, &env, &v, 1e-4);
            let scale = got_local[k].abs() + 1e8;
            assert!(
                (fd - got_local[k]).abs() <= 1e-7 * scale,
                "∂f/∂{f}: kernel {:e}, FD {fd:e}",
                got_local[k]
            );
            for a in 0..dim {
                let v = onsager_codegen::expr::Var::Grad(name(f), a);
                let g = env.grad(f, a).unwrap();
                let fd = common::richardson(energy, &env, &v, 1e-4 * g.abs());
                let want = got_flux[k * dim + a];
                assert!(
                    (fd - want).abs() <= 1e-7 * (want.abs() + 1e-3),
                    "∂f/∂(∂_{a}{f}): kernel {want:e}, FD {fd:e}"
                );
            }
        }
    }
}
