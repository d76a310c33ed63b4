//! Univariate polynomials with integer coefficients: recognising an expression
//! built from one leaf x and integer literals by +, −, ·, negation and powers as
//! p(x) = Σ c_k x^k, and writing it in the factored Horner form
//! p(x) = c · x^a · (1 − x)^b · q(x), with q(x) = q₀ + x(q₁ + x(q₂ + …)), q(0) ≠ 0,
//! q(1) ≠ 0 and the integer content c pulled out (`x^a (1 − x)^a` as `(x(1 − x))^a`).
//!
//! The coefficients are exact (integers below 2⁵³, computed in `i128`); the
//! factored form equals the input in real arithmetic and differs from it in f64
//! by rounding only, as factoring does. E.g. the derivative of the interpolation
//! P(p) = p³(10 − 15p + 6p²) as differentiated,
//! 3p²(10 − 15p + 6p²) + p³(−15 + 6 · 2p), is 30 (p(1 − p))².

use std::collections::HashMap;

use crate::expr::{BinaryOp, Expr, Node, UnaryOp, Var};

/// Highest degree recognised: beyond it Horner's form stops being a small term and
/// the coefficients of derived polynomials grow fast.
pub const MAX_DEGREE: usize = 16;

/// Largest coefficient magnitude kept: every integer up to 2⁵³ is an exact f64.
const MAX_COEFFICIENT: i128 = 1 << 53;

/// p(x) = Σ coefficients[k] x^k, in the leaf `x` (`None` for a constant).
#[derive(Clone, Debug, PartialEq)]
pub struct Polynomial {
    /// The variable, or `None` if the polynomial is a constant.
    pub x: Option<Var>,
    /// Coefficients from degree 0 up, without trailing zeros (empty for 0).
    pub coefficients: Vec<i128>,
}

fn trimmed(mut c: Vec<i128>) -> Vec<i128> {
    while c.last() == Some(&0) {
        c.pop();
    }
    c
}

impl Polynomial {
    fn constant(c: i128) -> Self {
        Polynomial {
            x: None,
            coefficients: trimmed(vec![c]),
        }
    }

    fn within_bounds(self) -> Option<Self> {
        (self.coefficients.len() <= MAX_DEGREE + 1
            && self.coefficients.iter().all(|c| c.abs() <= MAX_COEFFICIENT))
        .then_some(self)
    }

    /// The common variable of two polynomials, if they have at most one between them.
    fn common(a: &Polynomial, b: &Polynomial) -> Option<Option<Var>> {
        match (&a.x, &b.x) {
            (Some(u), Some(v)) => (u == v).then(|| Some(u.clone())),
            (Some(u), None) | (None, Some(u)) => Some(Some(u.clone())),
            (None, None) => Some(None),
        }
    }

    fn add(a: &Polynomial, b: &Polynomial, sign: i128) -> Option<Polynomial> {
        let x = Polynomial::common(a, b)?;
        let n = a.coefficients.len().max(b.coefficients.len());
        let c = (0..n)
            .map(|k| {
                a.coefficients.get(k).copied().unwrap_or(0)
                    + sign * b.coefficients.get(k).copied().unwrap_or(0)
            })
            .collect();
        Polynomial {
            x,
            coefficients: trimmed(c),
        }
        .within_bounds()
    }

    fn mul(a: &Polynomial, b: &Polynomial) -> Option<Polynomial> {
        let x = Polynomial::common(a, b)?;
        if a.coefficients.is_empty() || b.coefficients.is_empty() {
            return Some(Polynomial::constant(0));
        }
        if a.coefficients.len() + b.coefficients.len() - 1 > MAX_DEGREE + 1 {
            return None;
        }
        let mut c = vec![0i128; a.coefficients.len() + b.coefficients.len() - 1];
        for (i, p) in a.coefficients.iter().enumerate() {
            for (j, q) in b.coefficients.iter().enumerate() {
                c[i + j] = c[i + j].checked_add(p.checked_mul(*q)?)?;
            }
        }
        Polynomial {
            x,
            coefficients: trimmed(c),
        }
        .within_bounds()
    }

    /// The degree (0 for constants, including 0).
    pub fn degree(&self) -> usize {
        self.coefficients.len().saturating_sub(1)
    }
}

/// Memo of [`polynomial`] by node identity.
pub type PolynomialMemo = HashMap<usize, Option<Polynomial>>;

/// `e` as a polynomial in one leaf with integer coefficients, if it is one.
pub fn polynomial(e: &Expr, memo: &mut PolynomialMemo) -> Option<Polynomial> {
    let key = crate::cost::addr(e);
    if let Some(p) = memo.get(&key) {
        return p.clone();
    }
    let p = match e.node() {
        Node::Num(v) => (v.fract() == 0.0 && v.abs() <= MAX_COEFFICIENT as f64)
            .then(|| Polynomial::constant(*v as i128)),
        Node::Param(_) | Node::Grad(..) | Node::Coord(_) => None,
        Node::Field(n) => Some(Polynomial {
            x: Some(Var::Field(n.clone())),
            coefficients: vec![0, 1],
        }),
        Node::Unary(UnaryOp::Neg, a) => polynomial(a, memo).map(|a| Polynomial {
            x: a.x,
            coefficients: a.coefficients.iter().map(|c| -c).collect(),
        }),
        Node::Unary(
            UnaryOp::Sqrt
            | UnaryOp::Ln
            | UnaryOp::Exp
            | UnaryOp::Tanh
            | UnaryOp::Abs
            | UnaryOp::Sin
            | UnaryOp::Cos,
            _,
        ) => None,
        Node::Binary(op, a, b) => match op {
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul => {
                match (polynomial(a, memo), polynomial(b, memo)) {
                    (Some(a), Some(b)) => match op {
                        BinaryOp::Add => Polynomial::add(&a, &b, 1),
                        BinaryOp::Sub => Polynomial::add(&a, &b, -1),
                        BinaryOp::Mul => Polynomial::mul(&a, &b),
                        BinaryOp::Div
                        | BinaryOp::Pow
                        | BinaryOp::Min
                        | BinaryOp::Max
                        | BinaryOp::Atan2 => unreachable!("matched above"),
                    },
                    _ => None,
                }
            }
            BinaryOp::Div | BinaryOp::Pow | BinaryOp::Min | BinaryOp::Max | BinaryOp::Atan2 => None,
        },
        Node::Powi(a, n) => match (polynomial(a, memo), usize::try_from(*n)) {
            (Some(a), Ok(n)) if a.degree() * n <= MAX_DEGREE => {
                let mut acc = Some(Polynomial::constant(1));
                for _ in 0..n {
                    acc = acc.and_then(|p| Polynomial::mul(&p, &a));
                }
                acc.map(|p| Polynomial {
                    x: a.x.clone(),
                    ..p
                })
            }
            _ => None,
        },
        Node::Select { .. } => None,
    };
    memo.insert(key, p.clone());
    p
}

fn gcd(mut a: i128, mut b: i128) -> i128 {
    (a, b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// q(x) / (1 − x) for q(1) = 0: synthetic division by (x − 1), negated.
fn divide_by_one_minus_x(q: &[i128]) -> Vec<i128> {
    // q = (x − 1) s: s_{n−1} = q_n, s_{k−1} = q_k + s_k.
    let n = q.len() - 1;
    let mut s = vec![0i128; n];
    let mut carry = 0i128;
    for k in (1..=n).rev() {
        carry += q[k];
        s[k - 1] = carry;
    }
    s.iter().map(|c| -c).collect()
}

/// `Σ q_k x^k` by Horner's rule, q of degree ≥ 1.
fn horner(q: &[i128], x: &Expr) -> Expr {
    let num = |c: i128| Expr::num(c as f64);
    let n = q.len() - 1;
    // Innermost: q_{n−1} + q_n x.
    let mut acc = if q[n] == 1 {
        x.clone()
    } else if q[n] == -1 {
        -x.clone()
    } else {
        num(q[n]) * x.clone()
    };
    for k in (0..n).rev() {
        if k < n - 1 {
            acc = x.clone() * acc;
        }
        acc = if q[k] == 0 { acc } else { num(q[k]) + acc };
    }
    acc
}

/// The factored Horner form of a polynomial of degree ≥ 2 in a variable, or `None`
/// for lower degrees (nothing to gain) and constants.
pub fn factored(p: &Polynomial) -> Option<Expr> {
    let x = p.x.as_ref()?.expr();
    if p.degree() < 2 {
        return None;
    }
    let mut q: Vec<i128> = p.coefficients.clone();
    // x^a: the leading zero coefficients.
    let a = q.iter().take_while(|c| **c == 0).count();
    q.drain(..a);
    // (1 − x)^b: q(1) = Σ q_k = 0.
    let mut b = 0;
    while q.len() > 1 && q.iter().sum::<i128>() == 0 {
        q = divide_by_one_minus_x(&q);
        b += 1;
    }
    // Content, signed so that q's constant term is positive.
    let g = q.iter().fold(0, |g, c| gcd(g, *c));
    let content = if q[0] < 0 { -g } else { g };
    let q: Vec<i128> = q.iter().map(|c| c / content).collect();

    let one_minus_x = || 1.0 - x.clone();
    let power = |e: Expr, n: usize| if n == 1 { e } else { e.powi(n as i32) };
    let monomials: Option<Expr> = match (a, b) {
        (0, 0) => None,
        (a, 0) => Some(power(x.clone(), a)),
        (0, b) => Some(power(one_minus_x(), b)),
        (a, b) if a == b => Some(power(x.clone() * one_minus_x(), a)),
        (a, b) => Some(power(x.clone(), a) * power(one_minus_x(), b)),
    };
    let body = match (monomials, q.len()) {
        (Some(m), 1) => m,
        (Some(m), _) => m * horner(&q, &x),
        (None, _) => horner(&q, &x),
    };
    Some(match content {
        1 => body,
        -1 => -body,
        c => Expr::num(c as f64) * body,
    })
}
