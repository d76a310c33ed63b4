//! Declarative tests of parsing and lowering: one model line in, the IR it must
//! mean out, checked against hand-built trees or by evaluation at seeded states.

use std::collections::HashMap;

use super::lower::{lower, Lowered};
use super::syntax::ModelAst;
use crate::expr::{BinaryOp, Expr, Node, UnaryOp};
use crate::model::{Evolution, FieldKind, LinearConstraint, Mobility};

/// A fixed preamble: phases a, b with dependent c = 1 − a − b, species x, y with
/// dependent z = 1 − x − y, parameters R = 2 and S = −0.5·R.
const PRE: &str = "pub struct T; param R = 2; param S = -0.5 * R; phase a; phase b; \
                   dependent c = 1 - a - b; species x; species y; dependent z = 1 - x - y; \
                   evolve (a, b) = allen_cahn(1); evolve (x, y) = onsager([[1, 0], [0, 1]], 1);";

fn lowered(src: &str, dim: usize) -> Lowered {
    let ast: ModelAst = syn::parse_str(src).expect("parses");
    match lower(&ast, dim) {
        Ok(l) => l,
        Err(e) => panic!(
            "lowering failed: {:?}",
            e.into_iter().map(|e| e.to_string()).collect::<Vec<_>>()
        ),
    }
}

/// The bulk energy of `PRE` plus `energy bulk = <body>;` and any extra items.
fn bulk(items: &str) -> Expr {
    lowered(&format!("{PRE} {items}"), 2).spec.bulk
}

fn errors(src: &str, dim: usize) -> Vec<String> {
    let ast: ModelAst = syn::parse_str(src).expect("parses");
    match lower(&ast, dim) {
        Ok(_) => vec![],
        Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
    }
}

/// A point of state: field values, gradients, coordinates, parameters.
struct State {
    value: HashMap<String, f64>,
    grad: HashMap<(String, usize), f64>,
    coord: [f64; 3],
    param: HashMap<String, f64>,
}

fn eval(e: &Expr, s: &State) -> f64 {
    match e.node() {
        Node::Num(v) => *v,
        Node::Param(n) => s.param[&**n],
        Node::Field(n) => s.value[&**n],
        Node::Grad(n, a) => s.grad[&(n.to_string(), *a)],
        Node::Coord(a) => s.coord[*a],
        Node::Unary(op, a) => {
            let a = eval(a, s);
            match op {
                UnaryOp::Neg => -a,
                UnaryOp::Sqrt => a.sqrt(),
                UnaryOp::Ln => a.ln(),
                UnaryOp::Exp => a.exp(),
                UnaryOp::Tanh => a.tanh(),
                UnaryOp::Abs => a.abs(),
                UnaryOp::Sin => a.sin(),
                UnaryOp::Cos => a.cos(),
            }
        }
        Node::Binary(op, a, b) => {
            let (a, b) = (eval(a, s), eval(b, s));
            match op {
                BinaryOp::Add => a + b,
                BinaryOp::Sub => a - b,
                BinaryOp::Mul => a * b,
                BinaryOp::Div => a / b,
                BinaryOp::Pow => a.powf(b),
                BinaryOp::Min => a.min(b),
                BinaryOp::Max => a.max(b),
                BinaryOp::Atan2 => a.atan2(b),
            }
        }
        Node::Powi(a, n) => eval(a, s).powi(*n),
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            if cmp.holds(eval(lhs, s), eval(rhs, s)) {
                eval(then, s)
            } else {
                eval(otherwise, s)
            }
        }
    }
}

/// Seeded states (a small LCG: the test needs no statistical quality).
fn states(n: usize) -> Vec<State> {
    let mut seed: u64 = 0x5eed_1234;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64) / ((1u64 << 53) as f64)
    };
    (0..n)
        .map(|_| {
            let (a, b, x, y) = (
                0.4 * next() + 0.05,
                0.4 * next() + 0.05,
                0.4 * next() + 0.05,
                0.4 * next() + 0.05,
            );
            let mut value = HashMap::new();
            for (k, v) in [
                ("a", a),
                ("b", b),
                ("c", 1.0 - a - b),
                ("x", x),
                ("y", y),
                ("z", 1.0 - x - y),
            ] {
                value.insert(k.to_string(), v);
            }
            let mut grad = HashMap::new();
            for f in ["a", "b", "x", "y"] {
                for ax in 0..3 {
                    grad.insert((f.to_string(), ax), 2.0 * next() - 1.0);
                }
            }
            let param = HashMap::from([("R".to_string(), 2.0), ("S".to_string(), -1.0)]);
            State {
                value,
                grad,
                coord: [next(), next(), next()],
                param,
            }
        })
        .collect()
}

fn assert_close(got: f64, want: f64, what: &str) {
    let tol = 1e-13 * (1.0 + want.abs());
    assert!((got - want).abs() <= tol, "{what}: got {got}, want {want}");
}

#[test]
fn arithmetic_lowers_to_the_ir_tree() {
    let a = Expr::field("a");
    let r = Expr::param("R");
    assert_eq!(bulk("energy bulk = a + R;"), a.clone() + r.clone());
    assert_eq!(
        bulk("energy bulk = -a * 3 / R;"),
        (-a.clone() * 3.0) / r.clone()
    );
    assert_eq!(bulk("energy bulk = a.powi(3);"), a.clone().powi(3));
    assert_eq!(bulk("energy bulk = powi(a, -2);"), a.clone().powi(-2));
    assert_eq!(bulk("energy bulk = a.powf(R);"), a.clone().pow(r.clone()));
    assert_eq!(bulk("energy bulk = ln(c);"), Expr::field("c").ln());
    assert_eq!(
        bulk("energy bulk = x.ln() * exp(y);"),
        Expr::field("x").ln() * Expr::field("y").exp()
    );
    assert_eq!(
        bulk("energy bulk = atan2(a, b);"),
        a.clone().atan2(Expr::field("b"))
    );
    assert_eq!(
        bulk("energy bulk = a.min(R).max(1);"),
        a.clone().min(r.clone()).max(Expr::num(1.0))
    );
    assert_eq!(
        bulk("energy bulk = 2 * PI;"),
        Expr::num(2.0) * Expr::num(std::f64::consts::PI)
    );
    assert_eq!(bulk("energy bulk = coord(1);"), Expr::coord(1));
    assert_eq!(
        bulk("energy bulk = if a <= 0.8 { a } else { R };"),
        Expr::select(
            crate::expr::Cmp::Le,
            a.clone(),
            Expr::num(0.8),
            a.clone(),
            r.clone()
        )
    );
    assert_eq!(
        bulk("energy bulk = if a < 0.2 { 1 } else if a > 0.7 { 2 } else { 3 };"),
        Expr::select(
            crate::expr::Cmp::Lt,
            a.clone(),
            Expr::num(0.2),
            Expr::num(1.0),
            Expr::select(
                crate::expr::Cmp::Gt,
                a.clone(),
                Expr::num(0.7),
                Expr::num(2.0),
                Expr::num(3.0)
            )
        )
    );
}

#[test]
fn helpers_and_lets_are_inlined() {
    let a = Expr::field("a");
    let b = Expr::field("b");
    assert_eq!(
        bulk("fn P(p) = p.powi(2) * (3 - 2 * p); energy bulk = P(a);"),
        a.clone().powi(2) * (Expr::num(3.0) - Expr::num(2.0) * a.clone())
    );
    // A helper sees the lets and helpers declared before it; a let shadows nothing.
    assert_eq!(
        bulk("let k = R * b; fn g(u, v) = u * k + v; fn h(w) = g(w, w); let e = h(a); energy bulk = e;"),
        a.clone() * (Expr::param("R") * b.clone()) + a.clone()
    );
}

#[test]
fn parameter_defaults_are_constant_expressions_of_earlier_parameters() {
    let l = lowered(
        &format!("{PRE} param G = -5.0e3; param H = -G / 4 + R; energy bulk = a;"),
        2,
    );
    let defaults: Vec<(String, f64)> = l
        .spec
        .params
        .iter()
        .map(|p| (p.name.to_string(), p.default))
        .collect();
    assert_eq!(
        defaults,
        [
            ("R".to_string(), 2.0),
            ("S".to_string(), -1.0),
            ("G".to_string(), -5000.0),
            ("H".to_string(), 1252.0)
        ]
    );
}

#[test]
fn constraints_are_linear_forms_over_independent_fields() {
    let l = lowered(
        "pub struct T; phase a; phase b; dependent c = 0.5 - (a + 2 * b) + a / 4; \
         evolve (a, b) = allen_cahn(1); energy bulk = c;",
        2,
    );
    assert_eq!(
        l.spec.field("c").unwrap().kind,
        FieldKind::Dependent(LinearConstraint {
            constant: 0.5,
            terms: vec![
                (-0.75, crate::expr::name("a")),
                (-2.0, crate::expr::name("b"))
            ],
        })
    );
    assert_eq!(
        l.spec
            .independent()
            .map(|f| f.name.to_string())
            .collect::<Vec<_>>(),
        ["a", "b"]
    );
}

#[test]
fn vectors_lower_to_components_and_dependent_gradients_through_the_constraint() {
    for dim in 1..=3 {
        let l = lowered(
            &format!(
                "{PRE} energy bulk = a; energy gradient = R / 2 * norm_sq(grad(c)) \
                 + dot(grad(a), grad(x) + 2 * grad(y)) - norm_sq(grad(z) / R);"
            ),
            dim,
        );
        for s in states(20) {
            let g = |f: &str, ax: usize| s.grad[&(f.to_string(), ax)];
            let want: f64 = (0..dim)
                .map(|i| {
                    let gc = -g("a", i) - g("b", i);
                    let gz = -g("x", i) - g("y", i);
                    1.0 * gc * gc + g("a", i) * (g("x", i) + 2.0 * g("y", i)) - (gz / 2.0).powi(2)
                })
                .sum();
            assert_close(
                eval(&l.spec.gradient, &s),
                want,
                &format!("gradient energy in {dim}D"),
            );
        }
    }
}

#[test]
fn the_reference_bulk_energy_evaluates_like_its_formula() {
    let src = "pub struct W; param RT = 3.7; param W_AB = 1.3; phase p; phase q; \
               dependent r = 1 - p - q; species x; species y; dependent z = 1 - x - y; \
               fn P(s) = s.powi(3) * (10 - 15 * s + 6 * s.powi(2)); \
               fn g(ga, gb, gc) = x * ga + y * gb + z * gc + RT * (x * ln(x) + y * ln(y) + z * ln(z)); \
               let G_p = g(1, 2, 3); let G_q = g(-1, 0.5, 2); let G_r = g(0, 0, 1); \
               energy bulk = (1 - P(p) - P(q)) * G_r + P(p) * G_p + P(q) * G_q + W_AB * p.powi(2) * r^2; \
               evolve (p, q) = allen_cahn(1); evolve (x, y) = onsager(substitutional([x, y, z], [1, 1, 1]), 1);";
    // `^` is rejected; the same model with `.powi(2)` lowers.
    let errs = errors(src, 2);
    assert_eq!(
        errs,
        ["`^` is Rust's bitwise xor, not a power: use .powi(n) or pow(a, b)"]
    );
    let l = lowered(&src.replace("r^2", "r.powi(2)"), 2);
    let mut st = states(30);
    for s in &mut st {
        for (from, to) in [("a", "p"), ("b", "q"), ("c", "r")] {
            let v = s.value[from];
            s.value.insert(to.to_string(), v);
        }
        s.param = HashMap::from([("RT".to_string(), 3.7), ("W_AB".to_string(), 1.3)]);
        let v = |n: &str| s.value[n];
        let pp = |t: f64| t.powi(3) * (10.0 - 15.0 * t + 6.0 * t * t);
        let g = |ga: f64, gb: f64, gc: f64| {
            v("x") * ga
                + v("y") * gb
                + v("z") * gc
                + 3.7 * (v("x") * v("x").ln() + v("y") * v("y").ln() + v("z") * v("z").ln())
        };
        let want = (1.0 - pp(v("p")) - pp(v("q"))) * g(0.0, 0.0, 1.0)
            + pp(v("p")) * g(1.0, 2.0, 3.0)
            + pp(v("q")) * g(-1.0, 0.5, 2.0)
            + 1.3 * v("p").powi(2) * v("r").powi(2);
        assert_close(eval(&l.spec.bulk, s), want, "reference-like bulk energy");
    }
}

#[test]
fn evolution_laws_lower_to_their_declarations() {
    let l = lowered(
        "pub struct T; param M = 5; param V = 0.1; phase p; species x; species y; dependent z = 1 - x - y; \
         species c; evolve p = allen_cahn(M * p); evolve (x, y) = onsager(substitutional([x, y, z], [1, 2, M]), V); \
         evolve c = cahn_hilliard(M); energy bulk = p;",
        2,
    );
    let f = Expr::field;
    assert_eq!(
        l.spec.evolution,
        [
            Evolution::AllenCahn {
                field: crate::expr::name("p"),
                mobility: Expr::param("M") * f("p")
            },
            Evolution::Conserved {
                fields: vec![crate::expr::name("x"), crate::expr::name("y")],
                mobility: Mobility::Substitutional {
                    fractions: vec![f("x"), f("y"), f("z")],
                    mobilities: vec![Expr::num(1.0), Expr::num(2.0), Expr::param("M")],
                },
                scale: Expr::param("V"),
            },
            Evolution::Conserved {
                fields: vec![crate::expr::name("c")],
                mobility: Mobility::Scalar(Expr::param("M")),
                scale: Expr::num(1.0),
            },
        ]
    );
    assert!(l.spec.flow.is_none());
    assert_eq!(l.spec.gradient, Expr::num(0.0));
}

#[test]
fn every_error_of_a_model_is_collected() {
    let errs = errors(
        &format!(
            "{PRE} param R = 3; energy bulk = q + ln(a, b) + a / 0.0 + P(a) ^ 2; \
             energy gradient = grad(a); fn P(u, v) = u * v; density = a;"
        ),
        2,
    );
    assert_eq!(
        errs,
        [
            "`R` is declared twice",
            "unknown name `q`: not a declared parameter, field, `let` binding or helper argument",
            "`ln` takes 1 argument(s) but 2 were given",
            "division by a literal zero",
            "helper `P` is used before its declaration",
            "`^` is Rust's bitwise xor, not a power: use .powi(n) or pow(a, b)",
            "the gradient energy density must be a scalar, but this is a vector of 2 components",
            "`density` without `viscosity`: flow coupling declares both or neither",
        ]
    );
}

#[test]
fn declaration_errors() {
    let one = |items: &str| errors(&format!("{PRE} energy bulk = a; {items}"), 2);
    assert_eq!(one("evolve c = allen_cahn(1);"), ["`c` is a dependent field (c = 1 - a - b): it has no evolution law of its own; evolve the independent fields"]);
    assert_eq!(one("dependent w = a * b;"), ["a dependent field must be a constant plus a sum of independent fields with literal coefficients, e.g. `1 - a - 2 * b`"]);
    assert_eq!(
        one("species s;"),
        ["field `s` has no evolution law: add `evolve s = …;`"]
    );
    assert_eq!(
        one("param mu_a = 1;"),
        ["names starting with `mu_` are reserved for the derived potentials μ_ψ"]
    );
    assert_eq!(
        one("fn f(u) = u; let k = f(1, 2);"),
        ["helper `f` takes 1 argument(s) but 2 were given"]
    );
    assert_eq!(one("let k = 1; fn k(u) = u;"), ["`k` is declared twice"]);
    assert_eq!(one("species s; evolve s = allen_cahn(1);"), ["`s` is a conserved species: `allen_cahn` is for phase fields; use diffusion, cahn_hilliard or onsager"]);
    assert_eq!(
        one("evolve a = allen_cahn(2);"),
        ["`a` already has an evolution law"]
    );
    assert_eq!(
        one("evolve w = allen_cahn(2);"),
        ["unknown field `w`: declare it with `phase` or `species`"]
    );
    assert_eq!(one("param Q = a;"), ["`a` is not an earlier parameter: a parameter default must be a constant expression of literals, `PI` and earlier parameters"]);
    assert_eq!(
        one("param Q = U; param U = 1;"),
        ["parameter `U` is declared later: a default may only use earlier parameters"]
    );
    assert_eq!(one("let k = foo(a);"), ["unknown function `foo`: built-ins are ln, exp, sqrt, tanh, abs, sin, cos, min, max, pow, powi, atan2, grad, dot, norm_sq, coord"]);
    assert_eq!(one("let k = a.powi(R);"), ["the exponent of `powi` must be an integer literal (use `powf`/`pow` for a real exponent)"]);
    assert_eq!(
        one("let k = if a < b { a };"),
        ["an `if` needs an `else`: the expression must have a value everywhere"]
    );
    assert_eq!(
        one("let k = a < b;"),
        ["a comparison is only allowed as the condition of an `if … { … } else { … }`"]
    );
    assert_eq!(
        one("let k = grad(a) * grad(b);"),
        ["cannot multiply two vectors: use dot(u, v)"]
    );
    assert_eq!(
        one("let k = ln(grad(a));"),
        ["the argument of `ln` must be a scalar, but this is a vector of 2 components"]
    );
    assert_eq!(
        one("let k = grad(R);"),
        ["`R` is a parameter, not a field: `grad` takes a field"]
    );
    assert_eq!(one("energy bulk = b;"), ["`energy bulk` is declared twice"]);
    assert_eq!(
        errors("pub struct T; species x; species y; dependent z = 1 - x - y; energy bulk = x; evolve (x, y) = onsager(substitutional([x, z], [1, 1]), 1);", 2),
        ["the fractions of a substitutional mobility are the group's fields in order, then the dependent one: [x, y, DEPENDENT]"]
    );
    assert_eq!(
        errors("pub struct T; species x; species y; energy bulk = x; evolve (x, y) = onsager([[1, 0]], 1);", 2),
        ["the Onsager matrix of 2 field(s) needs 2 rows, got 1"]
    );
    assert_eq!(
        errors("phase a; energy bulk = a; evolve a = allen_cahn(1);", 2),
        ["a model needs a `pub struct Name;` item naming the generated type"]
    );
}

#[test]
fn dimension_dependent_constructs() {
    let src = format!("{PRE} energy bulk = coord(1) * grad(a)[1];");
    assert_eq!(
        errors(&src, 1),
        [
            "coord(1) does not exist in 1 dimension(s)",
            "index 1 is out of range for a vector of 1 components"
        ]
    );
    assert!(errors(&src, 2).is_empty());
    assert!(errors(&src, 3).is_empty());
    assert_eq!(
        lowered(&src, 3).spec.bulk,
        Expr::coord(1) * Expr::grad("a", 1)
    );
}

#[test]
fn domain_facts_are_the_unguarded_logarithm_and_power_arguments() {
    use super::domain::domain_assumptions;
    // ln(x), ln(z) and the real power of y are unconditional; ln(b) is guarded by
    // the `if`, sqrt(a) needs only ≥ 0 and the division a nonzero divisor: no facts.
    let spec = lowered(
        &format!(
            "{PRE} energy bulk = x * ln(x) + z * ln(z) + pow(y, 1.5) + sqrt(a) + R / (1 + x) \
             + if a < 0.5 {{ ln(b) }} else {{ 0 }} + x * ln(x);"
        ),
        2,
    )
    .spec;
    let f = Expr::field;
    let want = [f("x"), 1.0 - f("x") - f("y"), f("y")];
    let got = domain_assumptions(&spec).positive;
    assert_eq!(
        got.iter().map(crate::print::text).collect::<Vec<_>>(),
        want.iter().map(crate::print::text).collect::<Vec<_>>()
    );
}
