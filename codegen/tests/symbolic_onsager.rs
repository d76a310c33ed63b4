//! The substitutional Onsager matrix: symmetry, positive semi-definiteness at
//! random states for N = 2…5 (against the closed-form quadratic form
//! `vᵀLv = Σ_k x_k M_k (v_k − Σ_i x_i v_i)²`, v_{N−1} = 0, and by Cholesky), the
//! spec's three N = 3 formulas, and the fluxes `J_i = −Σ_j L_ij ∇μ_j`.

// Matrix and component indices read as the formulas do.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{rng, uniform};
use onsager_codegen::expr::Expr;
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::onsager::{onsager_fluxes, substitutional_matrix, OnsagerError};
use rand_chacha::ChaCha8Rng;

fn symbols(n: usize) -> (Vec<Expr>, Vec<Expr>) {
    (
        (0..n).map(|k| Expr::field(&format!("x{k}"))).collect(),
        (0..n).map(|k| Expr::param(&format!("M{k}"))).collect(),
    )
}

/// A random point strictly inside the simplex and positive mobilities spread
/// over three decades (like the phases' 1e-3 ratio).
fn state(r: &mut ChaCha8Rng, n: usize) -> (Env, Vec<f64>, Vec<f64>) {
    let w: Vec<f64> = (0..n).map(|_| uniform(r, 0.01, 1.0)).collect();
    let total: f64 = w.iter().sum();
    let x: Vec<f64> = w.iter().map(|v| v / total).collect();
    let m: Vec<f64> = (0..n).map(|_| 10f64.powf(uniform(r, -3.0, 0.0))).collect();
    let mut env = Env::new();
    for k in 0..n {
        env.set_field(&format!("x{k}"), x[k])
            .set_param(&format!("M{k}"), m[k]);
    }
    (env, x, m)
}

fn values(l: &[Vec<Expr>], env: &Env) -> Vec<Vec<f64>> {
    l.iter()
        .map(|row| row.iter().map(|e| eval(e, env).unwrap()).collect())
        .collect()
}

#[test]
fn symmetric_by_construction() {
    for n in 2..=5 {
        let (x, m) = symbols(n);
        let l = substitutional_matrix(&x, &m).unwrap();
        assert_eq!(l.len(), n - 1);
        for i in 0..n - 1 {
            assert_eq!(l[i].len(), n - 1);
            for j in 0..n - 1 {
                assert!(l[i][j].ptr_eq(&l[j][i]), "L[{i}][{j}] is not L[{j}][{i}]");
            }
        }
    }
}

#[test]
fn positive_semi_definite_quadratic_form_and_cholesky() {
    let mut r = rng(0x0a5a_6e12);
    for n in 2..=5 {
        let (xs, ms) = symbols(n);
        let l = substitutional_matrix(&xs, &ms).unwrap();
        for _ in 0..300 {
            let (env, x, m) = state(&mut r, n);
            let lv = values(&l, &env);
            let trace_scale: f64 = (0..n).map(|k| x[k] * m[k]).sum();
            for _ in 0..5 {
                let v: Vec<f64> = (0..n - 1).map(|_| uniform(&mut r, -1.0, 1.0)).collect();
                let q: f64 = (0..n - 1)
                    .map(|i| (0..n - 1).map(|j| v[i] * lv[i][j] * v[j]).sum::<f64>())
                    .sum();
                // Closed form with v extended by v_{N−1} = 0.
                let mean: f64 = (0..n - 1).map(|i| x[i] * v[i]).sum();
                let hand: f64 = (0..n)
                    .map(|k| {
                        let vk = if k < n - 1 { v[k] } else { 0.0 };
                        x[k] * m[k] * (vk - mean).powi(2)
                    })
                    .sum();
                assert!(
                    (q - hand).abs() <= 1e-13 * trace_scale,
                    "N={n}: vᵀLv {q:e} vs {hand:e}"
                );
                assert!(q >= -1e-15 * trace_scale, "N={n}: vᵀLv = {q:e} < 0");
            }
            // Cholesky succeeds: with every x_k, M_k > 0 the matrix is definite.
            let mut c = lv.clone();
            for j in 0..n - 1 {
                let d = c[j][j] - (0..j).map(|k| c[j][k] * c[j][k]).sum::<f64>();
                assert!(d > 0.0, "N={n}: pivot {j} is {d:e}");
                c[j][j] = d.sqrt();
                for i in j + 1..n - 1 {
                    c[i][j] = (c[i][j] - (0..j).map(|k| c[i][k] * c[j][k]).sum::<f64>()) / c[j][j];
                }
            }
        }
    }
}

#[test]
fn ternary_matches_the_spec_formulas() {
    let x = vec![Expr::field("x_A"), Expr::field("x_B"), Expr::field("x_C")];
    let m = vec![Expr::param("M_A"), Expr::param("M_B"), Expr::param("M_C")];
    let l = substitutional_matrix(&x, &m).unwrap();
    let mut r = rng(1234);
    for _ in 0..1000 {
        let (xa, xb) = (uniform(&mut r, 0.0, 1.0), uniform(&mut r, 0.0, 1.0));
        let (xa, xb) = if xa + xb < 1.0 {
            (xa, xb)
        } else {
            (1.0 - xa, 1.0 - xb)
        };
        let xc = 1.0 - xa - xb;
        let (ma, mb, mc) = (
            uniform(&mut r, 0.1, 2.0),
            uniform(&mut r, 0.1, 2.0),
            uniform(&mut r, 0.1, 2.0),
        );
        let mut env = Env::new();
        env.set_field("x_A", xa)
            .set_field("x_B", xb)
            .set_field("x_C", xc)
            .set_param("M_A", ma)
            .set_param("M_B", mb)
            .set_param("M_C", mc);
        let l_aa = (1.0 - xa).powi(2) * xa * ma + xa * xa * xb * mb + xa * xa * xc * mc;
        let l_bb = xb * xb * xa * ma + (1.0 - xb).powi(2) * xb * mb + xb * xb * xc * mc;
        let l_ab = -(1.0 - xa) * xa * xb * ma - xa * xb * (1.0 - xb) * mb + xa * xc * xb * mc;
        let scale = ma + mb + mc;
        for (got, hand, what) in [
            (&l[0][0], l_aa, "L_AA"),
            (&l[1][1], l_bb, "L_BB"),
            (&l[0][1], l_ab, "L_AB"),
        ] {
            let got = eval(got, &env).unwrap();
            assert!(
                (got - hand).abs() <= 1e-15 * scale,
                "{what}: {got:e} vs {hand:e}"
            );
        }
    }
}

#[test]
fn fluxes_are_minus_l_grad_mu() {
    let (xs, ms) = symbols(4);
    let l = substitutional_matrix(&xs, &ms).unwrap();
    let dim = 3;
    let grad_mu: Vec<Vec<Expr>> = (0..3)
        .map(|j| (0..dim).map(|a| Expr::grad(&format!("mu{j}"), a)).collect())
        .collect();
    let j = onsager_fluxes(&l, &grad_mu);
    assert_eq!(j.len(), 3);
    let mut r = rng(99);
    for _ in 0..200 {
        let (mut env, _, _) = state(&mut r, 4);
        let mut g = [[0.0; 3]; 3];
        for (jj, row) in g.iter_mut().enumerate() {
            for (a, v) in row.iter_mut().enumerate() {
                *v = uniform(&mut r, -5.0, 5.0);
                env.set_grad(&format!("mu{jj}"), a, *v);
            }
        }
        let lv = values(&l, &env);
        for i in 0..3 {
            assert_eq!(j[i].len(), dim);
            for a in 0..dim {
                let hand: f64 = -(0..3).map(|jj| lv[i][jj] * g[jj][a]).sum::<f64>();
                let scale: f64 = (0..3).map(|jj| (lv[i][jj] * g[jj][a]).abs()).sum();
                let got = eval(&j[i][a], &env).unwrap();
                assert!((got - hand).abs() <= 1e-14 * scale, "J[{i}][{a}]");
            }
        }
    }
}

#[test]
fn bad_lengths_are_named_errors() {
    let (x, m) = symbols(3);
    assert_eq!(
        substitutional_matrix(&x, &m[..2]),
        Err(OnsagerError::LengthMismatch {
            fractions: 3,
            mobilities: 2
        })
    );
    assert_eq!(
        substitutional_matrix(&x[..1], &m[..1]),
        Err(OnsagerError::TooFewComponents(1))
    );
}
