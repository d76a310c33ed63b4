//! The straight-line program passes after CSE: shared reciprocals (k quotients by
//! one divisor → one division and k products), shared negations (−(a·xᵢ) →
//! (−a)·xᵢ) and reassociation onto shared values (a·(b·c) → (a·b)·c when a·b is
//! computed anyway, c − (a + b) → (c − a) − b when c − a is), as one-line cases
//! (outputs → expected cost and operations), and over seeded random programs: the
//! value is the input program's within rounding and the cost never rises.

use onsager_codegen::cse::{leaf_value, straight_line, Program, Stmt};
use onsager_codegen::expr::{BinaryOp, Expr};
use onsager_codegen::interp::{eval, Env};
use onsager_codegen::negation::share_negations;
use onsager_codegen::reassociate::reassociate_onto_shared;
use onsager_codegen::reciprocal::share_reciprocals;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn f(n: &str) -> Expr {
    Expr::field(n)
}

fn divisions(p: &Program) -> usize {
    p.stmts
        .iter()
        .filter(|s| matches!(s, Stmt::Binary(BinaryOp::Div, _, _)))
        .count()
}

fn env() -> Env {
    let mut env = Env::new();
    for (i, n) in ["a", "b", "c", "d", "e"].iter().enumerate() {
        env.set_field(n, 0.7 + 0.37 * i as f64);
    }
    env
}

/// The outputs of `p` and of the plain program of `outs` agree to `rel`.
fn assert_same_values(outs: &[Expr], p: &Program, rel: f64) {
    let env = env();
    let got = p.eval(&env).unwrap();
    for (e, g) in outs.iter().zip(got) {
        let want = eval(e, &env).unwrap();
        assert!((g - want).abs() <= rel * want.abs(), "{e:?}: {want} vs {g}");
    }
}

#[test]
fn reciprocals_one_line() {
    let (a, b, c, d) = (f("a"), f("b"), f("c"), f("d"));
    // (outputs, divisions after, cost after)
    let cases: Vec<(Vec<Expr>, usize, f64)> = vec![
        // a/d, b/d: one division, two products (8 + 2 instead of 16).
        (vec![a.clone() / d.clone(), b.clone() / d.clone()], 1, 10.0),
        // 1/d is the reciprocal itself: 8 + 1 instead of 16.
        (vec![1.0 / d.clone(), a.clone() / d.clone()], 1, 9.0),
        // Inside other operations too: (a/d + b/d) · c/(d+c).
        (
            vec![
                (a.clone() / d.clone() + b.clone() / d.clone())
                    * (c.clone() / (d.clone() + c.clone())),
            ],
            2,
            8.0 + 2.0 + 1.0 + 1.0 + 8.0 + 1.0,
        ),
        // One quotient per divisor: unchanged.
        (vec![a.clone() / d.clone(), b.clone() / c.clone()], 2, 16.0),
        // A literal divisor is the simplifier's business: unchanged.
        (vec![a.clone() / 3.0, b.clone() / 3.0], 2, 16.0),
    ];
    for (outs, divs, cost) in cases {
        let p = share_reciprocals(&straight_line(&outs));
        assert_eq!((divisions(&p), p.cost()), (divs, cost), "{outs:?}");
        assert_same_values(&outs, &p, 4.0 * f64::EPSILON);
    }
}

#[test]
fn reassociation_one_line() {
    let (a, b, c, d) = (f("a"), f("b"), f("c"), f("d"));
    // (outputs, cost after)
    let cases: Vec<(Vec<Expr>, f64)> = vec![
        // a·b and a·(b·c): (a·b)·c reuses a·b: 2 products instead of 3.
        (
            vec![a.clone() * b.clone(), a.clone() * (b.clone() * c.clone())],
            2.0,
        ),
        // Any order of the factors: (c·b)·a with b·a computed.
        (
            vec![b.clone() * a.clone(), (c.clone() * b.clone()) * a.clone()],
            2.0,
        ),
        // Sums alike.
        (
            vec![a.clone() + b.clone(), a.clone() + (b.clone() + c.clone())],
            2.0,
        ),
        // b·c is read twice: regrouping would not remove it, unchanged (4).
        (
            vec![
                a.clone() * b.clone(),
                a.clone() * (b.clone() * c.clone()),
                d.clone() * (b.clone() * c.clone()),
            ],
            4.0,
        ),
        // 1 − (a + b) with 1 − b computed: (1 − b) − a, 2 instead of 3.
        (vec![1.0 - b.clone(), 1.0 - (a.clone() + b.clone())], 2.0),
        // Mixed operations do not regroup: a·(b + c) with a·b.
        (
            vec![a.clone() * b.clone(), a.clone() * (b.clone() + c.clone())],
            3.0,
        ),
    ];
    for (outs, cost) in cases {
        let p = reassociate_onto_shared(&straight_line(&outs));
        assert_eq!(p.cost(), cost, "{outs:?}");
        assert_same_values(&outs, &p, 4.0 * f64::EPSILON);
    }
}

#[test]
fn negations_one_line() {
    let (a, b, c, d) = (f("a"), f("b"), f("c"), f("d"));
    // (outputs, cost after)
    let cases: Vec<(Vec<Expr>, f64)> = vec![
        // −(a·b), −(c·a): (−a)·b, (−a)·c: 3 operations instead of 4.
        (
            vec![-(a.clone() * b.clone()), -(c.clone() * a.clone())],
            3.0,
        ),
        // Four negated products with a: 5 instead of 8 (the flux's −V_m·(…)).
        (
            vec![
                -(a.clone() * b.clone()),
                -(a.clone() * c.clone()),
                -(d.clone() * a.clone()),
                -(a.clone() * (b.clone() + c.clone())),
            ],
            1.0 + 4.0 + 1.0,
        ),
        // A literal factor takes the sign itself: (−2)·b, (−2)·c.
        (vec![-(2.0 * b.clone()), -(2.0 * c.clone())], 2.0),
        // No common factor: unchanged.
        (
            vec![-(a.clone() * b.clone()), -(c.clone() * d.clone())],
            4.0,
        ),
        // The product is read elsewhere too: unchanged.
        (
            vec![
                -(a.clone() * b.clone()),
                a.clone() * b.clone(),
                -(a.clone() * c.clone()),
            ],
            4.0,
        ),
    ];
    for (outs, cost) in cases {
        let p = share_negations(&straight_line(&outs));
        assert_eq!(p.cost(), cost, "{outs:?}");
        // Exact: the same bits.
        let env = env();
        for (e, g) in outs.iter().zip(p.eval(&env).unwrap()) {
            assert_eq!(eval(e, &env).unwrap().to_bits(), g.to_bits(), "{e:?}");
        }
    }
}

/// A random kernel: several outputs built from a pool of shared subterms over
/// positive leaves, with +, ·, negated products and / by a few divisors (so every
/// pass fires).
fn random_kernel(rng: &mut ChaCha8Rng) -> Vec<Expr> {
    let leaves = ["a", "b", "c", "d", "e"];
    let mut pool: Vec<Expr> = leaves.iter().map(|n| f(n)).collect();
    pool.push(Expr::num(1.5));
    for _ in 0..rng.gen_range(6..20) {
        let x = pool[rng.gen_range(0..pool.len())].clone();
        let y = pool[rng.gen_range(0..pool.len())].clone();
        let e = match rng.gen_range(0..6) {
            0 => x + y,
            1 => x * y,
            // Divisors are sums of positive leaves: never zero.
            2 => x / (f(leaves[rng.gen_range(0..2)]) + f("e")),
            3 => x * (y * f(leaves[rng.gen_range(0..5)])),
            4 => x - (y + f(leaves[rng.gen_range(0..5)])),
            _ => -(x * f(leaves[rng.gen_range(0..2)])),
        };
        pool.push(e);
    }
    let n = pool.len();
    (0..rng.gen_range(1..5))
        .map(|_| pool[rng.gen_range(6..n)].clone())
        .collect()
}

/// The value with every negation dropped and every subtraction an addition: a
/// bound on every intermediate's magnitude (the divisors are positive).
fn magnitude(e: &Expr, env: &Env) -> f64 {
    use onsager_codegen::expr::{Node, UnaryOp};
    match e.node() {
        Node::Num(v) => v.abs(),
        Node::Field(_) => eval(e, env).unwrap().abs(),
        Node::Unary(UnaryOp::Neg, a) => magnitude(a, env),
        Node::Binary(BinaryOp::Add | BinaryOp::Sub, a, b) => magnitude(a, env) + magnitude(b, env),
        Node::Binary(BinaryOp::Mul, a, b) => magnitude(a, env) * magnitude(b, env),
        Node::Binary(BinaryOp::Div, a, b) => magnitude(a, env) / eval(b, env).unwrap().abs(),
        other => panic!("not generated by random_kernel: {other:?}"),
    }
}

#[test]
fn random_programs_keep_value_and_never_cost_more() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut lowered = 0;
    for _ in 0..500 {
        let outs = random_kernel(&mut rng);
        let plain = straight_line(&outs);
        let p = reassociate_onto_shared(&share_negations(&share_reciprocals(&plain)));
        assert!(p.cost() <= plain.cost(), "{outs:?}");
        if p.cost() < plain.cost() {
            lowered += 1;
        }
        // Each regrouping or reciprocal adds at most 2 roundings to a chain of at
        // most 40 operations; sums may cancel, so the bound is relative to the
        // magnitude with every sign positive.
        for s in 0..4 {
            let mut env = env();
            for (i, n) in ["a", "b", "c", "d", "e"].iter().enumerate() {
                env.set_field(n, 0.5 + 0.31 * ((i + 3 * s) % 7) as f64);
            }
            let got = p.eval_with(&|l| leaf_value(&env, l).unwrap());
            for (e, g) in outs.iter().zip(got) {
                let want = eval(e, &env).unwrap();
                assert!(
                    (g - want).abs() <= 100.0 * f64::EPSILON * magnitude(e, &env),
                    "{e:?}: {want} vs {g}"
                );
            }
        }
    }
    // Coverage, not a result: the passes must have fired on a good share.
    assert!(lowered >= 50, "only {lowered} of 500 programs got cheaper");
}
