//! Shared negations: in a straight-line program, k ≥ 2 negated products −(a · xᵢ)
//! with a common factor a become (−a) · xᵢ, one negation in place of k.
//!
//! Exact: negation flips the sign bit only and rounding to nearest is symmetric,
//! so (−a) · x and −(a · x) are the same f64 for every a and x (NaN payloads
//! aside). The e-graph cannot see the saving: each root alone is as cheap either way.

use crate::cse::{operand_expr, stmt_expr, straight_line, Operand, Program, Stmt};
use crate::expr::{BinaryOp, Expr, Node, UnaryOp};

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

/// A negation `−(p · q)` whose product is read by nothing else.
struct NegatedProduct {
    at: usize,
    factors: [Operand; 2],
}

fn negated_products(p: &Program) -> Vec<NegatedProduct> {
    let mut uses = vec![0usize; p.stmts.len()];
    for o in p.stmts.iter().flat_map(Stmt::operands).chain(&p.outputs) {
        if let Operand::Stmt(i) = o {
            uses[*i] += 1;
        }
    }
    let mut found = Vec::new();
    for (at, s) in p.stmts.iter().enumerate() {
        let Stmt::Unary(UnaryOp::Neg, Operand::Stmt(k)) = s else {
            continue;
        };
        if uses[*k] != 1 {
            continue;
        }
        if let Stmt::Binary(BinaryOp::Mul, a, b) = &p.stmts[*k] {
            found.push(NegatedProduct {
                at,
                factors: [a.clone(), b.clone()],
            });
        }
    }
    found
}

/// `p` with the negations of products sharing a factor moved onto that factor,
/// factors taken greedily by how many negations they serve (ties: first seen);
/// `p` itself if nothing is shared or the cost would not drop.
pub fn share_negations(p: &Program) -> Program {
    let mut open = negated_products(p);
    // (negation statement, shared factor, other factor)
    let mut assigned: Vec<(usize, Operand, Operand)> = Vec::new();
    loop {
        let mut best: Option<(Operand, usize)> = None;
        for n in &open {
            for f in n
                .factors
                .iter()
                .take(if same(&n.factors[0], &n.factors[1]) {
                    1
                } else {
                    2
                })
            {
                let count = open
                    .iter()
                    .filter(|m| m.factors.iter().any(|g| same(g, f)))
                    .count();
                if count >= 2 && best.as_ref().is_none_or(|(_, c)| count > *c) {
                    best = Some((f.clone(), count));
                }
            }
        }
        let Some((factor, _)) = best else { break };
        open.retain(|n| {
            let hit = n.factors.iter().position(|g| same(g, &factor));
            match hit {
                Some(i) => {
                    assigned.push((n.at, factor.clone(), n.factors[1 - i].clone()));
                    false
                }
                None => true,
            }
        });
    }
    if assigned.is_empty() {
        return p.clone();
    }
    let mut built: Vec<Expr> = Vec::with_capacity(p.stmts.len());
    for (i, s) in p.stmts.iter().enumerate() {
        let e = match assigned.iter().find(|(at, _, _)| *at == i) {
            Some((_, factor, other)) => {
                let negated = match factor {
                    Operand::Num(v) => Expr::num(-v),
                    Operand::Stmt(_) | Operand::Leaf(_) => {
                        Expr::new(Node::Unary(UnaryOp::Neg, operand_expr(&built, factor)))
                    }
                };
                Expr::new(Node::Binary(
                    BinaryOp::Mul,
                    negated,
                    operand_expr(&built, other),
                ))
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
