//! Statement order for evaluation: a straight-line program reordered so that every
//! statement whose value does not depend on a library call (`ln`, `exp`, `tanh`,
//! `sin`, `cos`, real powers, `atan2`) comes before every statement whose value
//! does, each part in its original order.
//!
//! The reordering is exact: every statement computes the same operation on the same
//! operands, so every output is the same f64 bit for bit, and the cost is the
//! input's. It is for the compiled code: a call ends the backend's scheduling
//! region, and no x86-64 `xmm` register survives a call under the System V ABI, so
//! arithmetic emitted between calls is scheduled in fragments and what crosses a
//! call is spilled. With the call-free work first it is one region, scheduled (and
//! vectorised) whole, and it overlaps the calls' latency.

use crate::cse::{Operand, Program, Stmt};
use crate::expr::{BinaryOp, UnaryOp};

/// Whether the statement is evaluated by a call into the math library (what the
/// emitter maps to `f64::ln`, `f64::powf`, …), rather than by instructions.
pub fn is_library_call(s: &Stmt) -> bool {
    match s {
        Stmt::Unary(op, _) => match op {
            UnaryOp::Ln | UnaryOp::Exp | UnaryOp::Tanh | UnaryOp::Sin | UnaryOp::Cos => true,
            UnaryOp::Neg | UnaryOp::Sqrt | UnaryOp::Abs => false,
        },
        Stmt::Binary(op, _, _) => match op {
            BinaryOp::Pow | BinaryOp::Atan2 => true,
            BinaryOp::Add
            | BinaryOp::Sub
            | BinaryOp::Mul
            | BinaryOp::Div
            | BinaryOp::Min
            | BinaryOp::Max => false,
        },
        // `f64::powi` with a constant exponent lowers to multiplications.
        Stmt::Powi(..) | Stmt::Select { .. } => false,
    }
}

/// Whether each statement's value depends on a library call (its own or one it
/// reads, directly or through other statements).
pub fn after_library_calls(p: &Program) -> Vec<bool> {
    let mut depends: Vec<bool> = Vec::with_capacity(p.stmts.len());
    for s in &p.stmts {
        let reads_call = s
            .operands()
            .into_iter()
            .any(|o| matches!(o, Operand::Stmt(i) if depends[*i]));
        depends.push(reads_call || is_library_call(s));
    }
    depends
}

/// `o` with its statement index mapped through `new_index` (old → new position).
pub(crate) fn renumber(o: &Operand, new_index: &[usize]) -> Operand {
    match o {
        Operand::Stmt(i) => Operand::Stmt(new_index[*i]),
        Operand::Leaf(l) => Operand::Leaf(l.clone()),
        Operand::Num(v) => Operand::Num(*v),
    }
}

/// `s` with every operand renumbered ([`renumber`]): the same operation on the
/// same values.
pub(crate) fn renumber_stmt(s: &Stmt, new_index: &[usize]) -> Stmt {
    let r = |o: &Operand| renumber(o, new_index);
    match s {
        Stmt::Unary(op, a) => Stmt::Unary(*op, r(a)),
        Stmt::Binary(op, a, b) => Stmt::Binary(*op, r(a), r(b)),
        Stmt::Powi(a, n) => Stmt::Powi(r(a), *n),
        Stmt::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => Stmt::Select {
            cmp: *cmp,
            lhs: r(lhs),
            rhs: r(rhs),
            then: r(then),
            otherwise: r(otherwise),
        },
    }
}

/// `p` with the statements that do not depend on a library call first, then those
/// that do, each part in `p`'s order (a stable partition, so the result depends on
/// `p` alone). Every statement still reads only earlier ones: a statement that does
/// not depend on a call reads none that does.
pub fn library_calls_last(p: &Program) -> Program {
    let depends = after_library_calls(p);
    let order: Vec<usize> = (0..p.stmts.len())
        .filter(|&i| !depends[i])
        .chain((0..p.stmts.len()).filter(|&i| depends[i]))
        .collect();
    let mut new_index = vec![0; p.stmts.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    Program {
        stmts: order
            .iter()
            .map(|&old| renumber_stmt(&p.stmts[old], &new_index))
            .collect(),
        outputs: p.outputs.iter().map(|o| renumber(o, &new_index)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cse::straight_line;
    use crate::expr::Expr;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn f(n: &str) -> Expr {
        Expr::field(n)
    }

    /// The statements as (is a call, depends on a call) in program order.
    fn shape(p: &Program) -> Vec<(bool, bool)> {
        let d = after_library_calls(p);
        p.stmts
            .iter()
            .zip(d)
            .map(|(s, d)| (is_library_call(s), d))
            .collect()
    }

    #[test]
    fn calls_and_their_readers_move_after_the_call_free_work() {
        // ln(a)·b + c·d, then (c + d)²: the product c·d and (c + d)² do not read
        // the logarithm, so they come before it.
        let (a, b, c, d) = (f("a"), f("b"), f("c"), f("d"));
        let outs = vec![a.ln() * b + c.clone() * d.clone(), (c + d).powi(2)];
        let plain = straight_line(&outs);
        let s = library_calls_last(&plain);
        assert_eq!(s.stmts.len(), plain.stmts.len());
        assert_eq!(
            shape(&s),
            vec![
                (false, false), // c · d
                (false, false), // c + d
                (false, false), // (c + d)²
                (true, true),   // ln a
                (false, true),  // ln a · b
                (false, true),  // + c · d
            ]
        );
        assert_eq!(s.cost(), plain.cost());
    }

    #[test]
    fn a_program_without_calls_is_unchanged() {
        let (a, b) = (f("a"), f("b"));
        let p = straight_line(&[a.clone() * b.clone() + a.powi(3), b.sqrt()]);
        assert_eq!(library_calls_last(&p), p);
    }

    /// A random kernel over fields a..e mixing calls (ln, exp, tanh, powf, atan2)
    /// with arithmetic on a pool of shared subterms.
    fn random_kernel(rng: &mut ChaCha8Rng) -> Vec<Expr> {
        let leaves = ["a", "b", "c", "d", "e"];
        let mut pool: Vec<Expr> = leaves.iter().map(|n| f(n)).collect();
        for _ in 0..rng.gen_range(5..25) {
            let x = pool[rng.gen_range(0..pool.len())].clone();
            let y = pool[rng.gen_range(0..pool.len())].clone();
            let e = match rng.gen_range(0..9) {
                0 => x + y,
                1 => x * y,
                2 => x - y,
                3 => (x.clone() * x + 1.0).ln(),
                4 => (-(x.clone() * x)).exp(),
                5 => x.tanh(),
                6 => x.atan2(y),
                7 => x / (y.clone() * y + 1.0),
                _ => (x.clone() * x + 0.5).pow(Expr::num(1.5)) + y.powi(3),
            };
            pool.push(e);
        }
        let n = pool.len();
        (0..rng.gen_range(1..5))
            .map(|_| pool[rng.gen_range(5..n)].clone())
            .collect()
    }

    #[test]
    fn random_programs_keep_every_output_bit_for_bit_and_their_cost() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let mut reordered = 0;
        for case in 0..300 {
            let outs = random_kernel(&mut rng);
            let p = straight_line(&outs);
            let s = library_calls_last(&p);
            reordered += usize::from(s != p);
            // Each statement reads only earlier statements.
            for (i, st) in s.stmts.iter().enumerate() {
                for o in st.operands() {
                    if let Operand::Stmt(j) = o {
                        assert!(*j < i, "case {case}: statement {i} reads {j}");
                    }
                }
            }
            // The call-free part first.
            let d = after_library_calls(&s);
            let first_dependent = d.iter().position(|&x| x).unwrap_or(d.len());
            assert!(d[first_dependent..].iter().all(|&x| x), "case {case}");
            assert_eq!(s.cost(), p.cost(), "case {case}");
            // The same statements: the same operation trees, as a multiset.
            let trees = |q: &Program| {
                let mut t: Vec<String> = q.stmt_exprs().iter().map(crate::print::text).collect();
                t.sort();
                t
            };
            assert_eq!(trees(&s), trees(&p), "case {case}");
            for _ in 0..4 {
                let vals: Vec<f64> = (0..5).map(|_| rng.gen_range(-2.0..2.0)).collect();
                let leaf = |l: &crate::cse::Leaf| match l {
                    crate::expr::Var::Field(n) => {
                        vals[["a", "b", "c", "d", "e"]
                            .iter()
                            .position(|m| **m == **n)
                            .expect("a field of random_kernel")]
                    }
                    other => panic!("not generated by random_kernel: {other:?}"),
                };
                let (want, got) = (p.eval_with(&leaf), s.eval_with(&leaf));
                for (w, g) in want.iter().zip(&got) {
                    assert_eq!(w.to_bits(), g.to_bits(), "case {case}: {w} vs {g}");
                }
            }
        }
        // The cases exercise the reordering, not only programs it leaves alone.
        assert!(reordered > 30, "only {reordered} of 300 programs reordered");
    }
}
