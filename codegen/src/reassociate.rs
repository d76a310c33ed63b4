//! Reassociation onto shared values: in a straight-line program, a ∘ (b ∘ c) for
//! ∘ ∈ {+, ·} becomes (a ∘ b) ∘ c when a ∘ b (or b ∘ a) is computed anyway and the
//! inner b ∘ c is read nowhere else, saving one operation; likewise
//! c − (a + b) becomes (c − a) − b when c − a is computed (e.g. x_C = 1 − x_A − x_B
//! next to 1 − x_B).
//!
//! The e-graph extracts each root as a tree, so it cannot see that one grouping of
//! a product reuses a value another root computes (e.g. P_S · X as p³ · (q · X)
//! while P_S = p³ · q exists). Reassociation changes rounding only (real
//! arithmetic's associativity and commutativity), like the simplifier's AC rules.

use crate::cse::{operand_expr, stmt_expr, straight_line, Operand, Program, Stmt};
use crate::expr::{BinaryOp, Expr, Node};

fn same(a: &Operand, b: &Operand) -> bool {
    match (a, b) {
        (Operand::Stmt(i), Operand::Stmt(j)) => i == j,
        (Operand::Leaf(l), Operand::Leaf(m)) => l == m,
        (Operand::Num(x), Operand::Num(y)) => x.to_bits() == y.to_bits(),
        (Operand::Stmt(_), Operand::Leaf(_) | Operand::Num(_))
        | (Operand::Leaf(_), Operand::Stmt(_) | Operand::Num(_))
        | (Operand::Num(_), Operand::Stmt(_) | Operand::Leaf(_)) => false,
    }
}

fn reassociable(op: BinaryOp) -> bool {
    match op {
        BinaryOp::Add | BinaryOp::Mul => true,
        BinaryOp::Sub
        | BinaryOp::Div
        | BinaryOp::Pow
        | BinaryOp::Min
        | BinaryOp::Max
        | BinaryOp::Atan2 => false,
    }
}

/// How many times each statement is read (by statements and outputs).
fn uses(p: &Program) -> Vec<usize> {
    let mut n = vec![0usize; p.stmts.len()];
    for o in p.stmts.iter().flat_map(Stmt::operands).chain(&p.outputs) {
        if let Operand::Stmt(i) = o {
            n[*i] += 1;
        }
    }
    n
}

/// The statement computing `a op b` or `b op a`, if any.
fn find(p: &Program, op: BinaryOp, a: &Operand, b: &Operand) -> Option<usize> {
    p.stmts.iter().position(|s| match s {
        Stmt::Binary(o, x, y) => {
            *o == op && ((same(x, a) && same(y, b)) || (same(x, b) && same(y, a)))
        }
        Stmt::Unary(..) | Stmt::Powi(..) | Stmt::Select { .. } => false,
    })
}

/// The statement computing `a op b` in that order, if any.
fn find_ordered(p: &Program, op: BinaryOp, a: &Operand, b: &Operand) -> Option<usize> {
    p.stmts.iter().position(|s| match s {
        Stmt::Binary(o, x, y) => *o == op && same(x, a) && same(y, b),
        Stmt::Unary(..) | Stmt::Powi(..) | Stmt::Select { .. } => false,
    })
}

/// One rewrite: statement `at` becomes `shared op rest`.
struct Regroup {
    at: usize,
    shared: usize,
    rest: Operand,
}

/// The first statement `a op s` (either order) with `s = b op c` read once and
/// `a op b` or `a op c` computed by another statement, or `c − s` with
/// `s = a + b` read once and `c − a` or `c − b` computed.
fn first_regroup(p: &Program) -> Option<Regroup> {
    let n = uses(p);
    for (at, s) in p.stmts.iter().enumerate() {
        let Stmt::Binary(op, x, y) = s else { continue };
        // c − (a + b) → (c − a) − b with c − a computed.
        if *op == BinaryOp::Sub {
            let Operand::Stmt(k) = y else { continue };
            if n[*k] != 1 {
                continue;
            }
            let Stmt::Binary(BinaryOp::Add, a, b) = &p.stmts[*k] else {
                continue;
            };
            for (a, b) in [(a, b), (b, a)] {
                if let Some(shared) = find_ordered(p, BinaryOp::Sub, x, a) {
                    if shared != at {
                        return Some(Regroup {
                            at,
                            shared,
                            rest: b.clone(),
                        });
                    }
                }
            }
            continue;
        }
        if !reassociable(*op) {
            continue;
        }
        for (a, inner) in [(x, y), (y, x)] {
            let Operand::Stmt(k) = inner else { continue };
            if n[*k] != 1 {
                continue;
            }
            let Stmt::Binary(iop, b, c) = &p.stmts[*k] else {
                continue;
            };
            if iop != op {
                continue;
            }
            for (b, c) in [(b, c), (c, b)] {
                if let Some(shared) = find(p, *op, a, b) {
                    if shared != at && shared != *k {
                        return Some(Regroup {
                            at,
                            shared,
                            rest: c.clone(),
                        });
                    }
                }
            }
        }
    }
    None
}

/// The program of `p`'s outputs with statement `change.at` regrouped.
fn rebuild(p: &Program, change: &Regroup) -> Program {
    // The shared statement may come after `at`; it never reads `at` (it reads
    // operands of `at`), so its expression as `p` computes it serves.
    let shared = p.stmt_exprs()[change.shared].clone();
    let mut built: Vec<Expr> = Vec::with_capacity(p.stmts.len());
    for (i, s) in p.stmts.iter().enumerate() {
        let e = match s {
            Stmt::Binary(op, _, _) if i == change.at => Expr::new(Node::Binary(
                *op,
                shared.clone(),
                operand_expr(&built, &change.rest),
            )),
            Stmt::Binary(..) | Stmt::Unary(..) | Stmt::Powi(..) | Stmt::Select { .. } => {
                stmt_expr(&built, s)
            }
        };
        built.push(e);
    }
    let outputs: Vec<Expr> = p.outputs.iter().map(|o| operand_expr(&built, o)).collect();
    straight_line(&outputs)
}

/// `p` with every such regrouping applied, one at a time while each lowers the
/// cost (each removes the inner statement, so at most `p.stmts.len()` rounds).
pub fn reassociate_onto_shared(p: &Program) -> Program {
    let mut p = p.clone();
    for _ in 0..p.stmts.len() {
        let Some(change) = first_regroup(&p) else {
            break;
        };
        let q = rebuild(&p, &change);
        if q.cost() >= p.cost() {
            break;
        }
        p = q;
    }
    p
}
