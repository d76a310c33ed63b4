//! The cost model: the time an expression takes to evaluate, as a weighted count of
//! its floating-point operations, where division, square root and transcendental
//! functions weigh many times an addition.
//!
//! Weights are integers (so sums are exact in f64) and roughly follow the
//! reciprocal throughputs of a current x86-64 core: add/mul/min/max ≈ 1 cycle,
//! a divide ≈ 8, a square root ≈ 12, a libm call ≈ 20–40.

use std::collections::HashMap;

use crate::expr::{BinaryOp, Expr, Node, UnaryOp};

/// Weight of a leaf (parameter, field, gradient component, coordinate) or literal.
pub const LEAF: f64 = 0.0;
/// Weight of an addition, subtraction, negation, multiplication, min, max or abs.
pub const CHEAP: f64 = 1.0;
/// Weight of a piecewise selection (a compare and a conditional move).
pub const SELECT: f64 = 2.0;
/// Weight of a division.
pub const DIV: f64 = 8.0;
/// Weight of a square root.
pub const SQRT: f64 = 12.0;
/// Weight of ln and exp.
pub const LN_EXP: f64 = 25.0;
/// Weight of sin, cos and tanh.
pub const TRIG: f64 = 30.0;
/// Weight of a real power and of atan2.
pub const POWF_ATAN2: f64 = 40.0;

/// Multiplications that binary exponentiation (what `f64::powi` with a constant
/// exponent lowers to) spends on `x^n`, plus a division for a negative `n`.
pub fn powi_cost(n: i32) -> f64 {
    let m = n.unsigned_abs();
    let muls = if m <= 1 {
        0
    } else {
        // ⌊log₂ m⌋ squarings and (popcount − 1) extra products.
        (31 - m.leading_zeros()) + m.count_ones() - 1
    };
    let div = if n < 0 { DIV } else { 0.0 };
    f64::from(muls) * CHEAP + div
}

/// Weight of a unary operation itself.
pub fn unary_cost(op: UnaryOp) -> f64 {
    match op {
        UnaryOp::Neg | UnaryOp::Abs => CHEAP,
        UnaryOp::Sqrt => SQRT,
        UnaryOp::Ln | UnaryOp::Exp => LN_EXP,
        UnaryOp::Tanh | UnaryOp::Sin | UnaryOp::Cos => TRIG,
    }
}

/// Weight of a binary operation itself.
pub fn binary_cost(op: BinaryOp) -> f64 {
    match op {
        BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Min | BinaryOp::Max => CHEAP,
        BinaryOp::Div => DIV,
        BinaryOp::Pow | BinaryOp::Atan2 => POWF_ATAN2,
    }
}

/// Weight of the operation at the root of `node`, children excluded.
pub fn node_cost(node: &Node) -> f64 {
    match node {
        Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => LEAF,
        Node::Unary(op, _) => unary_cost(*op),
        Node::Binary(op, _, _) => binary_cost(*op),
        Node::Powi(_, n) => powi_cost(*n),
        Node::Select { .. } => SELECT,
    }
}

/// Whether the node is an operation (not a leaf or literal).
fn is_op(node: &Node) -> bool {
    match node {
        Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => false,
        Node::Unary(..) | Node::Binary(..) | Node::Powi(..) | Node::Select { .. } => true,
    }
}

/// Address of the shared node, the key of pointer-identity memo tables.
pub(crate) fn addr(e: &Expr) -> usize {
    e.node() as *const Node as usize
}

fn tree_fold(e: &Expr, memo: &mut HashMap<usize, f64>, w: &dyn Fn(&Node) -> f64) -> f64 {
    if let Some(&c) = memo.get(&addr(e)) {
        return c;
    }
    let c = w(e.node())
        + e.children()
            .into_iter()
            .map(|c| tree_fold(c, memo, w))
            .sum::<f64>();
    memo.insert(addr(e), c);
    c
}

/// Cost of evaluating `e` as a tree: every use of a subterm is paid for.
///
/// Memoised on node identity, so trees that share `Rc` subterms (as derivatives do)
/// cost linear time to weigh even when their tree cost is exponential.
pub fn tree_cost(e: &Expr) -> f64 {
    tree_fold(e, &mut HashMap::new(), &node_cost)
}

/// Cost of evaluating all `roots` with every structurally equal subterm computed
/// once: the cost of their common-subexpression-eliminated program.
pub fn dag_cost(roots: &[Expr]) -> f64 {
    crate::cse::straight_line(roots).cost()
}

/// Number of operations (non-leaf nodes) of `e` as a tree.
pub fn op_count(e: &Expr) -> usize {
    tree_fold(e, &mut HashMap::new(), &|n| {
        if is_op(n) {
            1.0
        } else {
            0.0
        }
    }) as usize
}

/// Number of distinct operations of all `roots` (each structurally equal subterm once).
pub fn dag_op_count(roots: &[Expr]) -> usize {
    crate::cse::straight_line(roots).stmts.len()
}
