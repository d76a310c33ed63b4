//! Common-subexpression elimination: the expressions of a kernel as a straight-line
//! program in which every structurally equal value is computed once, each statement
//! after the statements it reads.
//!
//! Statements are numbered in the post-order of a depth-first traversal of the
//! outputs in order, children left to right, so the program depends only on the
//! expressions' structure: never on hash order or on how `Rc` nodes were shared.

use std::collections::HashMap;

use crate::cost::{binary_cost, powi_cost, unary_cost, SELECT};
use crate::expr::{BinaryOp, Cmp, Expr, Node, UnaryOp, Var};
use crate::interp::{apply_binary, apply_unary, Env, EvalError};

/// The value `env` binds to a leaf.
pub fn leaf_value(env: &Env, l: &Leaf) -> Result<f64, EvalError> {
    match l {
        Var::Param(n) => env
            .param(n)
            .ok_or_else(|| EvalError::UnboundParam(n.clone())),
        Var::Field(n) => env
            .field(n)
            .ok_or_else(|| EvalError::UnboundField(n.clone())),
        Var::Grad(n, a) => env
            .grad(n, *a)
            .ok_or_else(|| EvalError::UnboundGrad(n.clone(), *a)),
        Var::Coord(a) => env.coord(*a).ok_or(EvalError::UnboundCoord(*a)),
    }
}

/// A leaf a kernel reads: a parameter, field value, gradient component or coordinate.
pub type Leaf = Var;

/// What a statement or output reads.
#[derive(Clone, Debug, PartialEq)]
pub enum Operand {
    /// The value computed by statement `i`.
    Stmt(usize),
    /// A leaf, read by the caller's accessor.
    Leaf(Leaf),
    /// A literal.
    Num(f64),
}

/// One statement: an operation on operands that are leaves, literals or earlier
/// statements.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// A one-argument operation.
    Unary(UnaryOp, Operand),
    /// A two-argument operation.
    Binary(BinaryOp, Operand, Operand),
    /// aⁿ with an integer exponent.
    Powi(Operand, i32),
    /// `if lhs cmp rhs { then } else { otherwise }` (both branches already computed).
    Select {
        /// The comparison.
        cmp: Cmp,
        /// Left operand of the comparison.
        lhs: Operand,
        /// Right operand of the comparison.
        rhs: Operand,
        /// Value where the comparison holds.
        then: Operand,
        /// Value where it does not.
        otherwise: Operand,
    },
}

impl Stmt {
    /// The operands the statement reads, in order.
    pub fn operands(&self) -> Vec<&Operand> {
        match self {
            Stmt::Unary(_, a) | Stmt::Powi(a, _) => vec![a],
            Stmt::Binary(_, a, b) => vec![a, b],
            Stmt::Select {
                lhs,
                rhs,
                then,
                otherwise,
                ..
            } => vec![lhs, rhs, then, otherwise],
        }
    }
    /// The statement's weight in the cost model ([`crate::cost`]).
    pub fn cost(&self) -> f64 {
        match self {
            Stmt::Unary(op, _) => unary_cost(*op),
            Stmt::Binary(op, _, _) => binary_cost(*op),
            Stmt::Powi(_, n) => powi_cost(*n),
            Stmt::Select { .. } => SELECT,
        }
    }
}

/// A straight-line program computing a kernel's outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// Statements; statement `i` reads only leaves, literals and statements `< i`.
    pub stmts: Vec<Stmt>,
    /// The outputs, in the order of the expressions given to [`straight_line`].
    pub outputs: Vec<Operand>,
}

fn read(vals: &[f64], leaf: &dyn Fn(&Leaf) -> f64, o: &Operand) -> f64 {
    match o {
        Operand::Stmt(i) => vals[*i],
        Operand::Leaf(l) => leaf(l),
        Operand::Num(v) => *v,
    }
}

impl Program {
    /// Total weight of the statements in the cost model.
    pub fn cost(&self) -> f64 {
        self.stmts.iter().map(Stmt::cost).fold(0.0, |a, b| a + b)
    }
    /// Number of operations (statements).
    pub fn op_count(&self) -> usize {
        self.stmts.len()
    }
    /// The leaves the program reads, each once, in order of first use.
    pub fn leaves(&self) -> Vec<Leaf> {
        let mut seen: Vec<Leaf> = Vec::new();
        let mut visit = |o: &Operand| {
            if let Operand::Leaf(l) = o {
                if !seen.contains(l) {
                    seen.push(l.clone());
                }
            }
        };
        for s in &self.stmts {
            for o in s.operands() {
                visit(o);
            }
        }
        for o in &self.outputs {
            visit(o);
        }
        seen
    }
    /// The value of every statement, in order, with `leaf` giving each leaf's value.
    pub fn stmt_values(&self, leaf: &dyn Fn(&Leaf) -> f64) -> Vec<f64> {
        let mut vals: Vec<f64> = Vec::with_capacity(self.stmts.len());
        for s in &self.stmts {
            let v = match s {
                Stmt::Unary(op, a) => apply_unary(*op, read(&vals, leaf, a)),
                Stmt::Binary(op, a, b) => {
                    apply_binary(*op, read(&vals, leaf, a), read(&vals, leaf, b))
                }
                Stmt::Powi(a, n) => read(&vals, leaf, a).powi(*n),
                Stmt::Select {
                    cmp,
                    lhs,
                    rhs,
                    then,
                    otherwise,
                } => {
                    if cmp.holds(read(&vals, leaf, lhs), read(&vals, leaf, rhs)) {
                        read(&vals, leaf, then)
                    } else {
                        read(&vals, leaf, otherwise)
                    }
                }
            };
            vals.push(v);
        }
        vals
    }
    /// Run the program with `leaf` giving each leaf's value; returns the outputs.
    pub fn eval_with(&self, leaf: &dyn Fn(&Leaf) -> f64) -> Vec<f64> {
        let vals = self.stmt_values(leaf);
        self.outputs.iter().map(|o| read(&vals, leaf, o)).collect()
    }
    /// Run the program with the leaves bound in `env` (the interpreter's lookup).
    pub fn eval(&self, env: &Env) -> Result<Vec<f64>, EvalError> {
        // Check every leaf first so the run itself cannot fail.
        for l in self.leaves() {
            leaf_value(env, &l)?;
        }
        Ok(self.eval_with(&|l| leaf_value(env, l).expect("checked above")))
    }
    /// The expression tree of every statement, in order (statements inlined back,
    /// each statement's tree shared by the statements that read it).
    pub fn stmt_exprs(&self) -> Vec<Expr> {
        let mut built: Vec<Expr> = Vec::with_capacity(self.stmts.len());
        for s in &self.stmts {
            let e = stmt_expr(&built, s);
            built.push(e);
        }
        built
    }
    /// The expression tree of output `i` (statements inlined back): the inverse of
    /// [`straight_line`] up to `Rc` sharing.
    pub fn output_expr(&self, i: usize) -> Expr {
        operand_expr(&self.stmt_exprs(), &self.outputs[i])
    }
}

/// The expression an operand denotes, `built[i]` being statement `i`'s.
pub fn operand_expr(built: &[Expr], o: &Operand) -> Expr {
    match o {
        Operand::Stmt(i) => built[*i].clone(),
        Operand::Leaf(l) => l.expr(),
        Operand::Num(v) => Expr::num(*v),
    }
}

/// The expression a statement computes, `built[i]` being statement `i`'s.
pub fn stmt_expr(built: &[Expr], s: &Stmt) -> Expr {
    let o = |o: &Operand| operand_expr(built, o);
    match s {
        Stmt::Unary(op, a) => Expr::new(Node::Unary(*op, o(a))),
        Stmt::Binary(op, a, b) => Expr::new(Node::Binary(*op, o(a), o(b))),
        Stmt::Powi(a, n) => Expr::new(Node::Powi(o(a), *n)),
        Stmt::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => Expr::select(*cmp, o(lhs), o(rhs), o(then), o(otherwise)),
    }
}

/// Hashable identity of an operand: literals by their bits, so `0.0` and `-0.0`
/// stay distinct and every literal is equal to itself.
#[derive(Clone, PartialEq, Eq, Hash)]
enum OperandKey {
    Stmt(usize),
    Leaf(Leaf),
    Num(u64),
}

#[derive(Clone, PartialEq, Eq, Hash)]
enum StmtKey {
    Unary(UnaryOp, OperandKey),
    Binary(BinaryOp, OperandKey, OperandKey),
    Powi(OperandKey, i32),
    Select(Cmp, [OperandKey; 4]),
}

fn key(o: &Operand) -> OperandKey {
    match o {
        Operand::Stmt(i) => OperandKey::Stmt(*i),
        Operand::Leaf(l) => OperandKey::Leaf(l.clone()),
        Operand::Num(v) => OperandKey::Num(v.to_bits()),
    }
}

fn stmt_key(s: &Stmt) -> StmtKey {
    match s {
        Stmt::Unary(op, a) => StmtKey::Unary(*op, key(a)),
        Stmt::Binary(op, a, b) => StmtKey::Binary(*op, key(a), key(b)),
        Stmt::Powi(a, n) => StmtKey::Powi(key(a), *n),
        Stmt::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => StmtKey::Select(*cmp, [key(lhs), key(rhs), key(then), key(otherwise)]),
    }
}

/// Builds a program by hash-consing statements. The hash maps are used only for
/// lookup; numbering follows the traversal, so hash order never shows.
struct Builder<'a> {
    stmts: Vec<Stmt>,
    index: HashMap<StmtKey, usize>,
    /// Operand of each node already visited, by node identity (so `Rc`-shared
    /// subtrees are traversed once). Sound because `'a` keeps the nodes alive.
    memo: HashMap<usize, Operand>,
    _roots: std::marker::PhantomData<&'a Expr>,
}

impl<'a> Builder<'a> {
    fn push(&mut self, s: Stmt) -> Operand {
        let k = stmt_key(&s);
        if let Some(&i) = self.index.get(&k) {
            return Operand::Stmt(i);
        }
        let i = self.stmts.len();
        self.stmts.push(s);
        self.index.insert(k, i);
        Operand::Stmt(i)
    }

    fn operand(&mut self, e: &'a Expr) -> Operand {
        let id = crate::cost::addr(e);
        if let Some(o) = self.memo.get(&id) {
            return o.clone();
        }
        let o = match e.node() {
            Node::Num(v) => Operand::Num(*v),
            Node::Param(n) => Operand::Leaf(Var::Param(n.clone())),
            Node::Field(n) => Operand::Leaf(Var::Field(n.clone())),
            Node::Grad(n, a) => Operand::Leaf(Var::Grad(n.clone(), *a)),
            Node::Coord(a) => Operand::Leaf(Var::Coord(*a)),
            Node::Unary(op, a) => {
                let a = self.operand(a);
                self.push(Stmt::Unary(*op, a))
            }
            Node::Binary(op, a, b) => {
                let a = self.operand(a);
                let b = self.operand(b);
                self.push(Stmt::Binary(*op, a, b))
            }
            Node::Powi(a, n) => {
                let a = self.operand(a);
                self.push(Stmt::Powi(a, *n))
            }
            Node::Select {
                cmp,
                lhs,
                rhs,
                then,
                otherwise,
            } => {
                let lhs = self.operand(lhs);
                let rhs = self.operand(rhs);
                let then = self.operand(then);
                let otherwise = self.operand(otherwise);
                self.push(Stmt::Select {
                    cmp: *cmp,
                    lhs,
                    rhs,
                    then,
                    otherwise,
                })
            }
        };
        self.memo.insert(id, o.clone());
        o
    }
}

/// The straight-line program computing `outputs`, each structurally equal value once.
pub fn straight_line(outputs: &[Expr]) -> Program {
    let mut b = Builder {
        stmts: Vec::new(),
        index: HashMap::new(),
        memo: HashMap::new(),
        _roots: std::marker::PhantomData,
    };
    let outs = outputs.iter().map(|e| b.operand(e)).collect();
    Program {
        stmts: b.stmts,
        outputs: outs,
    }
}
