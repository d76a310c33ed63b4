//! Exact symbolic partial derivatives ∂e/∂v of an expression with respect to a
//! field value, a gradient component, a coordinate or a parameter, treating the
//! four kinds of leaf as independent variables (the jet-space derivative a
//! variational derivative needs); plus leaf substitution.
//!
//! Non-smooth nodes are differentiated almost everywhere: `Select` by the
//! derivative of the selected branch (the comparison is kept as written),
//! `min(a, b)` as `a ≤ b ? a' : b'`, `max(a, b)` as `a ≥ b ? a' : b'` and `|a|` as
//! `sign(a)·a'` with `sign(a) = a < 0 ? −1 : 1`.
//!
//! Results are built through the [`smart`] constructors, which apply only
//! identities that are exact in f64 arithmetic on finite operands, so that
//! derivative trees do not fill with `0·x` and `1·x`.

use std::collections::HashMap;
use std::fmt;

use crate::expr::{BinaryOp, Cmp, Expr, Node, UnaryOp, Var};

/// Constructors that apply only exactly-safe local identities.
///
/// With finite operands (the states a phase-field model evaluates are finite):
/// `0 + x → x`, `x + 0 → x`, `x − 0 → x`, `0 − x → −x`, `1·x → x`, `x·1 → x`,
/// `0·x → 0` (exact for finite x up to the sign of zero), `−1·x → −x`, `−(−x) → x`,
/// `x/1 → x`, `x¹ → x`, `x⁰ → 1`, and the folding of an operation on literals into
/// the literal f64 result. Signs move without rounding (IEEE negation is exact and
/// round-to-nearest is symmetric): `a + (−b) → a − b`, `(−a) + b → b − a`,
/// `a − (−b) → a + b`, `(−a)·b`, `a·(−b) → −(a·b)`, `(−a)(−b) → ab`,
/// `(−a)/b`, `a/(−b) → −(a/b)`, and the same with a negative literal for `−a`
/// or `−b` (so signs collect at sums, where they become subtractions).
pub mod smart {
    use crate::expr::{BinaryOp, Expr, Node, UnaryOp};

    fn lit(e: &Expr) -> Option<f64> {
        e.as_num()
    }
    fn is(e: &Expr, v: f64) -> bool {
        lit(e) == Some(v)
    }
    /// `x` where `e` is `−x` (a negation node; literals are folded instead).
    fn negated(e: &Expr) -> Option<Expr> {
        if let Node::Unary(UnaryOp::Neg, x) = e.node() {
            Some(x.clone())
        } else {
            None
        }
    }
    /// Whether `e` is the literal zero (either sign).
    pub fn is_zero(e: &Expr) -> bool {
        is(e, 0.0)
    }
    /// Whether `e` is the literal one.
    pub fn is_one(e: &Expr) -> bool {
        is(e, 1.0)
    }
    /// a + b
    pub fn add(a: Expr, b: Expr) -> Expr {
        if let (Some(x), Some(y)) = (lit(&a), lit(&b)) {
            Expr::num(x + y)
        } else if is_zero(&a) {
            b
        } else if is_zero(&b) {
            a
        } else if let Some(nb) = negated(&b) {
            sub(a, nb)
        } else if let Some(na) = negated(&a) {
            sub(b, na)
        } else {
            Expr::new(Node::Binary(BinaryOp::Add, a, b))
        }
    }
    /// a − b
    pub fn sub(a: Expr, b: Expr) -> Expr {
        if let (Some(x), Some(y)) = (lit(&a), lit(&b)) {
            Expr::num(x - y)
        } else if is_zero(&a) {
            neg(b)
        } else if is_zero(&b) {
            a
        } else if let Some(nb) = negated(&b) {
            add(a, nb)
        } else {
            Expr::new(Node::Binary(BinaryOp::Sub, a, b))
        }
    }
    /// a · b
    pub fn mul(a: Expr, b: Expr) -> Expr {
        if let (Some(x), Some(y)) = (lit(&a), lit(&b)) {
            return Expr::num(x * y);
        }
        if is_zero(&a) || is_zero(&b) {
            return Expr::num(0.0);
        }
        if is_one(&a) {
            return b;
        }
        if is_one(&b) {
            return a;
        }
        if is(&a, -1.0) {
            return neg(b);
        }
        if is(&b, -1.0) {
            return neg(a);
        }
        if let Some(x) = lit(&a).filter(|x| *x < 0.0) {
            return neg(mul(Expr::num(-x), b));
        }
        if let Some(y) = lit(&b).filter(|y| *y < 0.0) {
            return neg(mul(a, Expr::num(-y)));
        }
        match (negated(&a), negated(&b)) {
            (Some(x), Some(y)) => mul(x, y),
            (Some(x), None) => neg(mul(x, b)),
            (None, Some(y)) => neg(mul(a, y)),
            (None, None) => Expr::new(Node::Binary(BinaryOp::Mul, a, b)),
        }
    }
    /// a / b
    pub fn div(a: Expr, b: Expr) -> Expr {
        if let (Some(x), Some(y)) = (lit(&a), lit(&b)) {
            Expr::num(x / y)
        } else if is_one(&b) {
            a
        } else if let Some(x) = lit(&a).filter(|x| *x < 0.0) {
            neg(div(Expr::num(-x), b))
        } else if let Some(y) = lit(&b).filter(|y| *y < 0.0) {
            neg(div(a, Expr::num(-y)))
        } else {
            match (negated(&a), negated(&b)) {
                (Some(x), Some(y)) => div(x, y),
                (Some(x), None) => neg(div(x, b)),
                (None, Some(y)) => neg(div(a, y)),
                (None, None) => Expr::new(Node::Binary(BinaryOp::Div, a, b)),
            }
        }
    }
    /// −a
    pub fn neg(a: Expr) -> Expr {
        if let Some(x) = lit(&a) {
            return Expr::num(-x);
        }
        if let Node::Unary(UnaryOp::Neg, x) = a.node() {
            return x.clone();
        }
        Expr::new(Node::Unary(UnaryOp::Neg, a))
    }
    /// aⁿ
    pub fn powi(a: Expr, n: i32) -> Expr {
        if n == 0 {
            return Expr::num(1.0);
        }
        if n == 1 {
            return a;
        }
        if let Some(x) = lit(&a) {
            return Expr::num(x.powi(n));
        }
        Expr::new(Node::Powi(a, n))
    }
    /// aᵇ with a real exponent.
    pub fn pow(a: Expr, b: Expr) -> Expr {
        if let (Some(x), Some(y)) = (lit(&a), lit(&b)) {
            Expr::num(x.powf(y))
        } else if is_one(&b) {
            a
        } else {
            Expr::new(Node::Binary(BinaryOp::Pow, a, b))
        }
    }
    /// A one-argument node, folding a literal operand.
    pub fn unary(op: UnaryOp, a: Expr) -> Expr {
        if op == UnaryOp::Neg {
            return neg(a);
        }
        match lit(&a) {
            Some(x) => Expr::num(crate::interp::apply_unary(op, x)),
            None => Expr::new(Node::Unary(op, a)),
        }
    }
    /// Σ terms (literal 0 for none).
    pub fn sum<I: IntoIterator<Item = Expr>>(terms: I) -> Expr {
        terms.into_iter().fold(Expr::num(0.0), add)
    }
    /// Π factors (literal 1 for none).
    pub fn product<I: IntoIterator<Item = Expr>>(factors: I) -> Expr {
        factors.into_iter().fold(Expr::num(1.0), mul)
    }
}

use smart::{add, div, is_zero, mul, neg, powi, sub};

/// Why a derivative could not be formed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DiffError {
    /// `d(aⁿ) = n aⁿ⁻¹ a'` with `n − 1` not representable as an `i32`.
    ExponentOverflow {
        /// The exponent n.
        exponent: i32,
    },
}

impl fmt::Display for DiffError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DiffError::ExponentOverflow { exponent } => {
                write!(
                    f,
                    "cannot differentiate a^{exponent}: exponent − 1 overflows"
                )
            }
        }
    }
}

impl std::error::Error for DiffError {}

/// ∂e/∂v, exact (almost everywhere for the piecewise nodes, see the module
/// documentation). Shared subtrees are differentiated once.
pub fn derivative(e: &Expr, v: &Var) -> Result<Expr, DiffError> {
    let mut memo = HashMap::new();
    derivative_memo(e, v, &mut memo)
}

/// The memo is keyed by node address; every key is a node of the caller's `e`,
/// alive for the whole call.
fn derivative_memo(
    e: &Expr,
    v: &Var,
    memo: &mut HashMap<*const Node, Expr>,
) -> Result<Expr, DiffError> {
    let key = e.node() as *const Node;
    if let Some(d) = memo.get(&key) {
        return Ok(d.clone());
    }
    let one_if = |hit: bool| Expr::num(if hit { 1.0 } else { 0.0 });
    let d = match e.node() {
        Node::Num(_) => Expr::num(0.0),
        Node::Param(n) => one_if(matches!(v, Var::Param(m) if m == n)),
        Node::Field(n) => one_if(matches!(v, Var::Field(m) if m == n)),
        Node::Grad(n, a) => one_if(matches!(v, Var::Grad(m, b) if m == n && a == b)),
        Node::Coord(a) => one_if(matches!(v, Var::Coord(b) if a == b)),
        Node::Unary(op, a) => {
            let da = derivative_memo(a, v, memo)?;
            if is_zero(&da) {
                Expr::num(0.0)
            } else {
                match op {
                    UnaryOp::Neg => neg(da),
                    // (√a)' = a' / (2√a)
                    UnaryOp::Sqrt => div(da, mul(Expr::num(2.0), e.clone())),
                    // (ln a)' = a' / a
                    UnaryOp::Ln => div(da, a.clone()),
                    // (eᵃ)' = eᵃ a'
                    UnaryOp::Exp => mul(e.clone(), da),
                    // (tanh a)' = (1 − tanh² a) a'
                    UnaryOp::Tanh => mul(sub(Expr::num(1.0), powi(e.clone(), 2)), da),
                    // |a|' = sign(a) a', sign(a) = a < 0 ? −1 : 1
                    UnaryOp::Abs => mul(
                        Expr::select(
                            Cmp::Lt,
                            a.clone(),
                            Expr::num(0.0),
                            Expr::num(-1.0),
                            Expr::num(1.0),
                        ),
                        da,
                    ),
                    UnaryOp::Sin => mul(smart::unary(UnaryOp::Cos, a.clone()), da),
                    UnaryOp::Cos => neg(mul(smart::unary(UnaryOp::Sin, a.clone()), da)),
                }
            }
        }
        Node::Binary(op, a, b) => {
            let da = derivative_memo(a, v, memo)?;
            let db = derivative_memo(b, v, memo)?;
            binary_derivative(*op, e, a, b, da, db)
        }
        Node::Powi(a, n) => {
            let da = derivative_memo(a, v, memo)?;
            if is_zero(&da) || *n == 0 {
                Expr::num(0.0)
            } else {
                let m = n
                    .checked_sub(1)
                    .ok_or(DiffError::ExponentOverflow { exponent: *n })?;
                // (aⁿ)' = n aⁿ⁻¹ a'
                mul(mul(Expr::num(f64::from(*n)), powi(a.clone(), m)), da)
            }
        }
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            let dt = derivative_memo(then, v, memo)?;
            let de = derivative_memo(otherwise, v, memo)?;
            piecewise(*cmp, lhs, rhs, dt, de)
        }
    };
    memo.insert(key, d.clone());
    Ok(d)
}

/// `lhs cmp rhs ? dt : de`, collapsed when both branches are the same literal or node.
fn piecewise(cmp: Cmp, lhs: &Expr, rhs: &Expr, dt: Expr, de: Expr) -> Expr {
    let same_literal =
        matches!((dt.as_num(), de.as_num()), (Some(x), Some(y)) if x.to_bits() == y.to_bits());
    if same_literal || dt.ptr_eq(&de) {
        dt
    } else {
        Expr::select(cmp, lhs.clone(), rhs.clone(), dt, de)
    }
}

fn binary_derivative(op: BinaryOp, e: &Expr, a: &Expr, b: &Expr, da: Expr, db: Expr) -> Expr {
    let (za, zb) = (is_zero(&da), is_zero(&db));
    match op {
        BinaryOp::Add => add(da, db),
        BinaryOp::Sub => sub(da, db),
        // (ab)' = a'b + ab'
        BinaryOp::Mul => add(mul(da, b.clone()), mul(a.clone(), db)),
        // (a/b)' = a'/b − a b'/b²
        BinaryOp::Div => {
            if za && zb {
                Expr::num(0.0)
            } else if zb {
                div(da, b.clone())
            } else if za {
                neg(div(mul(a.clone(), db), powi(b.clone(), 2)))
            } else {
                div(
                    sub(mul(da, b.clone()), mul(a.clone(), db)),
                    powi(b.clone(), 2),
                )
            }
        }
        // (aᵇ)' = b aᵇ⁻¹ a' + aᵇ ln(a) b'
        BinaryOp::Pow => {
            let power_term = if za {
                Expr::num(0.0)
            } else {
                mul(
                    mul(
                        b.clone(),
                        smart::pow(a.clone(), sub(b.clone(), Expr::num(1.0))),
                    ),
                    da,
                )
            };
            if zb {
                power_term
            } else {
                add(
                    power_term,
                    mul(mul(e.clone(), smart::unary(UnaryOp::Ln, a.clone())), db),
                )
            }
        }
        BinaryOp::Min => piecewise(Cmp::Le, a, b, da, db),
        BinaryOp::Max => piecewise(Cmp::Ge, a, b, da, db),
        // atan2(a, b)' = (b a' − a b') / (a² + b²)
        BinaryOp::Atan2 => {
            if za && zb {
                Expr::num(0.0)
            } else {
                div(
                    sub(mul(b.clone(), da), mul(a.clone(), db)),
                    add(powi(a.clone(), 2), powi(b.clone(), 2)),
                )
            }
        }
    }
}

/// Replace leaves: `f` is called on every leaf node (`Num`, `Param`, `Field`,
/// `Grad`, `Coord`); where it returns `Some(r)` the leaf becomes `r`. Interior
/// nodes are rebuilt unchanged in kind (no simplification) only when a child
/// changed, and each shared subtree is rebuilt once.
pub fn substitute(e: &Expr, f: &mut dyn FnMut(&Node) -> Option<Expr>) -> Expr {
    let mut memo = HashMap::new();
    substitute_memo(e, f, &mut memo)
}

fn substitute_memo(
    e: &Expr,
    f: &mut dyn FnMut(&Node) -> Option<Expr>,
    memo: &mut HashMap<*const Node, Expr>,
) -> Expr {
    let key = e.node() as *const Node;
    if let Some(r) = memo.get(&key) {
        return r.clone();
    }
    let mut go = |c: &Expr, f: &mut dyn FnMut(&Node) -> Option<Expr>| substitute_memo(c, f, memo);
    let r = match e.node() {
        Node::Num(_) | Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => {
            f(e.node()).unwrap_or_else(|| e.clone())
        }
        Node::Unary(op, a) => {
            let na = go(a, f);
            if na.ptr_eq(a) {
                e.clone()
            } else {
                Expr::new(Node::Unary(*op, na))
            }
        }
        Node::Binary(op, a, b) => {
            let na = go(a, f);
            let nb = go(b, f);
            if na.ptr_eq(a) && nb.ptr_eq(b) {
                e.clone()
            } else {
                Expr::new(Node::Binary(*op, na, nb))
            }
        }
        Node::Powi(a, n) => {
            let na = go(a, f);
            if na.ptr_eq(a) {
                e.clone()
            } else {
                Expr::new(Node::Powi(na, *n))
            }
        }
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            let (nl, nr, nt, no) = (go(lhs, f), go(rhs, f), go(then, f), go(otherwise, f));
            if nl.ptr_eq(lhs) && nr.ptr_eq(rhs) && nt.ptr_eq(then) && no.ptr_eq(otherwise) {
                e.clone()
            } else {
                Expr::select(*cmp, nl, nr, nt, no)
            }
        }
    };
    memo.insert(key, r.clone());
    r
}

/// Call `f` once on every distinct node of `e` (shared subtrees visited once),
/// parents before children.
pub fn visit_nodes(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![e.clone()];
    while let Some(x) = stack.pop() {
        if !seen.insert(x.node() as *const Node) {
            continue;
        }
        f(&x);
        for c in x.children().into_iter().rev() {
            stack.push(c.clone());
        }
    }
}

/// Whether `e` reads the variable `v` anywhere.
pub fn depends_on(e: &Expr, v: &Var) -> bool {
    let mut hit = false;
    visit_nodes(e, &mut |x| {
        hit |= match x.node() {
            Node::Num(_) => false,
            Node::Param(n) => matches!(v, Var::Param(m) if m == n),
            Node::Field(n) => matches!(v, Var::Field(m) if m == n),
            Node::Grad(n, a) => matches!(v, Var::Grad(m, b) if m == n && a == b),
            Node::Coord(a) => matches!(v, Var::Coord(b) if a == b),
            Node::Unary(..) | Node::Binary(..) | Node::Powi(..) | Node::Select { .. } => false,
        }
    });
    hit
}
