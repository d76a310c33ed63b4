//! Shared reciprocals: in a straight-line program where k ≥ 2 distinct quotients
//! aᵢ / d have the same divisor d, each becomes aᵢ · r with r = 1/d computed once,
//! one division and k multiplications in place of k divisions.
//!
//! # Floating-point assumption
//!
//! `RN(a · RN(1/d))` differs from `RN(a/d)` by at most 2 ulp (1 ulp in practice),
//! the same rounding as the simplifier's `div-const` rule; at d = 0 and d = ±∞ both
//! forms give the same infinities, zeros and NaNs (a · ∞ = a/0 for a ≠ 0, and
//! 0 · ∞ = 0/0 = NaN). Division by a literal is left to the simplifier.
//!
//! The pass works on the program, where sharing is visible: the e-graph extracts
//! each root as a tree and cannot see that one reciprocal would serve several roots.

use crate::cse::{operand_expr, stmt_expr, straight_line, Operand, Program, Stmt};
use crate::expr::{BinaryOp, Expr, Node};

/// The operand's identity for grouping: statements by index, leaves by value.
fn same(a: &Operand, b: &Operand) -> bool {
    match (a, b) {
        (Operand::Stmt(i), Operand::Stmt(j)) => i == j,
        (Operand::Leaf(l), Operand::Leaf(m)) => l == m,
        // Literal divisors are the simplifier's (`div-const`); never grouped here.
        (Operand::Num(_), _) | (_, Operand::Num(_)) => false,
        (Operand::Stmt(_), Operand::Leaf(_)) | (Operand::Leaf(_), Operand::Stmt(_)) => false,
    }
}

/// The divisors that appear in two or more division statements, in order of first
/// appearance.
fn shared_divisors(p: &Program) -> Vec<Operand> {
    let mut seen: Vec<(Operand, usize)> = Vec::new();
    for s in &p.stmts {
        let d = match s {
            Stmt::Binary(BinaryOp::Div, _, d) => d,
            Stmt::Binary(
                BinaryOp::Add
                | BinaryOp::Sub
                | BinaryOp::Mul
                | BinaryOp::Pow
                | BinaryOp::Min
                | BinaryOp::Max
                | BinaryOp::Atan2,
                _,
                _,
            )
            | Stmt::Unary(..)
            | Stmt::Powi(..)
            | Stmt::Select { .. } => continue,
        };
        if matches!(d, Operand::Num(_)) {
            continue;
        }
        match seen.iter_mut().find(|(o, _)| same(o, d)) {
            Some((_, n)) => *n += 1,
            None => seen.push((d.clone(), 1)),
        }
    }
    seen.into_iter()
        .filter(|(_, n)| *n >= 2)
        .map(|(o, _)| o)
        .collect()
}

/// `p` with every group of divisions by a shared divisor rewritten through one
/// reciprocal; `p` itself when no divisor is shared or the rewrite would not lower
/// the cost.
pub fn share_reciprocals(p: &Program) -> Program {
    let shared = shared_divisors(p);
    if shared.is_empty() {
        return p.clone();
    }
    // Rebuild every statement as an expression, quotients by a shared divisor as
    // products with that divisor's reciprocal; CSE then computes each 1/d once.
    let mut built: Vec<Expr> = Vec::with_capacity(p.stmts.len());
    let mut reciprocals: Vec<Option<Expr>> = vec![None; shared.len()];
    for s in &p.stmts {
        let group = match s {
            Stmt::Binary(BinaryOp::Div, a, d) => {
                shared.iter().position(|o| same(o, d)).map(|k| (k, a, d))
            }
            Stmt::Binary(..) | Stmt::Unary(..) | Stmt::Powi(..) | Stmt::Select { .. } => None,
        };
        let e = match group {
            Some((k, a, d)) => {
                let r = reciprocals[k]
                    .get_or_insert_with(|| {
                        Expr::new(Node::Binary(
                            BinaryOp::Div,
                            Expr::num(1.0),
                            operand_expr(&built, d),
                        ))
                    })
                    .clone();
                if matches!(a, Operand::Num(v) if *v == 1.0) {
                    r
                } else {
                    Expr::new(Node::Binary(BinaryOp::Mul, operand_expr(&built, a), r))
                }
            }
            None => stmt_expr(&built, s),
        };
        built.push(e);
    }
    let outputs: Vec<Expr> = p.outputs.iter().map(|o| operand_expr(&built, o)).collect();
    let q = straight_line(&outputs);
    if q.cost() < p.cost() {
        q
    } else {
        p.clone()
    }
}
