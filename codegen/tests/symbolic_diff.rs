//! Symbolic derivatives against finite differences: every node kind with respect
//! to every kind of variable at seeded random points, then random expression trees
//! (proptest with a deterministic ChaCha runner).
//!
//! Finite differences are Richardson-extrapolated central differences with step
//! h = 1e-3: truncation error O(h⁴ f⁽⁵⁾) ≈ 1e-12 for the O(1) smooth functions
//! used here, rounding ≈ 1.5·ε|f|/h ≈ 3e-13|f|. The tolerance 1e-8·(1 + |f'| + |f|)
//! leaves four orders of margin over both while any wrong derivative rule
//! (an O(1) error) fails by orders of magnitude.

mod common;

use common::{get_var, richardson, rng, set_var, uniform};
use onsager_codegen::diff::{derivative, substitute, DiffError};
use onsager_codegen::expr::{BinaryOp, Cmp, Expr, Node, UnaryOp, Var};
use onsager_codegen::interp::{eval, Env};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

const H: f64 = 1e-3;
const TOL: f64 = 1e-8;

fn vars() -> Vec<Var> {
    vec![
        Var::Field("u".into()),
        Var::Grad("u".into(), 1),
        Var::Coord(0),
        Var::Param("p".into()),
    ]
}

fn u() -> Expr {
    Expr::field("u")
}
fn g() -> Expr {
    Expr::grad("u", 1)
}
fn x() -> Expr {
    Expr::coord(0)
}
fn p() -> Expr {
    Expr::param("p")
}

/// A point with u, ∂_y u, x, p in [lo, hi).
fn point(r: &mut rand_chacha::ChaCha8Rng, lo: f64, hi: f64) -> Env {
    let mut env = Env::new();
    env.set_field("u", uniform(r, lo, hi))
        .set_grad("u", 1, uniform(r, lo, hi))
        .set_coord(0, uniform(r, lo, hi))
        .set_param("p", uniform(r, lo, hi))
        // Bound but never read: a derivative must not confuse these with the above.
        .set_grad("u", 0, 0.25)
        .set_field("w", 0.5);
    env
}

/// Whether every comparison of the piecewise nodes (Select, min, max, |·|) has the
/// same outcome over the stencil [x − 2h, x + 2h] of `v`.
fn branches_fixed(e: &Expr, env: &Env, v: &Var) -> bool {
    let signature = |env: &Env| {
        let mut sig = Vec::new();
        let mut stack = vec![e.clone()];
        while let Some(n) = stack.pop() {
            match n.node() {
                Node::Select { cmp, lhs, rhs, .. } => {
                    sig.push(cmp.holds(eval(lhs, env).unwrap(), eval(rhs, env).unwrap()))
                }
                Node::Binary(BinaryOp::Min | BinaryOp::Max, a, b) => {
                    sig.push(eval(a, env).unwrap() <= eval(b, env).unwrap())
                }
                Node::Unary(UnaryOp::Abs, a) => sig.push(eval(a, env).unwrap() < 0.0),
                Node::Num(_)
                | Node::Param(_)
                | Node::Field(_)
                | Node::Grad(..)
                | Node::Coord(_)
                | Node::Unary(..)
                | Node::Binary(..)
                | Node::Powi(..) => {}
            }
            stack.extend(n.children().into_iter().cloned());
        }
        sig
    };
    let x0 = get_var(env, v);
    let mut lo = env.clone();
    set_var(&mut lo, v, x0 - 2.0 * H);
    let mut hi = env.clone();
    set_var(&mut hi, v, x0 + 2.0 * H);
    let s = signature(env);
    s == signature(&lo) && s == signature(&hi)
}

/// Compare ∂e/∂v with the finite difference; Err on mismatch.
fn check(e: &Expr, env: &Env, v: &Var) -> Result<(), String> {
    let d = derivative(e, v).map_err(|err| err.to_string())?;
    let exact = eval(&d, env).map_err(|err| err.to_string())?;
    let fd = richardson(e, env, v, H);
    let f = eval(e, env).unwrap();
    let tol = TOL * (1.0 + exact.abs() + f.abs());
    if (exact - fd).abs() <= tol && exact.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "d/d{v:?} of {e:?}: symbolic {exact:e}, finite difference {fd:e}, tol {tol:e}"
        ))
    }
}

/// Inner arguments: smooth, depending on all four variables, with `pos` > 0.2
/// for points in [0.1, 1.5).
fn args() -> (Expr, Expr, Expr) {
    let a = u() * g() - x() * p() + 0.3;
    let b = u() + g().sin() * x() - p() * p() + 0.1;
    let pos = u() * g() + x() * p() + 0.2;
    (a, b, pos)
}

fn node_cases() -> Vec<(&'static str, Expr)> {
    let (a, b, pos) = args();
    let mut cases = vec![
        ("num", Expr::num(3.5)),
        ("param", p()),
        ("field", u()),
        ("grad", g()),
        ("coord", x()),
        ("neg", -a.clone()),
        ("sqrt", pos.clone().sqrt()),
        ("ln", pos.clone().ln()),
        ("exp", a.clone().exp()),
        ("tanh", a.clone().tanh()),
        ("abs", (a.clone() - 0.5).abs()),
        ("sin", a.clone().sin()),
        ("cos", a.clone().cos()),
        ("add", a.clone() + b.clone()),
        ("sub", a.clone() - b.clone()),
        ("mul", a.clone() * b.clone()),
        ("div", a.clone() / pos.clone()),
        ("div_by_constant_numerator", Expr::num(2.0) / pos.clone()),
        ("pow_real_exponent", pos.clone().pow(b.clone())),
        ("pow_constant_exponent", pos.clone().pow(Expr::num(2.5))),
        ("pow_constant_base", Expr::num(1.7).pow(b.clone())),
        ("min", a.clone().min(b.clone())),
        ("max", a.clone().max(b.clone())),
        ("atan2", pos.clone().atan2(a.clone())),
        (
            "select",
            Expr::select(
                Cmp::Lt,
                a.clone(),
                b.clone(),
                a.clone() * b.clone(),
                a.clone().exp() + b.clone(),
            ),
        ),
    ];
    for (label, n) in [
        ("powi_-3", -3),
        ("powi_-1", -1),
        ("powi_0", 0),
        ("powi_1", 1),
        ("powi_2", 2),
        ("powi_5", 5),
    ] {
        cases.push((label, pos.clone().powi(n)));
    }
    cases.push(("powi_odd_of_signed", a.powi(3)));
    cases
}

#[test]
fn every_node_matches_finite_difference() {
    let mut r = rng(0x5eed_d1ff);
    let mut checked = 0;
    for (label, e) in node_cases() {
        for v in vars() {
            let mut here = 0;
            for _ in 0..200 {
                let env = point(&mut r, 0.1, 1.5);
                if !branches_fixed(&e, &env, &v) {
                    continue;
                }
                if let Err(msg) = check(&e, &env, &v) {
                    panic!("{label}: {msg}");
                }
                here += 1;
            }
            // Kinks only exclude a thin band around them.
            assert!(
                here >= 150,
                "{label} w.r.t. {v:?}: only {here} points checked"
            );
            checked += here;
        }
    }
    assert!(checked > 20_000);
}

#[test]
fn atan2_in_every_quadrant() {
    let e = Expr::field("u").atan2(Expr::coord(0));
    let mut r = rng(7);
    for _ in 0..400 {
        let env = point(&mut r, -1.5, 1.5);
        let (uy, xx) = (env.field("u").unwrap(), env.coord(0).unwrap());
        // Stay off the branch cut (negative x axis) and the origin.
        if xx < 0.0 && uy.abs() < 0.05 || uy.hypot(xx) < 0.1 {
            continue;
        }
        for v in [Var::Field("u".into()), Var::Coord(0)] {
            check(&e, &env, &v).unwrap();
        }
    }
}

#[test]
fn leaves_are_distinct_variables() {
    let cases = [
        (Expr::grad("u", 0), Var::Grad("u".into(), 1), 0.0),
        (Expr::grad("u", 1), Var::Grad("u".into(), 1), 1.0),
        (Expr::field("u"), Var::Grad("u".into(), 0), 0.0),
        (Expr::grad("u", 0), Var::Field("u".into()), 0.0),
        (Expr::field("w"), Var::Field("u".into()), 0.0),
        (Expr::coord(1), Var::Coord(0), 0.0),
        (Expr::param("q"), Var::Param("p".into()), 0.0),
        (Expr::param("p"), Var::Param("p".into()), 1.0),
    ];
    for (e, v, expected) in cases {
        let d = derivative(&e, &v).unwrap();
        assert_eq!(d.as_num(), Some(expected), "d{e:?}/d{v:?} = {d:?}");
    }
}

#[test]
fn derivative_trees_stay_small() {
    // d/du of u⁴·p + 0·u: the identities keep the result to n·u^(n−1)·p size.
    let e = Expr::field("u").powi(4) * Expr::param("p") + Expr::num(0.0) * Expr::field("u");
    let d = derivative(&e, &Var::Field("u".into())).unwrap();
    // 4 · u³ · p : Mul(Mul(4, Powi(u, 3)), p)
    assert_eq!(d.tree_size(), 6, "{d:?}");
    // A constant with respect to the variable differentiates to the literal 0.
    let c = (Expr::param("p").exp() + Expr::coord(0)).sqrt();
    assert_eq!(
        derivative(&c, &Var::Field("u".into())).unwrap().as_num(),
        Some(0.0)
    );
}

#[test]
fn shared_subtrees_are_differentiated_once() {
    // A tower e_{k+1} = e_k · e_k shares each level; without memoisation the
    // derivative would take 2^40 steps.
    let mut e = Expr::field("u").sin();
    for _ in 0..40 {
        e = &e * &e;
    }
    let d = derivative(&e, &Var::Field("u".into())).unwrap();
    // d(sin(u)^(2^40)) at u where sin u = 1: the derivative 2^40 sin^(2^40−1) cos u.
    let mut env = Env::new();
    let u0 = std::f64::consts::FRAC_PI_2;
    env.set_field("u", u0);
    assert_eq!(u0.sin(), 1.0);
    let expected = 2f64.powi(40) * u0.cos();
    let got = eval(&d, &env).unwrap();
    assert!(
        (got - expected).abs() <= 1e-12 * expected.abs(),
        "{got} vs {expected}"
    );
}

#[test]
fn exponent_overflow_is_a_named_error() {
    let e = Expr::field("u").powi(i32::MIN);
    assert_eq!(
        derivative(&e, &Var::Field("u".into())),
        Err(DiffError::ExponentOverflow { exponent: i32::MIN })
    );
}

#[test]
fn substitution_replaces_leaves_and_keeps_sharing() {
    let shared = Expr::field("u") * Expr::param("p");
    let e = shared.clone().sin() + shared.clone().cos() * Expr::field("w");
    let mut calls = 0;
    let s = substitute(&e, &mut |n| {
        calls += 1;
        match n {
            Node::Field(name) if &**name == "u" => Some(Expr::coord(0) + 1.0),
            _ => None,
        }
    });
    // Each distinct leaf is visited once: u, p, w.
    assert_eq!(calls, 3);
    let mut env = Env::new();
    env.set_coord(0, 0.3)
        .set_param("p", 1.7)
        .set_field("w", -0.4);
    let expected = (1.3f64 * 1.7).sin() + (1.3f64 * 1.7).cos() * -0.4;
    assert_eq!(eval(&s, &env).unwrap(), expected);
    // The two uses of the shared product are still one node.
    let Node::Binary(_, l, r) = s.node() else {
        panic!("sum expected")
    };
    let (Node::Unary(_, a), Node::Binary(_, c, _)) = (l.node(), r.node()) else {
        panic!("shape")
    };
    let Node::Unary(_, b) = c.node() else {
        panic!("cos")
    };
    assert!(a.ptr_eq(b));
    // Untouched trees are returned as they are.
    let t = substitute(&e, &mut |_| None);
    assert!(t.ptr_eq(&e));
}

/// Random trees whose every operation is defined on all of their inputs: the
/// partial-domain operations are applied to arguments kept in their domain.
fn tree() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        (-2.0..2.0f64).prop_map(Expr::num),
        Just(u()),
        Just(g()),
        Just(x()),
        Just(p()),
    ];
    leaf.prop_recursive(4, 48, 4, |inner| {
        let positive = |a: Expr| a.powi(2) + 0.5;
        prop_oneof![
            (inner.clone(), 0..8usize).prop_map(move |(a, k)| match k {
                0 => -a,
                1 => positive(a).sqrt(),
                2 => positive(a).ln(),
                3 => a.tanh().exp(),
                4 => a.tanh(),
                5 => a.abs(),
                6 => a.sin(),
                _ => a.cos(),
            }),
            (inner.clone(), inner.clone(), 0..8usize).prop_map(move |(a, b, k)| match k {
                0 => a + b,
                1 => a - b,
                2 => a * b,
                3 => a / positive(b),
                4 => positive(a).pow(b.tanh()),
                5 => a.min(b),
                6 => a.max(b),
                _ => a.atan2(positive(b)),
            }),
            (inner.clone(), -2..=3i32).prop_map(move |(a, n)| if n < 0 {
                positive(a).powi(n)
            } else {
                a.powi(n)
            }),
            (
                inner.clone(),
                inner.clone(),
                inner.clone(),
                inner,
                prop_oneof![Just(Cmp::Lt), Just(Cmp::Le), Just(Cmp::Gt), Just(Cmp::Ge)]
            )
                .prop_map(|(l, r, t, o, c)| Expr::select(c, l, r, t, o)),
        ]
    })
}

#[test]
fn random_trees_match_finite_difference() {
    let config = Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let point_strategy = (proptest::array::uniform4(-1.5..1.5f64), 0..4usize);
    let checked = std::cell::Cell::new(0usize);
    runner
        .run(&(tree(), point_strategy), |(e, (vals, vi))| {
            let mut env = Env::new();
            env.set_field("u", vals[0])
                .set_grad("u", 1, vals[1])
                .set_coord(0, vals[2])
                .set_param("p", vals[3]);
            let v = &vars()[vi];
            if !branches_fixed(&e, &env, v) {
                return Ok(());
            }
            checked.set(checked.get() + 1);
            check(&e, &env, v).map_err(TestCaseError::fail)
        })
        .unwrap();
    // Most random points are away from every kink.
    assert!(checked.get() >= 300, "only {} cases checked", checked.get());
}

/// `e` rebuilt bottom-up through the smart constructors.
fn rebuild_smart(e: &Expr) -> Expr {
    use onsager_codegen::diff::smart;
    match e.node() {
        Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => {
            e.clone()
        }
        Node::Unary(op, a) => smart::unary(*op, rebuild_smart(a)),
        Node::Binary(op, a, b) => {
            let (a, b) = (rebuild_smart(a), rebuild_smart(b));
            match op {
                BinaryOp::Add => smart::add(a, b),
                BinaryOp::Sub => smart::sub(a, b),
                BinaryOp::Mul => smart::mul(a, b),
                BinaryOp::Div => smart::div(a, b),
                BinaryOp::Pow => smart::pow(a, b),
                BinaryOp::Min | BinaryOp::Max | BinaryOp::Atan2 => {
                    Expr::new(Node::Binary(*op, a, b))
                }
            }
        }
        Node::Powi(a, n) => smart::powi(rebuild_smart(a), *n),
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => Expr::select(
            *cmp,
            rebuild_smart(lhs),
            rebuild_smart(rhs),
            rebuild_smart(then),
            rebuild_smart(otherwise),
        ),
    }
}

#[test]
fn smart_constructors_are_exact() {
    // Random trees with many literals 0, ±1 and negations, so every identity fires.
    let leaf = prop_oneof![
        prop_oneof![Just(0.0), Just(1.0), Just(-1.0), Just(-2.5), -3.0..3.0f64].prop_map(Expr::num),
        Just(u()),
        Just(g()),
        Just(p()),
    ];
    let trees = leaf.prop_recursive(5, 64, 4, |inner| {
        prop_oneof![
            inner.clone().prop_map(|a| -a),
            (inner.clone(), inner.clone(), 0..5usize).prop_map(|(a, b, k)| match k {
                0 => a + b,
                1 => a - b,
                2 => a * b,
                3 => a / b,
                _ => a.abs().pow(b),
            }),
            (inner, 0..3i32).prop_map(|(a, n)| a.powi(n)),
        ]
    });
    let config = Config {
        cases: 1000,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let fired = std::cell::Cell::new(0usize);
    let compared = std::cell::Cell::new(0usize);
    runner
        .run(
            &(trees, proptest::array::uniform3(-2.0..2.0f64)),
            |(e, vals)| {
                let mut env = Env::new();
                env.set_field("u", vals[0])
                    .set_grad("u", 1, vals[1])
                    .set_param("p", vals[2]);
                let raw = eval(&e, &env).unwrap();
                let s = rebuild_smart(&e);
                if s.tree_size() < e.tree_size() {
                    fired.set(fired.get() + 1);
                }
                // 0·x → 0 is exact for finite x only: the states a model evaluates
                // are finite, so only trees finite in every subterm are compared.
                let mut finite = true;
                onsager_codegen::diff::visit_nodes(&e, &mut |x| {
                    finite &= eval(x, &env).unwrap().is_finite();
                });
                if !finite {
                    return Ok(());
                }
                compared.set(compared.get() + 1);
                let smart = eval(&s, &env).unwrap();
                // Equal as numbers (only the sign of a zero may differ, from 0·x → 0).
                prop_assert!(smart == raw, "{:?}: raw {:e}, smart {:e}", e, raw, smart);
                Ok(())
            },
        )
        .unwrap();
    assert!(
        fired.get() > 300,
        "identities fired in only {} trees",
        fired.get()
    );
    assert!(
        compared.get() > 500,
        "only {} trees compared",
        compared.get()
    );
}
