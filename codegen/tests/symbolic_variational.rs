//! Variational derivatives in flux form, constraint elimination, divergences and
//! strong forms against hand derivations.

mod common;

use common::{allen_cahn, dissolutive_wetting, rng, uniform};
use onsager_codegen::constraint::{eliminate_dependents, ConstraintError};
use onsager_codegen::expr::{name, vector, Expr};
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::model::{FieldKind, LinearConstraint};
use onsager_codegen::variational::{
    divergence, strong_form, substitute_fields, variational_derivative, Geometry, VariationalError,
};

/// |a − b| ≤ rel·scale, with `scale` the size of the terms the value is built from.
fn close(a: f64, b: f64, rel: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * scale,
        "{what}: {a:e} vs {b:e} (|diff| {:e} > {:e})",
        (a - b).abs(),
        rel * scale
    );
}

#[test]
fn double_well_gives_its_derivative_and_kappa_grad() {
    for dim in 1..=3 {
        let spec = allen_cahn(dim);
        let f = spec.bulk.clone() + spec.gradient.clone();
        let ff = variational_derivative(&f, "phi", dim).unwrap();
        assert_eq!(ff.flux.len(), dim);
        let mut r = rng(11 + dim as u64);
        for _ in 0..500 {
            let (phi, w, kappa) = (
                uniform(&mut r, -0.5, 1.5),
                uniform(&mut r, 0.1, 3.0),
                uniform(&mut r, 0.1, 3.0),
            );
            let mut env = Env::new();
            env.set_field("phi", phi)
                .set_param("W", w)
                .set_param("kappa", kappa);
            let grads: Vec<f64> = (0..dim).map(|_| uniform(&mut r, -2.0, 2.0)).collect();
            for (a, g) in grads.iter().enumerate() {
                env.set_grad("phi", a, *g);
            }
            // W'(φ) = 2Wφ(1−φ)² − 2Wφ²(1−φ) = 2Wφ(1−φ)(1−2φ)
            let hand = 2.0 * w * phi * (1.0 - phi) * (1.0 - 2.0 * phi);
            let scale = 2.0 * w * (phi.abs() * (1.0 - phi).powi(2) + phi * phi * (1.0 - phi).abs());
            close(
                eval(&ff.local, &env).unwrap(),
                hand,
                1e-14,
                scale.max(1e-300),
                "W'",
            );
            for (a, g) in grads.iter().enumerate() {
                // ∂/∂(∂_aφ) of κ/2 Σ (∂_bφ)² is κ ∂_aφ.
                close(
                    eval(&ff.flux[a], &env).unwrap(),
                    kappa * g,
                    1e-15,
                    (kappa * g).abs(),
                    "κ∇φ",
                );
            }
        }
    }
}

#[test]
fn phi_v_constraint_enters_the_fluxes() {
    for dim in [2, 3] {
        let spec = dissolutive_wetting(dim);
        let f = eliminate_dependents(&(spec.bulk.clone() + spec.gradient.clone()), &spec).unwrap();
        let ff_l = variational_derivative(&f, "phi_L", dim).unwrap();
        let ff_s = variational_derivative(&f, "phi_S", dim).unwrap();
        let ff_x = variational_derivative(&f, "x_A", dim).unwrap();
        let mut r = rng(29);
        let mut env = Env::with_param_defaults(&spec);
        let (el, es, ev) = (
            spec.param_default("eps_L2").unwrap(),
            spec.param_default("eps_S2").unwrap(),
            spec.param_default("eps_V2").unwrap(),
        );
        for _ in 0..300 {
            env.set_field("phi_L", uniform(&mut r, 0.0, 0.5))
                .set_field("phi_S", uniform(&mut r, 0.0, 0.5))
                .set_field("x_A", uniform(&mut r, 0.05, 0.45))
                .set_field("x_B", uniform(&mut r, 0.05, 0.45));
            let mut gl = vec![0.0; dim];
            let mut gs = vec![0.0; dim];
            for a in 0..dim {
                gl[a] = uniform(&mut r, -1e9, 1e9);
                gs[a] = uniform(&mut r, -1e9, 1e9);
                env.set_grad("phi_L", a, gl[a]).set_grad("phi_S", a, gs[a]);
            }
            for a in 0..dim {
                // ε_L² ∇phi_L + ε_V² ∇(phi_L + phi_S), and the same for phi_S.
                let hand_l = el * gl[a] + ev * (gl[a] + gs[a]);
                let hand_s = es * gs[a] + ev * (gl[a] + gs[a]);
                let scale = (el + es + ev) * (gl[a].abs() + gs[a].abs());
                close(
                    eval(&ff_l.flux[a], &env).unwrap(),
                    hand_l,
                    1e-14,
                    scale,
                    "flux L",
                );
                close(
                    eval(&ff_s.flux[a], &env).unwrap(),
                    hand_s,
                    1e-14,
                    scale,
                    "flux S",
                );
                // Compositions carry no gradient energy.
                assert_eq!(eval(&ff_x.flux[a], &env).unwrap(), 0.0);
            }
        }
    }
}

#[test]
fn constraint_errors_are_named() {
    let mut spec = allen_cahn(2);
    spec.fields.push(onsager_codegen::model::FieldDecl {
        name: name("chi"),
        kind: FieldKind::Dependent(LinearConstraint {
            constant: 1.0,
            terms: vec![(-1.0, name("nope"))],
        }),
        doc: String::new(),
    });
    assert_eq!(
        eliminate_dependents(&Expr::field("chi"), &spec),
        Err(ConstraintError::UnknownField {
            dependent: name("chi"),
            field: name("nope"),
        })
    );
    spec.fields.pop();
    spec.fields.push(onsager_codegen::model::FieldDecl {
        name: name("chi"),
        kind: FieldKind::Dependent(LinearConstraint {
            constant: 1.0,
            terms: vec![(-1.0, name("phi"))],
        }),
        doc: String::new(),
    });
    spec.fields.push(onsager_codegen::model::FieldDecl {
        name: name("omega"),
        kind: FieldKind::Dependent(LinearConstraint {
            constant: 0.0,
            terms: vec![(2.0, name("chi"))],
        }),
        doc: String::new(),
    });
    assert_eq!(
        eliminate_dependents(&Expr::field("omega"), &spec),
        Err(ConstraintError::DependentOnDependent {
            dependent: name("omega"),
            via: name("chi"),
        })
    );
}

#[test]
fn elimination_substitutes_values_and_gradients() {
    let spec = dissolutive_wetting(2);
    let e = Expr::field("phi_V") * Expr::grad("x_C", 1) + Expr::field("x_C").ln();
    let el = eliminate_dependents(&e, &spec).unwrap();
    let mut env = Env::new();
    env.set_field("phi_L", 0.2)
        .set_field("phi_S", 0.3)
        .set_field("x_A", 0.1)
        .set_field("x_B", 0.6)
        .set_grad("x_A", 1, 2.0)
        .set_grad("x_B", 1, -5.0);
    let expected = (1.0 - 0.2 - 0.3) * (-2.0 - -5.0) + (1.0f64 - 0.1 - 0.6).ln();
    assert_eq!(eval(&el, &env).unwrap(), expected);
    // Nothing dependent is left.
    assert_eq!(
        onsager_codegen::print::text(&el),
        "(1 - phi_L - phi_S) * (-∂_y(x_A) - ∂_y(x_B)) + ln(1 - x_A - x_B)"
    );
}

#[test]
fn axisymmetric_divergence_of_a_manufactured_flux() {
    let (rr, z) = (Expr::coord(0), Expr::coord(1));
    // F = (r² z, sin(r) z²): ∇·F = (1/r)∂(r·r²z)/∂r + ∂(sin r z²)/∂z = 3 r z + 2 z sin r.
    let flux = [rr.clone().powi(2) * z.clone(), rr.sin() * z.powi(2)];
    let div = divergence(Geometry::Axisymmetric, &flux).unwrap();
    let cart = divergence(Geometry::Cartesian { dim: 2 }, &flux).unwrap();
    let mut r = rng(3);
    for _ in 0..200 {
        let (rv, zv) = (uniform(&mut r, 0.01, 3.0), uniform(&mut r, -2.0, 2.0));
        let mut env = Env::new();
        env.set_coord(0, rv).set_coord(1, zv);
        let hand = 3.0 * rv * zv + 2.0 * zv * rv.sin();
        let scale = 3.0 * (rv * zv).abs() + 2.0 * zv.abs();
        close(
            eval(&div, &env).unwrap(),
            hand,
            1e-14,
            scale,
            "axisymmetric",
        );
        // Cartesian: 2 r z + 2 z sin r.
        close(
            eval(&cart, &env).unwrap(),
            2.0 * rv * zv + 2.0 * zv * rv.sin(),
            1e-14,
            scale,
            "cartesian",
        );
    }
    assert_eq!(
        divergence(Geometry::Axisymmetric, &flux[..1]),
        Err(VariationalError::FluxLength {
            expected: 2,
            found: 1
        })
    );
}

#[test]
fn strong_form_of_allen_cahn_for_manufactured_fields() {
    let w = 1.3;
    let kappa = 0.7;
    let wprime = |phi: f64| 2.0 * w * phi * (1.0 - phi) * (1.0 - 2.0 * phi);
    // Cartesian 3D: φ = sin x cos y e^{z/2}, ∇²φ = (−1 − 1 + 1/4) φ.
    let spec = allen_cahn(3);
    let f = spec.bulk.clone() + spec.gradient.clone();
    let ff = variational_derivative(&f, "phi", 3).unwrap();
    let (x, y, z) = (Expr::coord(0), Expr::coord(1), Expr::coord(2));
    let g = x.sin() * y.cos() * (z * 0.5).exp();
    let strong = strong_form(&ff, Geometry::Cartesian { dim: 3 }, &[(name("phi"), g)]).unwrap();
    let mut r = rng(5);
    for _ in 0..200 {
        let c = [
            uniform(&mut r, -3.0, 3.0),
            uniform(&mut r, -3.0, 3.0),
            uniform(&mut r, -1.0, 1.0),
        ];
        let mut env = Env::new();
        env.set_param("W", w).set_param("kappa", kappa);
        for (a, v) in c.iter().enumerate() {
            env.set_coord(a, *v);
        }
        let phi = c[0].sin() * c[1].cos() * (c[2] * 0.5).exp();
        let hand = wprime(phi) - kappa * (-1.75 * phi);
        close(
            eval(&strong, &env).unwrap(),
            hand,
            1e-13,
            1.0 + hand.abs(),
            "3D strong form",
        );
    }
    // Axisymmetric: φ = cos(r) z, ∇²φ = φ_rr + φ_r / r + φ_zz = −cos(r) z − sin(r) z / r.
    let spec = allen_cahn(2);
    let f = spec.bulk.clone() + spec.gradient.clone();
    let ff = variational_derivative(&f, "phi", 2).unwrap();
    let g = Expr::coord(0).cos() * Expr::coord(1);
    let strong = strong_form(&ff, Geometry::Axisymmetric, &[(name("phi"), g)]).unwrap();
    for _ in 0..200 {
        let (rv, zv) = (uniform(&mut r, 0.05, 3.0), uniform(&mut r, -1.0, 1.0));
        let mut env = Env::new();
        env.set_param("W", w)
            .set_param("kappa", kappa)
            .set_coord(0, rv)
            .set_coord(1, zv);
        let phi = rv.cos() * zv;
        let lap = -rv.cos() * zv - rv.sin() * zv / rv;
        let hand = wprime(phi) - kappa * lap;
        let scale = 1.0 + (kappa * rv.sin() * zv / rv).abs() + hand.abs();
        close(
            eval(&strong, &env).unwrap(),
            hand,
            1e-13,
            scale,
            "axisymmetric strong form",
        );
    }
}

#[test]
fn strong_form_of_the_reference_model_matches_the_spec_gradient_term() {
    // With every bulk parameter zero the strong form of δG/δphi_L is the spec's
    // −ε_L² ∇²phi_L − ε_V² ∇²(phi_L + phi_S).
    let spec = dissolutive_wetting(2);
    let f = eliminate_dependents(&spec.gradient, &spec).unwrap();
    let ff = variational_derivative(&f, "phi_L", 2).unwrap();
    // phi_L = x² y, phi_S = sin(x) + y²: ∇²phi_L = 2y, ∇²phi_S = −sin x + 2.
    let (x, y) = (Expr::coord(0), Expr::coord(1));
    let fields = [
        (name("phi_L"), x.clone().powi(2) * y.clone()),
        (name("phi_S"), x.sin() + y.powi(2)),
    ];
    let strong = strong_form(&ff, Geometry::Cartesian { dim: 2 }, &fields).unwrap();
    let mut env = Env::with_param_defaults(&spec);
    let el = spec.param_default("eps_L2").unwrap();
    let ev = spec.param_default("eps_V2").unwrap();
    let mut r = rng(8);
    for _ in 0..100 {
        let (xv, yv) = (uniform(&mut r, -2.0, 2.0), uniform(&mut r, -2.0, 2.0));
        env.set_coord(0, xv).set_coord(1, yv);
        let hand = -el * 2.0 * yv - ev * (2.0 * yv - xv.sin() + 2.0);
        let scale = (el + ev) * (2.0 * yv.abs() + 3.0);
        close(
            eval(&strong, &env).unwrap(),
            hand,
            1e-14,
            scale,
            "spec gradient term",
        );
    }
    // The substituted flux is explicit in x: no field is left to bind.
    let sub = substitute_fields(&ff.flux[0], &fields).unwrap();
    let mut bare = Env::with_param_defaults(&spec);
    bare.set_coord(0, 0.5).set_coord(1, 0.25);
    assert!(eval(&sub, &bare).is_ok());
}

#[test]
fn variational_errors_are_named() {
    let f = Expr::param("k") * vector::grad_norm_sq("phi", 3);
    assert_eq!(
        variational_derivative(&f, "phi", 2),
        Err(VariationalError::AxisOutOfRange {
            field: name("phi"),
            axis: 2,
            dim: 2
        })
    );
    assert_eq!(
        variational_derivative(&f, "phi", 4),
        Err(VariationalError::DimOutOfRange(4))
    );
}

/// Composite Simpson rule of `g` over [a, b] with `n` (even) intervals.
fn simpson(a: f64, b: f64, n: usize, g: impl Fn(f64) -> f64) -> f64 {
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n)
        .map(|i| {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            w * g(a + i as f64 * h)
        })
        .sum();
    (g(a) + g(b) + inner) * h / 3.0
}

#[test]
fn strong_form_is_the_first_variation_of_the_functional() {
    // f(φ, ∇φ, x) = Wφ²(1−φ)² + κ/2|∇φ|² + c φ|∇φ|² sin x₀ + |∇φ|⁴/4: the flux depends
    // on φ, x₀ and nonlinearly on ∇φ. For η vanishing at the ends,
    // d/dε F[φ + εη] at ε = 0 equals ∫ (δF/δφ) η dV, with dV = dx (Cartesian) or
    // r dr (axisymmetric, φ = φ(r)): an independent check of the local part, the
    // flux and the geometry's divergence.
    let (w, kappa, c) = (1.3, 0.7, 0.4);
    let density = |phi: f64, dphi: f64, x: f64| {
        let g2 = dphi * dphi;
        w * phi * phi * (1.0 - phi).powi(2)
            + kappa / 2.0 * g2
            + c * phi * g2 * x.sin()
            + g2 * g2 / 4.0
    };
    let phi_sym = Expr::field("phi");
    let g2 = vector::grad_norm_sq("phi", 2);
    let f = Expr::param("W") * phi_sym.clone().powi(2) * (1.0 - phi_sym.clone()).powi(2)
        + Expr::param("kappa") / 2.0 * g2.clone()
        + Expr::param("c") * phi_sym * g2.clone() * Expr::coord(0).sin()
        + g2.powi(2) / 4.0;
    let ff = variational_derivative(&f, "phi", 2).unwrap();
    let mut env = Env::new();
    env.set_param("W", w)
        .set_param("kappa", kappa)
        .set_param("c", c)
        .set_coord(1, 0.0);

    // φ(x) = 0.5 + 0.3 sin 2x + 0.2 x², η(x) = sin²(π (x − a)/(b − a)) on [a, b].
    let (a, b) = (0.5, 1.5);
    let phi = |x: f64| 0.5 + 0.3 * (2.0 * x).sin() + 0.2 * x * x;
    let dphi = |x: f64| 0.6 * (2.0 * x).cos() + 0.4 * x;
    let k = std::f64::consts::PI / (b - a);
    let eta = |x: f64| (k * (x - a)).sin().powi(2);
    let deta = |x: f64| 2.0 * k * (k * (x - a)).sin() * (k * (x - a)).cos();
    let x0 = Expr::coord(0);
    let g = 0.5 + 0.3 * (2.0 * x0.clone()).sin() + 0.2 * x0.clone() * x0;

    for (geom, weight) in [
        (
            Geometry::Cartesian { dim: 2 },
            (|_x: f64| 1.0) as fn(f64) -> f64,
        ),
        (Geometry::Axisymmetric, (|r: f64| r) as fn(f64) -> f64),
    ] {
        let strong = strong_form(&ff, geom, &[(name("phi"), g.clone())]).unwrap();
        let n = 2000;
        let functional = |eps: f64| {
            simpson(a, b, n, |x| {
                density(phi(x) + eps * eta(x), dphi(x) + eps * deta(x), x) * weight(x)
            })
        };
        // Richardson-extrapolated central difference in ε.
        let d = |h: f64| (functional(h) - functional(-h)) / (2.0 * h);
        let first_variation = (4.0 * d(5e-4) - d(1e-3)) / 3.0;
        let projected = simpson(a, b, n, |x| {
            let mut e = env.clone();
            e.set_coord(0, x);
            eval(&strong, &e).unwrap() * eta(x) * weight(x)
        });
        close(
            first_variation,
            projected,
            1e-9,
            1.0 + projected.abs(),
            &format!("{geom:?}"),
        );
    }
}

#[test]
fn general_linear_constraints_and_their_chain_rule() {
    // chi = 2 − 0.5 a + 3 b + c: values, gradients and the chain rule of ∂/∂a.
    let mut spec = allen_cahn(2);
    for n in ["a", "b", "c"] {
        spec.fields.push(onsager_codegen::model::FieldDecl {
            name: name(n),
            kind: FieldKind::Phase,
            doc: String::new(),
        });
    }
    spec.fields.push(onsager_codegen::model::FieldDecl {
        name: name("chi"),
        kind: FieldKind::Dependent(LinearConstraint {
            constant: 2.0,
            terms: vec![(-0.5, name("a")), (3.0, name("b")), (1.0, name("c"))],
        }),
        doc: String::new(),
    });
    let f = Expr::field("chi").powi(3) + Expr::param("k") / 2.0 * vector::grad_norm_sq("chi", 2);
    let el = eliminate_dependents(&f, &spec).unwrap();
    let ff = variational_derivative(&el, "a", 2).unwrap();
    let mut r = rng(123);
    for _ in 0..100 {
        let mut env = Env::new();
        let k = uniform(&mut r, 0.1, 2.0);
        env.set_param("k", k);
        let vals: Vec<f64> = (0..3).map(|_| uniform(&mut r, -1.0, 1.0)).collect();
        let mut grads = [[0.0; 2]; 3];
        for (i, n) in ["a", "b", "c"].iter().enumerate() {
            env.set_field(n, vals[i]);
            for (ax, g) in grads[i].iter_mut().enumerate() {
                *g = uniform(&mut r, -1.0, 1.0);
                env.set_grad(n, ax, *g);
            }
        }
        let chi = 2.0 - 0.5 * vals[0] + 3.0 * vals[1] + vals[2];
        let gchi: Vec<f64> = (0..2)
            .map(|ax| -0.5 * grads[0][ax] + 3.0 * grads[1][ax] + grads[2][ax])
            .collect();
        let hand_f = chi.powi(3) + k / 2.0 * (gchi[0] * gchi[0] + gchi[1] * gchi[1]);
        close(
            eval(&el, &env).unwrap(),
            hand_f,
            1e-14,
            1.0 + hand_f.abs() + 30.0,
            "f",
        );
        // ∂f/∂a = 3 chi² · (−0.5), ∂f/∂(∂_x a) = k ∂_x chi · (−0.5).
        close(
            eval(&ff.local, &env).unwrap(),
            -1.5 * chi * chi,
            1e-14,
            1.5 * chi * chi + 1.0,
            "local",
        );
        for (flux, g) in ff.flux.iter().zip(&gchi) {
            close(
                eval(flux, &env).unwrap(),
                -0.5 * k * g,
                1e-14,
                k * 5.0,
                "flux",
            );
        }
    }
}
