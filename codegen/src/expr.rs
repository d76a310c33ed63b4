//! The scalar expression IR: a tree over numbers, parameters, fields, gradient
//! components of fields and coordinates, closed under the arithmetic, elementary
//! functions and piecewise selection that free energies and mobilities use.
//!
//! Nodes are immutable and shared through `Rc`, so derivative trees that reuse a
//! subterm hold it once in memory; sharing in the *emitted* code is the job of
//! the e-graph and CSE passes, not of this representation.

use std::fmt;
use std::rc::Rc;

/// An interned-enough name for a field, parameter or auxiliary quantity.
pub type Name = Rc<str>;

/// Build a [`Name`] from anything string-like.
pub fn name(s: &str) -> Name {
    Rc::from(s)
}

/// A spatial axis index: 0 is x (or r in axisymmetric geometry), 1 is y (or z), 2 is z.
pub type Axis = usize;

/// One-argument operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum UnaryOp {
    /// −a
    Neg,
    /// √a
    Sqrt,
    /// ln a (natural logarithm)
    Ln,
    /// eᵃ
    Exp,
    /// tanh a
    Tanh,
    /// |a|
    Abs,
    /// sin a (needed by anisotropy laws)
    Sin,
    /// cos a
    Cos,
}

/// Two-argument operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BinaryOp {
    /// a + b
    Add,
    /// a − b
    Sub,
    /// a · b
    Mul,
    /// a / b
    Div,
    /// aᵇ with a real exponent (defined for a > 0)
    Pow,
    /// min(a, b)
    Min,
    /// max(a, b)
    Max,
    /// atan2(a, b), the angle of the vector (b, a)
    Atan2,
}

/// Comparison used by piecewise selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Cmp {
    /// a < b
    Lt,
    /// a ≤ b
    Le,
    /// a > b
    Gt,
    /// a ≥ b
    Ge,
}

impl Cmp {
    /// Evaluate the comparison.
    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Gt => a > b,
            Cmp::Ge => a >= b,
        }
    }
}

/// A node of the expression tree.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    /// A literal number.
    Num(f64),
    /// A named model parameter (its value comes from the parameter set).
    Param(Name),
    /// The value of a named field (or auxiliary cell quantity such as a potential).
    Field(Name),
    /// The gradient component ∂ψ/∂x_axis of a named field.
    Grad(Name, Axis),
    /// The coordinate x_axis (r for axis 0 in axisymmetric geometry).
    Coord(Axis),
    /// A one-argument operation.
    Unary(UnaryOp, Expr),
    /// A two-argument operation.
    Binary(BinaryOp, Expr, Expr),
    /// aⁿ with an integer exponent (defined for every a, n ≥ 0; a ≠ 0 for n < 0).
    Powi(Expr, i32),
    /// `if lhs cmp rhs { then } else { otherwise }`.
    Select {
        /// The comparison.
        cmp: Cmp,
        /// Left operand of the comparison.
        lhs: Expr,
        /// Right operand of the comparison.
        rhs: Expr,
        /// Value where the comparison holds.
        then: Expr,
        /// Value where it does not.
        otherwise: Expr,
    },
}

/// A shared, immutable scalar expression.
#[derive(Clone, PartialEq)]
pub struct Expr(Rc<Node>);

impl Expr {
    /// Wrap a node.
    pub fn new(node: Node) -> Self {
        Expr(Rc::new(node))
    }
    /// The node at the root.
    pub fn node(&self) -> &Node {
        &self.0
    }
    /// Whether two handles point at the same allocation (cheap identity test).
    pub fn ptr_eq(&self, other: &Expr) -> bool {
        Rc::ptr_eq(&self.0, &other.0)
    }
    /// A literal.
    pub fn num(v: f64) -> Self {
        Expr::new(Node::Num(v))
    }
    /// A parameter reference.
    pub fn param(n: &str) -> Self {
        Expr::new(Node::Param(name(n)))
    }
    /// A field value.
    pub fn field(n: &str) -> Self {
        Expr::new(Node::Field(name(n)))
    }
    /// A gradient component of a field.
    pub fn grad(n: &str, axis: Axis) -> Self {
        Expr::new(Node::Grad(name(n), axis))
    }
    /// A coordinate.
    pub fn coord(axis: Axis) -> Self {
        Expr::new(Node::Coord(axis))
    }
    /// The literal value, if this is a literal.
    pub fn as_num(&self) -> Option<f64> {
        match self.node() {
            Node::Num(v) => Some(*v),
            _ => None,
        }
    }
    fn unary(op: UnaryOp, a: Expr) -> Self {
        Expr::new(Node::Unary(op, a))
    }
    fn binary(op: BinaryOp, a: Expr, b: Expr) -> Self {
        Expr::new(Node::Binary(op, a, b))
    }
    /// √self
    pub fn sqrt(self) -> Self {
        Self::unary(UnaryOp::Sqrt, self)
    }
    /// ln self
    pub fn ln(self) -> Self {
        Self::unary(UnaryOp::Ln, self)
    }
    /// exp self
    pub fn exp(self) -> Self {
        Self::unary(UnaryOp::Exp, self)
    }
    /// tanh self
    pub fn tanh(self) -> Self {
        Self::unary(UnaryOp::Tanh, self)
    }
    /// |self|
    pub fn abs(self) -> Self {
        Self::unary(UnaryOp::Abs, self)
    }
    /// sin self
    pub fn sin(self) -> Self {
        Self::unary(UnaryOp::Sin, self)
    }
    /// cos self
    pub fn cos(self) -> Self {
        Self::unary(UnaryOp::Cos, self)
    }
    /// self^e with a real exponent.
    pub fn pow(self, e: Expr) -> Self {
        Self::binary(BinaryOp::Pow, self, e)
    }
    /// self^n with an integer exponent.
    pub fn powi(self, n: i32) -> Self {
        Expr::new(Node::Powi(self, n))
    }
    /// min(self, b)
    pub fn min(self, b: Expr) -> Self {
        Self::binary(BinaryOp::Min, self, b)
    }
    /// max(self, b)
    pub fn max(self, b: Expr) -> Self {
        Self::binary(BinaryOp::Max, self, b)
    }
    /// atan2(self, x): the angle of the vector (x, self).
    pub fn atan2(self, x: Expr) -> Self {
        Self::binary(BinaryOp::Atan2, self, x)
    }
    /// Piecewise: `if lhs cmp rhs { then } else { otherwise }`.
    pub fn select(cmp: Cmp, lhs: Expr, rhs: Expr, then: Expr, otherwise: Expr) -> Self {
        Expr::new(Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        })
    }
    /// Sum of many terms (0 for none).
    pub fn sum<I: IntoIterator<Item = Expr>>(terms: I) -> Self {
        let mut it = terms.into_iter();
        match it.next() {
            None => Expr::num(0.0),
            Some(first) => it.fold(first, |acc, t| acc + t),
        }
    }
    /// Product of many factors (1 for none).
    pub fn product<I: IntoIterator<Item = Expr>>(factors: I) -> Self {
        let mut it = factors.into_iter();
        match it.next() {
            None => Expr::num(1.0),
            Some(first) => it.fold(first, |acc, t| acc * t),
        }
    }
    /// Number of nodes in the tree, counting shared subtrees once per use.
    pub fn tree_size(&self) -> usize {
        1 + self.children().iter().map(|c| c.tree_size()).sum::<usize>()
    }
    /// The direct children, in order.
    pub fn children(&self) -> Vec<&Expr> {
        match self.node() {
            Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => {
                vec![]
            }
            Node::Unary(_, a) | Node::Powi(a, _) => vec![a],
            Node::Binary(_, a, b) => vec![a, b],
            Node::Select {
                lhs,
                rhs,
                then,
                otherwise,
                ..
            } => vec![lhs, rhs, then, otherwise],
        }
    }
}

impl fmt::Debug for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.node(), f)
    }
}

impl From<f64> for Expr {
    fn from(v: f64) -> Self {
        Expr::num(v)
    }
}

macro_rules! binop_impl {
    ($trait:ident, $method:ident, $op:expr) => {
        impl std::ops::$trait for Expr {
            type Output = Expr;
            fn $method(self, rhs: Expr) -> Expr {
                Expr::binary($op, self, rhs)
            }
        }
        impl std::ops::$trait<&Expr> for &Expr {
            type Output = Expr;
            fn $method(self, rhs: &Expr) -> Expr {
                Expr::binary($op, self.clone(), rhs.clone())
            }
        }
        impl std::ops::$trait<f64> for Expr {
            type Output = Expr;
            fn $method(self, rhs: f64) -> Expr {
                Expr::binary($op, self, Expr::num(rhs))
            }
        }
        impl std::ops::$trait<Expr> for f64 {
            type Output = Expr;
            fn $method(self, rhs: Expr) -> Expr {
                Expr::binary($op, Expr::num(self), rhs)
            }
        }
    };
}
binop_impl!(Add, add, BinaryOp::Add);
binop_impl!(Sub, sub, BinaryOp::Sub);
binop_impl!(Mul, mul, BinaryOp::Mul);
binop_impl!(Div, div, BinaryOp::Div);

impl std::ops::Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::unary(UnaryOp::Neg, self)
    }
}
impl std::ops::Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::unary(UnaryOp::Neg, self.clone())
    }
}

/// A variable an expression can be differentiated with respect to.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// The value of a field.
    Field(Name),
    /// A gradient component of a field.
    Grad(Name, Axis),
    /// A coordinate.
    Coord(Axis),
    /// A parameter.
    Param(Name),
}

impl Var {
    /// The expression that reads this variable.
    pub fn expr(&self) -> Expr {
        match self {
            Var::Field(n) => Expr::new(Node::Field(n.clone())),
            Var::Grad(n, a) => Expr::new(Node::Grad(n.clone(), *a)),
            Var::Coord(a) => Expr::coord(*a),
            Var::Param(n) => Expr::new(Node::Param(n.clone())),
        }
    }
}

/// Vector helpers that lower to components in `dim` dimensions.
pub mod vector {
    use super::{Axis, Expr};

    /// ∇ψ as its `dim` components.
    pub fn grad(field: &str, dim: usize) -> Vec<Expr> {
        (0..dim).map(|a: Axis| Expr::grad(field, a)).collect()
    }
    /// a · b
    pub fn dot(a: &[Expr], b: &[Expr]) -> Expr {
        assert_eq!(a.len(), b.len(), "dot of vectors of different lengths");
        Expr::sum(a.iter().zip(b).map(|(x, y)| x * y))
    }
    /// |a|²
    pub fn norm_sq(a: &[Expr]) -> Expr {
        Expr::sum(a.iter().map(|x| x.clone().powi(2)))
    }
    /// |∇ψ|² in `dim` dimensions.
    pub fn grad_norm_sq(field: &str, dim: usize) -> Expr {
        norm_sq(&grad(field, dim))
    }
    /// s · a
    pub fn scale(s: &Expr, a: &[Expr]) -> Vec<Expr> {
        a.iter().map(|x| s * x).collect()
    }
    /// a + b
    pub fn add(a: &[Expr], b: &[Expr]) -> Vec<Expr> {
        assert_eq!(a.len(), b.len(), "sum of vectors of different lengths");
        a.iter().zip(b).map(|(x, y)| x + y).collect()
    }
}
