//! Univariate integer polynomials: recognition and the factored Horner form
//! c · x^a (1 − x)^b q(x), as one-line cases (input → expected form), checked
//! against the coefficients expanded by hand and, for random polynomials, against
//! the input's value at seeded points; and the simplifier's use of the form.

use onsager_codegen::cost::tree_cost;
use onsager_codegen::expr::{Expr, Var};
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::polynomial::{factored, polynomial, Polynomial, PolynomialMemo};
use onsager_codegen::simplify::{simplify, Limits};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn p() -> Expr {
    Expr::field("p")
}

fn poly(e: &Expr) -> Option<Polynomial> {
    polynomial(e, &mut PolynomialMemo::new())
}

fn form(e: &Expr) -> Option<Expr> {
    poly(e).and_then(|q| factored(&q))
}

/// The interpolation's derivative as `diff` leaves it:
/// 3p²(10 − 15p + 6p²) + p³(−15 + 6 · 2p).
fn interpolation_derivative() -> Expr {
    3.0 * p().powi(2) * (10.0 - 15.0 * p() + 6.0 * p().powi(2))
        + p().powi(3) * (-15.0 + 6.0 * (2.0 * p()))
}

#[test]
fn coefficients_are_the_hand_expansion() {
    let with = |c: &[i128]| Polynomial {
        x: Some(Var::Field("p".into())),
        coefficients: c.to_vec(),
    };
    // P′(p) = 30p² − 60p³ + 30p⁴.
    assert_eq!(
        poly(&interpolation_derivative()),
        Some(with(&[0, 0, 30, -60, 30]))
    );
    // (1 − p)³ = 1 − 3p + 3p² − p³.
    assert_eq!(poly(&(1.0 - p()).powi(3)), Some(with(&[1, -3, 3, -1])));
    // p − p = 0 in no variable that matters: no coefficients.
    assert_eq!(poly(&(p() - p())).map(|q| q.coefficients), Some(vec![]));
}

#[test]
fn factored_forms_one_line() {
    let one_minus = || 1.0 - p();
    // (input, expected factored form)
    let cases: Vec<(Expr, Expr)> = vec![
        // 30p²(1 − p)² with equal powers as (p(1 − p))².
        (
            interpolation_derivative(),
            30.0 * (p() * one_minus()).powi(2),
        ),
        // P(p) = p³(10 − 15p + 6p²) in Horner form.
        (
            p().powi(3) * (10.0 - 15.0 * p() + 6.0 * p().powi(2)),
            p().powi(3) * (10.0 + p() * (-15.0 + 6.0 * p())),
        ),
        // 2 − 4p + 2p² = 2(1 − p)².
        (
            2.0 - 4.0 * p() + 2.0 * p().powi(2),
            2.0 * one_minus().powi(2),
        ),
        // p³ − 2p⁴ + p⁵ = p³(1 − p)².
        (
            p().powi(3) - 2.0 * p().powi(4) + p().powi(5),
            p().powi(3) * one_minus().powi(2),
        ),
        // −3p² + 3p³ = −3p²(1 − p).
        (
            3.0 * p().powi(3) - 3.0 * p().powi(2),
            -3.0 * (p().powi(2) * one_minus()),
        ),
        // 1 + p² keeps its constant, zero linear term skipped: 1 + p·p.
        (1.0 + p() * p(), 1.0 + p() * p()),
    ];
    for (input, want) in cases {
        assert_eq!(
            format!("{:?}", form(&input)),
            format!("{:?}", Some(want)),
            "factoring {input:?}"
        );
    }
}

#[test]
fn non_polynomials_and_low_degrees_have_no_form() {
    let q = Expr::field("q");
    for e in [
        p() / 2.0,
        p().ln() * p(),
        p() * q.clone() + p().powi(2),
        0.5 * p().powi(2),
        Expr::param("k") * p().powi(2),
        3.0 * p() + 1.0,
        // Degree 17 > MAX_DEGREE.
        p().powi(17) + p(),
    ] {
        assert_eq!(form(&e), None, "{e:?}");
    }
}

/// Σ c_k p^k built term by term, with random small integer coefficients, so the
/// form is compared against a differently shaped input.
fn random_polynomial(rng: &mut ChaCha8Rng) -> Expr {
    let degree = rng.gen_range(2..9);
    // Random roots at 0 and 1 make the factoring of x^a and (1 − x)^b fire.
    let base: Vec<i64> = (0..=degree).map(|_| rng.gen_range(-6..7)).collect();
    let a = rng.gen_range(0..3);
    let b = rng.gen_range(0..3);
    let mut e = Expr::sum(
        base.iter()
            .enumerate()
            .map(|(k, c)| (*c as f64) * p().powi(k as i32)),
    );
    if a > 0 {
        e = e * p().powi(a);
    }
    if b > 0 {
        e = e * (1.0 - p()).powi(b);
    }
    e
}

/// The value with every literal and leaf replaced by its absolute value and every
/// subtraction by an addition: a bound on the magnitude of every intermediate.
fn magnitude(e: &Expr, env: &Env) -> f64 {
    use onsager_codegen::expr::{BinaryOp, Node, UnaryOp};
    match e.node() {
        Node::Num(v) => v.abs(),
        Node::Field(_) => eval(e, env).unwrap().abs(),
        Node::Unary(UnaryOp::Neg, a) => magnitude(a, env),
        Node::Binary(BinaryOp::Add | BinaryOp::Sub, a, b) => magnitude(a, env) + magnitude(b, env),
        Node::Binary(BinaryOp::Mul, a, b) => magnitude(a, env) * magnitude(b, env),
        Node::Powi(a, n) => magnitude(a, env).powi(*n),
        other => panic!("not a polynomial node: {other:?}"),
    }
}

#[test]
fn factored_forms_keep_the_value() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut factored_count = 0;
    for _ in 0..400 {
        let e = random_polynomial(&mut rng);
        let Some(q) = poly(&e) else {
            panic!("{e:?} is a polynomial")
        };
        let Some(f) = factored(&q) else { continue };
        factored_count += 1;
        for _ in 0..8 {
            let x = rng.gen_range(-1.5..1.5);
            let mut env = Env::new();
            env.set_field("p", x);
            let (want, got) = (eval(&e, &env).unwrap(), eval(&f, &env).unwrap());
            // Forward error of either form: a few ulp per operation (≤ 40
            // operations at degree ≤ 12) times its largest intermediate.
            let bound = 1e-13 * magnitude(&e, &env).max(magnitude(&f, &env));
            assert!(
                (want - got).abs() <= bound,
                "{e:?}\n -> {f:?}\n at p = {x}: {want} vs {got} (bound {bound})"
            );
        }
    }
    assert!(factored_count > 300, "only {factored_count} forms");
}

#[test]
fn simplifier_finds_the_factored_interpolation_derivative() {
    let s = simplify(&[interpolation_derivative()], &Limits::default()).unwrap();
    // 30 (p(1 − p))²: a subtraction, two multiplications and a square.
    assert_eq!(tree_cost(&s.exprs[0]), 4.0, "{:?}", s.exprs[0]);
    let mut env = Env::new();
    for x in [0.1, 0.5, 0.93] {
        env.set_field("p", x);
        let want = 30.0 * (x * (1.0 - x)).powi(2);
        let got = eval(&s.exprs[0], &env).unwrap();
        assert!((got - want).abs() <= 1e-14 * want, "{got} vs {want}");
    }
}
