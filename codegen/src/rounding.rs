//! Running error analysis: the f64 value of an expression together with a bound on
//! |computed − exact|, the distance between what IEEE arithmetic gives and the real
//! value of the same expression at the same (exact) leaves.
//!
//! The bound is Wilkinson's first-order running error: each operation adds the
//! propagated errors of its operands (through the operation's partial derivatives)
//! and its own rounding, `u |v|` for the correctly rounded `+ − × ÷ √` and
//! `ULP_LIBM · u |v|` (plus an absolute `u` where the result can be near zero:
//! `sin`, `cos`) for library functions, whose errors are a few units in the last
//! place. Two expressions equal over the reals therefore differ in f64 by at most the
//! sum of their bounds: a comparison of a simplified kernel with its derivation that
//! uses this sum is scaled by the values each expression actually combines, not by
//! the largest intermediate of the whole kernel, so a small output is held to its own
//! precision.

use crate::expr::{BinaryOp, Expr, Node, UnaryOp};
use crate::interp::{apply_binary, apply_unary, Env, EvalError};
use std::collections::HashMap;

/// Unit roundoff of f64, 2⁻⁵³.
pub const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;

/// Rounding of a library function (`ln`, `exp`, `tanh`, `sin`, `cos`, `powf`,
/// `atan2`) in units of the unit roundoff: glibc documents at most 1–2 ulp for these
/// in double precision, and 4 leaves room for other libms.
pub const ULP_LIBM: f64 = 4.0;

/// A computed value and a bound on its absolute rounding error; `bound` is infinite
/// where first-order propagation cannot bound the error (a divisor, `ln` or `√`
/// argument whose own error reaches zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounded {
    /// The f64 value, bit-identical to [`crate::interp::eval`].
    pub value: f64,
    /// Bound on |value − exact value of the expression at the same leaves|.
    pub bound: f64,
}

/// The value of `e` in `env` and its running rounding-error bound.
pub fn eval_bounded(e: &Expr, env: &Env) -> Result<Bounded, EvalError> {
    let mut memo = HashMap::new();
    bounded_memo(e, env, &mut memo)
}

/// Memoised on the node's address, as `interp::eval`: the caller holds `e`, so
/// every address in the memo names a live node for the whole evaluation.
fn bounded_memo(
    e: &Expr,
    env: &Env,
    memo: &mut HashMap<*const Node, Bounded>,
) -> Result<Bounded, EvalError> {
    let key = e.node() as *const Node;
    if let Some(&b) = memo.get(&key) {
        return Ok(b);
    }
    let u = UNIT_ROUNDOFF;
    let b = match e.node() {
        // A literal may be the rounded value of a folded constant (1/3, π/2): half an
        // ulp of it.
        Node::Num(v) => Bounded {
            value: *v,
            bound: u * v.abs(),
        },
        // Leaves are the inputs, exact by definition.
        Node::Param(_) | Node::Field(_) | Node::Grad(..) | Node::Coord(_) => Bounded {
            value: crate::interp::eval(e, env)?,
            bound: 0.0,
        },
        Node::Unary(op, a) => {
            let a = bounded_memo(a, env, memo)?;
            unary(*op, a)
        }
        Node::Binary(op, a, b) => {
            let a = bounded_memo(a, env, memo)?;
            let b = bounded_memo(b, env, memo)?;
            binary(*op, a, b)
        }
        Node::Powi(a, n) => {
            let a = bounded_memo(a, env, memo)?;
            powi(a, *n)
        }
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            let l = bounded_memo(lhs, env, memo)?;
            let r = bounded_memo(rhs, env, memo)?;
            let taken = cmp.holds(l.value, r.value);
            let chosen = if taken {
                bounded_memo(then, env, memo)?
            } else {
                bounded_memo(otherwise, env, memo)?
            };
            if (l.value - r.value).abs() > l.bound + r.bound {
                chosen
            } else {
                // The exact comparison may go the other way: the bound covers both.
                let other = if taken {
                    bounded_memo(otherwise, env, memo)?
                } else {
                    bounded_memo(then, env, memo)?
                };
                Bounded {
                    value: chosen.value,
                    bound: chosen.bound.max(other.bound) + (chosen.value - other.value).abs(),
                }
            }
        }
    };
    memo.insert(key, b);
    Ok(b)
}

/// `x` reduced by its error, or 0 where the error reaches it: the smallest
/// magnitude the exact operand can have.
fn floor_magnitude(x: Bounded) -> f64 {
    (x.value.abs() - x.bound).max(0.0)
}

fn unary(op: UnaryOp, a: Bounded) -> Bounded {
    let u = UNIT_ROUNDOFF;
    let value = apply_unary(op, a.value);
    let bound = match op {
        UnaryOp::Neg | UnaryOp::Abs => a.bound,
        // d√a = da / (2√a), at the smallest √ the exact a allows.
        UnaryOp::Sqrt => a.bound / (2.0 * floor_magnitude(a).sqrt()) + u * value.abs(),
        // d ln a = da / a.
        UnaryOp::Ln => a.bound / floor_magnitude(a) + ULP_LIBM * u * value.abs(),
        // e^(a ± ε) = e^a (1 ± (e^ε − 1)).
        UnaryOp::Exp => value.abs() * a.bound.exp_m1() + ULP_LIBM * u * value.abs(),
        // |tanh'| = 1 − tanh² ≤ 1.
        UnaryOp::Tanh => a.bound + ULP_LIBM * u * value.abs(),
        // |sin'|, |cos'| ≤ 1; the libm error is relative to 1 near a zero.
        UnaryOp::Sin | UnaryOp::Cos => a.bound + ULP_LIBM * u * value.abs().max(u),
    };
    Bounded { value, bound }
}

fn binary(op: BinaryOp, a: Bounded, b: Bounded) -> Bounded {
    let u = UNIT_ROUNDOFF;
    let value = apply_binary(op, a.value, b.value);
    let bound = match op {
        BinaryOp::Add | BinaryOp::Sub => a.bound + b.bound + u * value.abs(),
        BinaryOp::Mul => {
            a.value.abs() * b.bound + b.value.abs() * a.bound + a.bound * b.bound + u * value.abs()
        }
        // |a/b − (a+α)/(b+β)| ≤ (|α| + |a/b| |β|) / (|b| − |β|).
        BinaryOp::Div => {
            (a.bound + (a.value / b.value).abs() * b.bound) / floor_magnitude(b) + u * value.abs()
        }
        // ∂(a^b)/∂a = b a^(b−1) = b v / a, ∂(a^b)/∂b = v ln a.
        BinaryOp::Pow => {
            (b.value * value / a.value).abs() * a.bound
                + (value * a.value.ln()).abs() * b.bound
                + ULP_LIBM * u * value.abs()
        }
        // Exact operations: the chosen operand's error.
        BinaryOp::Min | BinaryOp::Max => a.bound.max(b.bound),
        // ∂atan2(y, x) = (x dy − y dx) / (x² + y²).
        BinaryOp::Atan2 => {
            let r2 = a.value * a.value + b.value * b.value;
            (b.value.abs() * a.bound + a.value.abs() * b.bound) / r2
                + ULP_LIBM * u * value.abs().max(u)
        }
    };
    Bounded {
        value,
        bound: if bound.is_nan() { f64::INFINITY } else { bound },
    }
}

/// `powi` is repeated multiplication (at most 2 log₂|n| + 1 roundings; |n| bounds
/// that for the exponents models use) and, for n < 0, one reciprocal.
fn powi(a: Bounded, n: i32) -> Bounded {
    let u = UNIT_ROUNDOFF;
    let value = a.value.powi(n);
    let roundings = f64::from(n.unsigned_abs()) + 1.0;
    let bound = if n == 0 {
        0.0
    } else {
        // |d(aⁿ)/da| = |n| |a|^(n−1), at the least favourable |a| in a ± α.
        let extreme = if n > 0 {
            a.value.abs() + a.bound
        } else {
            floor_magnitude(a)
        };
        f64::from(n.unsigned_abs()) * extreme.powi(n - 1) * a.bound + roundings * u * value.abs()
    };
    Bounded {
        value,
        bound: if bound.is_nan() { f64::INFINITY } else { bound },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Expr;

    fn env() -> Env {
        let mut env = Env::new();
        env.set_field("a", 1.0 / 3.0)
            .set_field("b", 1e-14)
            .set_field("c", 1e8);
        env
    }

    fn field(n: &str) -> Expr {
        Expr::new(Node::Field(n.into()))
    }

    /// (value, bound) of one expression; bound within `rel` of the hand figure.
    fn check(e: Expr, value: f64, bound: f64, rel: f64) {
        let got = eval_bounded(&e, &env()).unwrap();
        assert_eq!(
            got.value.to_bits(),
            crate::interp::eval(&e, &env()).unwrap().to_bits()
        );
        assert!(
            (got.value - value).abs() <= 1e-15 * value.abs(),
            "{got:?} vs {value}"
        );
        assert!(
            (got.bound - bound).abs() <= rel * bound,
            "bound {} vs hand {bound}",
            got.bound
        );
    }

    #[test]
    fn bounds_follow_the_hand_propagation() {
        let u = UNIT_ROUNDOFF;
        let (a, b, c) = (1.0 / 3.0, 1e-14, 1e8);
        // Leaves are exact; one rounding of the result.
        check(field("a") * field("c"), a * c, u * a * c, 1e-12);
        // (a + c) − c: the rounding of a + c at the scale of c survives the
        // cancellation (the computed value is not a).
        let cancel = (field("a") + field("c")) - field("c");
        let s = a + c;
        let d = s - c;
        check(cancel, d, u * s + u * d.abs(), 1e-12);
        // A small product keeps a small bound: the scale is the values it combines.
        check(field("b") * field("a"), b * a, u * b * a, 1e-12);
        // ln(c): only the library's rounding.
        check(
            Expr::new(Node::Unary(UnaryOp::Ln, field("c"))),
            c.ln(),
            ULP_LIBM * u * c.ln(),
            1e-12,
        );
    }

    #[test]
    fn the_bound_covers_a_computed_cancellation() {
        // x = (a + c) − c against the exact a: the f64 error is within the bound.
        let e = (field("a") + field("c")) - field("c");
        let got = eval_bounded(&e, &env()).unwrap();
        assert!((got.value - 1.0 / 3.0).abs() <= got.bound);
        assert!(got.bound < 1e-7);
    }

    #[test]
    fn a_divisor_whose_error_reaches_zero_has_no_bound() {
        // 1 / ((a + c) − c − a): the divisor is a rounding residue.
        let residue = (field("a") + field("c")) - field("c") - field("a");
        let e = Expr::new(Node::Num(1.0)) / residue;
        assert_eq!(eval_bounded(&e, &env()).unwrap().bound, f64::INFINITY);
    }
}
