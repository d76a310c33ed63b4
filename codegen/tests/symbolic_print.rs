//! Printing (one line of input, the expected text and LaTeX) and the interpreter's
//! f64 semantics (each node against the std operation it documents, bit for bit).

mod common;

use common::{rng, uniform};
use onsager_codegen::expr::{name, BinaryOp, Cmp, Expr, UnaryOp};
use onsager_codegen::interp::{eval, Env, EvalError};
use onsager_codegen::print::{latex, name_latex, text};

fn f(n: &str) -> Expr {
    Expr::field(n)
}
fn p(n: &str) -> Expr {
    Expr::param(n)
}

#[test]
fn text_cases() {
    let (a, b, c) = (f("a"), f("b"), f("c"));
    let cases: Vec<(Expr, &str)> = vec![
        (a.clone() + b.clone() + c.clone(), "a + b + c"),
        (a.clone() + (b.clone() + c.clone()), "a + (b + c)"),
        (a.clone() - (b.clone() - c.clone()), "a - (b - c)"),
        ((a.clone() + b.clone()) * c.clone(), "(a + b) * c"),
        (a.clone() * b.clone() / c.clone(), "a * b / c"),
        (a.clone() / (b.clone() * c.clone()), "a / (b * c)"),
        (-(a.clone() * b.clone()), "-(a * b)"),
        (-a.clone() * b.clone(), "-a * b"),
        ((-a.clone()).powi(2), "(-a)^2"),
        (-(a.clone().powi(2)), "-a^2"),
        ((a.clone() + b.clone()).powi(-1), "(a + b)^(-1)"),
        (a.clone().pow(b.clone() + 1.0), "a^(b + 1)"),
        (a.clone().powi(2).powi(3), "(a^2)^3"),
        (Expr::num(2.67e-13) * p("M"), "2.67e-13 * M"),
        (Expr::num(0.5) * Expr::num(-3.0), "0.5 * -3"),
        (Expr::grad("phi_L", 0) * Expr::coord(1), "∂_x(phi_L) * y"),
        ((a.clone() - b.clone()).abs().sqrt(), "sqrt(|a - b|)"),
        (a.clone().min(b.clone()).ln(), "ln(min(a, b))"),
        (a.clone().atan2(b.clone()), "atan2(a, b)"),
        (
            Expr::select(
                Cmp::Le,
                f("phi_S"),
                Expr::num(0.8),
                a.clone(),
                b.clone().tanh(),
            ),
            "(phi_S <= 0.8 ? a : tanh(b))",
        ),
    ];
    for (e, want) in cases {
        assert_eq!(text(&e), want, "{e:?}");
    }
}

#[test]
fn latex_cases() {
    let cases: Vec<(Expr, &str)> = vec![
        (f("phi_L"), "\\phi_{L}"),
        (f("x_A"), "x_{A}"),
        (f("mu_phi_L"), "\\mu_{\\phi_{L}}"),
        (p("eps_V").powi(2), "\\epsilon_{V}^{2}"),
        (p("W_LSV"), "W_{LSV}"),
        (p("kappa"), "\\kappa"),
        (p("V_m"), "V_{m}"),
        (Expr::grad("phi_L", 0), "\\partial_{x} \\phi_{L}"),
        (Expr::grad("mu_x_B", 2), "\\partial_{z} \\mu_{x_{B}}"),
        (f("a") / (f("b") + 1.0), "\\frac{a}{b + 1}"),
        ((f("x_A")).ln() * f("x_A"), "\\ln\\left(x_{A}\\right) x_{A}"),
        (Expr::num(2.0) * f("a").exp(), "2 \\exp\\left(a\\right)"),
        (f("a") * Expr::num(3.0), "a \\cdot 3"),
        ((f("a") - f("b")).abs(), "\\left|a - b\\right|"),
        (f("a").sqrt(), "\\sqrt{a}"),
        ((f("a") + f("b")).powi(3), "\\left(a + b\\right)^{3}"),
        (f("a").tanh(), "\\tanh\\left(a\\right)"),
        (Expr::num(2.67e-13), "2.67 \\times 10^{-13}"),
        (
            Expr::select(Cmp::Gt, f("phi_S"), Expr::num(0.8), p("eta_S"), p("eta_L")),
            "\\begin{cases} \\eta_{S} & \\text{if } \\phi_{S} > 0.8 \\\\ \\eta_{L} & \\text{otherwise} \\end{cases}",
        ),
    ];
    for (e, want) in cases {
        assert_eq!(latex(&e), want, "{e:?}");
    }
    assert_eq!(name_latex("M_phi_L"), "M_{\\phi_{L}}");
    assert_eq!(name_latex("rho"), "\\rho");
}

/// A point with every leaf the semantics test reads.
fn env(a: f64, b: f64) -> Env {
    let mut e = Env::new();
    e.set_field("a", a).set_field("b", b);
    e
}

#[test]
fn interpreter_is_the_documented_f64_operation() {
    let (a, b) = (f("a"), f("b"));
    type Unary = fn(f64) -> f64;
    type Binary = fn(f64, f64) -> f64;
    let unary: [(UnaryOp, Unary); 8] = [
        (UnaryOp::Neg, |x| -x),
        (UnaryOp::Sqrt, f64::sqrt),
        (UnaryOp::Ln, f64::ln),
        (UnaryOp::Exp, f64::exp),
        (UnaryOp::Tanh, f64::tanh),
        (UnaryOp::Abs, f64::abs),
        (UnaryOp::Sin, f64::sin),
        (UnaryOp::Cos, f64::cos),
    ];
    let binary: [(BinaryOp, Binary); 8] = [
        (BinaryOp::Add, |x, y| x + y),
        (BinaryOp::Sub, |x, y| x - y),
        (BinaryOp::Mul, |x, y| x * y),
        (BinaryOp::Div, |x, y| x / y),
        (BinaryOp::Pow, f64::powf),
        (BinaryOp::Min, f64::min),
        (BinaryOp::Max, f64::max),
        (BinaryOp::Atan2, f64::atan2),
    ];
    let mut r = rng(2026);
    for _ in 0..500 {
        let (x, y) = (uniform(&mut r, -4.0, 4.0), uniform(&mut r, -4.0, 4.0));
        let en = env(x, y);
        for (op, g) in unary {
            let e = Expr::new(onsager_codegen::Node::Unary(op, a.clone()));
            assert_eq!(
                eval(&e, &en).unwrap().to_bits(),
                g(x).to_bits(),
                "{op:?}({x})"
            );
        }
        for (op, g) in binary {
            let e = Expr::new(onsager_codegen::Node::Binary(op, a.clone(), b.clone()));
            assert_eq!(
                eval(&e, &en).unwrap().to_bits(),
                g(x, y).to_bits(),
                "{op:?}({x}, {y})"
            );
        }
        for n in [-3, -1, 0, 2, 7] {
            assert_eq!(
                eval(&a.clone().powi(n), &en).unwrap().to_bits(),
                x.powi(n).to_bits()
            );
        }
        for cmp in [Cmp::Lt, Cmp::Le, Cmp::Gt, Cmp::Ge] {
            let e = Expr::select(cmp, a.clone(), b.clone(), a.clone(), b.clone().exp());
            let want = if cmp.holds(x, y) { x } else { y.exp() };
            assert_eq!(eval(&e, &en).unwrap().to_bits(), want.to_bits());
        }
    }
    // Select evaluates the chosen branch only: the other may read an unbound leaf.
    let e = Expr::select(Cmp::Lt, a.clone(), b.clone(), a.clone(), f("unbound"));
    assert_eq!(eval(&e, &env(1.0, 2.0)), Ok(1.0));
    assert_eq!(
        eval(&e, &env(3.0, 2.0)),
        Err(EvalError::UnboundField(name("unbound")))
    );
    // Comparisons with NaN are false.
    let e = Expr::select(Cmp::Le, a.clone(), b, Expr::num(1.0), Expr::num(2.0));
    assert_eq!(eval(&e, &env(f64::NAN, 0.0)), Ok(2.0));
}

#[test]
fn unbound_leaves_are_named() {
    let en = Env::new();
    assert_eq!(eval(&p("W"), &en), Err(EvalError::UnboundParam(name("W"))));
    assert_eq!(
        eval(&Expr::grad("phi", 1), &en),
        Err(EvalError::UnboundGrad(name("phi"), 1))
    );
    assert_eq!(eval(&Expr::coord(2), &en), Err(EvalError::UnboundCoord(2)));
    assert_eq!(
        EvalError::UnboundGrad(name("phi"), 1).to_string(),
        "gradient component 1 of field `phi` has no value"
    );
}
