//! Common-subexpression elimination: each structurally equal value is computed once,
//! the program evaluates like the trees (bit for bit), the same input gives the same
//! program and the same emitted tokens, and a small model's emitted kernels match a
//! golden snapshot.

use onsager_codegen::cse::{straight_line, Leaf, Operand, Program, Stmt};
use onsager_codegen::emit::emit_program;
use onsager_codegen::expr::{BinaryOp, Cmp, Expr, UnaryOp, Var};
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::pipeline::compile;
use onsager_codegen::simplify::Limits;
use proc_macro2::{Ident, Span, TokenStream};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use quote::quote;

fn f(n: &str) -> Expr {
    Expr::field(n)
}

#[test]
fn shared_subterms_are_computed_once() {
    // (a+b)² + exp(a+b) and exp(a+b)·c, with a+b built twice (no Rc sharing).
    let s1 = f("a") + f("b");
    let s2 = f("a") + f("b");
    let outs = vec![s1.clone().powi(2) + s1.exp(), s2.exp() * f("c")];
    let p = straight_line(&outs);
    let a = Operand::Leaf(Var::Field("a".into()));
    let b = Operand::Leaf(Var::Field("b".into()));
    let c = Operand::Leaf(Var::Field("c".into()));
    let want = Program {
        stmts: vec![
            Stmt::Binary(BinaryOp::Add, a, b),
            Stmt::Powi(Operand::Stmt(0), 2),
            Stmt::Unary(UnaryOp::Exp, Operand::Stmt(0)),
            Stmt::Binary(BinaryOp::Add, Operand::Stmt(1), Operand::Stmt(2)),
            Stmt::Binary(BinaryOp::Mul, Operand::Stmt(2), c),
        ],
        outputs: vec![Operand::Stmt(3), Operand::Stmt(4)],
    };
    assert_eq!(p, want);
    assert_eq!(p.op_count(), 5);
    // Literals of different bits stay distinct values; equal bits are one operand.
    let p = straight_line(&[f("a") * 0.0 + f("a") * -0.0, f("a") * 0.0]);
    assert_eq!(p.op_count(), 3);
}

fn tree() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        prop_oneof![Just("a"), Just("b")].prop_map(Expr::field),
        Just(Expr::grad("a", 1)),
        Just(Expr::param("k")),
        Just(Expr::coord(0)),
        prop_oneof![Just(1.0), Just(-2.0), Just(0.5)].prop_map(Expr::num),
    ];
    leaf.prop_recursive(6, 64, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a + b),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a - b),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a * b),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a / b),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.pow(b)),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.atan2(b)),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.min(b)),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.max(b)),
            (inner.clone(), -3i32..4).prop_map(|(a, n)| a.powi(n)),
            inner.clone().prop_map(|a| -a),
            inner.clone().prop_map(|a| a.sqrt()),
            inner.clone().prop_map(|a| a.ln()),
            inner.clone().prop_map(|a| a.exp()),
            inner.clone().prop_map(|a| a.tanh()),
            inner.clone().prop_map(|a| a.abs()),
            inner.clone().prop_map(|a| a.sin()),
            inner.clone().prop_map(|a| a.cos()),
            // A repeated subterm, so CSE has something to share.
            inner.clone().prop_map(|a| a.clone() * a.clone() + a),
            (inner.clone(), inner.clone(), inner).prop_map(|(a, b, c)| Expr::select(
                Cmp::Ge,
                a,
                b.clone(),
                c,
                b
            )),
        ]
    })
}

fn env_at(t: f64) -> Env {
    let mut env = Env::new();
    env.set_field("a", 0.3 + t)
        .set_field("b", 1.7 - 2.0 * t)
        .set_grad("a", 1, -0.4 + t * t)
        .set_param("k", 2.5)
        .set_coord(0, 0.1 + t);
    env
}

#[test]
fn program_evaluates_like_the_trees_bit_for_bit() {
    let config = Config {
        cases: 256,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    runner
        .run(&(tree(), tree()), |(e1, e2)| {
            let outs = vec![e1.clone(), e2.clone(), e1.clone() + e2.clone()];
            let p = straight_line(&outs);
            // Every statement distinct, and ordered after what it reads.
            for (i, s) in p.stmts.iter().enumerate() {
                for o in s.operands() {
                    if let Operand::Stmt(j) = o {
                        prop_assert!(*j < i);
                    }
                }
                prop_assert!(!p.stmts[..i].contains(s), "statement {i} repeated");
            }
            for k in 0..6 {
                let env = env_at(f64::from(k) * 0.37);
                let got = p.eval(&env).unwrap();
                for (e, g) in outs.iter().zip(&got) {
                    let want = eval(e, &env).unwrap();
                    // Bit for bit, NaN included (same operations, same order).
                    prop_assert_eq!(want.to_bits(), g.to_bits(), "{:?}", e);
                }
                // And the program rebuilt as trees evaluates the same.
                for (i, g) in got.iter().enumerate() {
                    let back = eval(&p.output_expr(i), &env).unwrap();
                    prop_assert_eq!(back.to_bits(), g.to_bits());
                }
            }
            Ok(())
        })
        .unwrap();
}

/// How a golden kernel reads its leaves: fields and gradients from a point,
/// parameters from `self.params`.
fn leaf_tokens(l: &Leaf) -> TokenStream {
    match l {
        Var::Field(n) => {
            let i = ["phi", "c"]
                .iter()
                .position(|m| **m == **n)
                .expect("known field");
            quote!(p.value[#i])
        }
        Var::Grad(n, a) => {
            let i = ["phi", "c"]
                .iter()
                .position(|m| **m == **n)
                .expect("known field");
            quote!(p.grad[#i][#a])
        }
        Var::Param(n) => {
            let id = Ident::new(n, Span::call_site());
            quote!(self.params.#id)
        }
        Var::Coord(a) => quote!(p.coord[#a]),
    }
}

fn out_tokens(i: usize, v: TokenStream) -> TokenStream {
    quote!(out[#i] = #v;)
}

/// A double-well Allen–Cahn model written out by hand: energy, ∂f/∂φ and the
/// gradient flux κ∇φ in 2D.
fn small_model() -> Vec<(String, Vec<Expr>)> {
    let phi = f("phi");
    let w = Expr::param("W");
    let kappa = Expr::param("kappa");
    let bulk = w.clone() * phi.clone().powi(2) * (1.0 - phi.clone()).powi(2);
    let grad2 = Expr::grad("phi", 0).powi(2) + Expr::grad("phi", 1).powi(2);
    let energy = bulk.clone() + kappa.clone() / 2.0 * grad2;
    let dbulk = w.clone() * 2.0 * phi.clone() * (1.0 - phi.clone()).powi(2)
        - w * phi.clone().powi(2) * 2.0 * (1.0 - phi);
    vec![
        ("energy_density".into(), vec![energy]),
        ("local_potential".into(), vec![dbulk]),
        (
            "gradient_flux".into(),
            vec![
                kappa.clone() * Expr::grad("phi", 0),
                kappa * Expr::grad("phi", 1),
            ],
        ),
    ]
}

fn emitted_text(kernels: &[(String, Vec<Expr>)]) -> String {
    let c = compile(kernels, &Limits::default()).unwrap();
    let mut text = String::new();
    for (name, p) in &c.programs {
        let body = emit_program(p, &leaf_tokens, &out_tokens).to_string();
        text.push_str(&format!("// {name}\n"));
        // One statement a line, for readable diffs.
        for stmt in body.split_inclusive(';') {
            text.push_str(stmt.trim());
            text.push('\n');
        }
    }
    text
}

#[test]
fn two_runs_give_identical_programs_and_tokens() {
    let one = compile(&small_model(), &Limits::default()).unwrap();
    let two = compile(&small_model(), &Limits::default()).unwrap();
    assert_eq!(one.programs, two.programs);
    assert_eq!(emitted_text(&small_model()), emitted_text(&small_model()));
}

/// The emitted kernels of [`small_model`], compared as text with
/// `tests/golden/allen_cahn_small.txt`. After an intended change to the rules,
/// cost model, CSE or emitter, regenerate it with
/// `ONSAGER_BLESS=1 cargo test -p onsager-codegen --test cse_program golden`
/// and review the diff.
#[test]
fn golden_tokens_of_a_small_model() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/allen_cahn_small.txt"
    );
    let text = emitted_text(&small_model());
    if std::env::var_os("ONSAGER_BLESS").is_some() {
        std::fs::write(path, &text).unwrap();
    }
    let golden = std::fs::read_to_string(path).expect("golden file (see the doc comment)");
    assert_eq!(text, golden, "emitted tokens differ from {path}");
}

#[test]
fn emitted_literals_read_back_exactly() {
    use onsager_codegen::emit::f64_literal;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut values = vec![
        0.0,
        -0.0,
        1.0,
        0.1,
        5e-324,
        f64::MAX,
        -f64::MIN_POSITIVE,
        1e16,
        1e-5,
    ];
    values.extend(
        (0..20_000)
            .map(|_| f64::from_bits(rng.gen::<u64>()))
            .filter(|v| v.is_finite()),
    );
    for v in values {
        let text: String = f64_literal(v).to_string().split_whitespace().collect();
        let back: f64 = text
            .strip_suffix("f64")
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("{text} is not a float literal"));
        assert_eq!(back.to_bits(), v.to_bits(), "{v:?} emitted as {text}");
    }
    for (v, text) in [
        (f64::NAN, "::core::primitive::f64::NAN"),
        (f64::INFINITY, "::core::primitive::f64::INFINITY"),
        (f64::NEG_INFINITY, "::core::primitive::f64::NEG_INFINITY"),
    ] {
        let got: String = f64_literal(v).to_string().split_whitespace().collect();
        assert_eq!(got, text);
    }
}
