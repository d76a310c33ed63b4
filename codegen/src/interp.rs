//! The reference interpreter: the value of an expression at one point of state
//! space (parameters, field values, gradient components, coordinates), the slow
//! twin every emitted kernel is tested against.
//!
//! # f64 semantics
//!
//! Emitted code must reproduce these operations bit for bit:
//!
//! | node | f64 operation |
//! |---|---|
//! | `Num(v)` | the literal `v` |
//! | `Param`, `Field`, `Grad`, `Coord` | the bound value, unchanged |
//! | `Neg` | unary minus `-a` (flips the sign bit; `-0.0` for `0.0`) |
//! | `Sqrt`, `Ln`, `Exp`, `Tanh`, `Abs`, `Sin`, `Cos` | `f64::sqrt`, `f64::ln`, `f64::exp`, `f64::tanh`, `f64::abs`, `f64::sin`, `f64::cos` |
//! | `Add`, `Sub`, `Mul`, `Div` | `a + b`, `a - b`, `a * b`, `a / b` (no fused multiply–add) |
//! | `Pow` | `f64::powf(a, b)` |
//! | `Powi(a, n)` | `f64::powi(a, n)` |
//! | `Min`, `Max` | `f64::min(a, b)`, `f64::max(a, b)` |
//! | `Atan2` | `f64::atan2(a, b)` (the angle of the vector (b, a)) |
//! | `Select` | evaluate `lhs` then `rhs`, test the comparison as written (`<`, `<=`, `>`, `>=`; false when either side is NaN), then evaluate the chosen branch only |
//!
//! Operands are evaluated left to right. A subtree shared through `Rc` is evaluated
//! once per call and its value reused, which gives the same bits as evaluating it
//! again (every operation above is a pure function of its operands).

use std::collections::{BTreeMap, HashMap};
use std::fmt;

use crate::expr::{Axis, BinaryOp, Expr, Name, Node, UnaryOp};
use crate::model::ModelSpec;

/// The values of every leaf an expression may read: parameters, field values,
/// gradient components and coordinates. Ordered maps keep iteration (and so any
/// listing of the environment) deterministic.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Env {
    params: BTreeMap<Name, f64>,
    fields: BTreeMap<Name, f64>,
    grads: BTreeMap<(Name, Axis), f64>,
    coords: BTreeMap<Axis, f64>,
}

impl Env {
    /// An empty environment.
    pub fn new() -> Self {
        Self::default()
    }
    /// An environment holding every parameter of `spec` at its default value.
    pub fn with_param_defaults(spec: &ModelSpec) -> Self {
        let mut env = Self::new();
        for p in &spec.params {
            env.set_param(&p.name, p.default);
        }
        env
    }
    /// Bind a parameter.
    pub fn set_param(&mut self, name: &str, value: f64) -> &mut Self {
        self.params.insert(crate::expr::name(name), value);
        self
    }
    /// Bind a field value (also used for auxiliary quantities such as potentials).
    pub fn set_field(&mut self, name: &str, value: f64) -> &mut Self {
        self.fields.insert(crate::expr::name(name), value);
        self
    }
    /// Bind the gradient component ∂ψ/∂x_axis of a field.
    pub fn set_grad(&mut self, name: &str, axis: Axis, value: f64) -> &mut Self {
        self.grads.insert((crate::expr::name(name), axis), value);
        self
    }
    /// Bind the coordinate x_axis.
    pub fn set_coord(&mut self, axis: Axis, value: f64) -> &mut Self {
        self.coords.insert(axis, value);
        self
    }
    /// The bound value of a parameter.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name).copied()
    }
    /// The bound value of a field.
    pub fn field(&self, name: &str) -> Option<f64> {
        self.fields.get(name).copied()
    }
    /// The bound gradient component of a field.
    pub fn grad(&self, name: &str, axis: Axis) -> Option<f64> {
        self.grads.get(&(crate::expr::name(name), axis)).copied()
    }
    /// The bound coordinate.
    pub fn coord(&self, axis: Axis) -> Option<f64> {
        self.coords.get(&axis).copied()
    }
}

/// Why an expression could not be evaluated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EvalError {
    /// A parameter with no value in the environment.
    UnboundParam(Name),
    /// A field with no value in the environment.
    UnboundField(Name),
    /// A gradient component with no value in the environment.
    UnboundGrad(Name, Axis),
    /// A coordinate with no value in the environment.
    UnboundCoord(Axis),
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EvalError::UnboundParam(n) => write!(f, "parameter `{n}` has no value"),
            EvalError::UnboundField(n) => write!(f, "field `{n}` has no value"),
            EvalError::UnboundGrad(n, a) => {
                write!(f, "gradient component {a} of field `{n}` has no value")
            }
            EvalError::UnboundCoord(a) => write!(f, "coordinate {a} has no value"),
        }
    }
}

impl std::error::Error for EvalError {}

/// The value of `e` in `env`, with the f64 semantics of the module documentation.
pub fn eval(e: &Expr, env: &Env) -> Result<f64, EvalError> {
    let mut memo = HashMap::new();
    eval_memo(e, env, &mut memo)
}

/// Evaluate several expressions in one environment, sharing the values of
/// subtrees they have in common.
pub fn eval_all(es: &[Expr], env: &Env) -> Result<Vec<f64>, EvalError> {
    let mut memo = HashMap::new();
    es.iter().map(|e| eval_memo(e, env, &mut memo)).collect()
}

/// Memoised on the node's address: the caller holds `e`, so every address in the
/// memo names a live node for the whole evaluation.
fn eval_memo(e: &Expr, env: &Env, memo: &mut HashMap<*const Node, f64>) -> Result<f64, EvalError> {
    let key = e.node() as *const Node;
    if let Some(&v) = memo.get(&key) {
        return Ok(v);
    }
    let v = match e.node() {
        Node::Num(v) => *v,
        Node::Param(n) => env
            .params
            .get(n)
            .copied()
            .ok_or_else(|| EvalError::UnboundParam(n.clone()))?,
        Node::Field(n) => env
            .fields
            .get(n)
            .copied()
            .ok_or_else(|| EvalError::UnboundField(n.clone()))?,
        Node::Grad(n, a) => env
            .grads
            .get(&(n.clone(), *a))
            .copied()
            .ok_or_else(|| EvalError::UnboundGrad(n.clone(), *a))?,
        Node::Coord(a) => env
            .coords
            .get(a)
            .copied()
            .ok_or(EvalError::UnboundCoord(*a))?,
        Node::Unary(op, a) => {
            let a = eval_memo(a, env, memo)?;
            apply_unary(*op, a)
        }
        Node::Binary(op, a, b) => {
            let a = eval_memo(a, env, memo)?;
            let b = eval_memo(b, env, memo)?;
            apply_binary(*op, a, b)
        }
        Node::Powi(a, n) => eval_memo(a, env, memo)?.powi(*n),
        Node::Select {
            cmp,
            lhs,
            rhs,
            then,
            otherwise,
        } => {
            let l = eval_memo(lhs, env, memo)?;
            let r = eval_memo(rhs, env, memo)?;
            if cmp.holds(l, r) {
                eval_memo(then, env, memo)?
            } else {
                eval_memo(otherwise, env, memo)?
            }
        }
    };
    memo.insert(key, v);
    Ok(v)
}

/// The f64 operation of a one-argument node.
pub fn apply_unary(op: UnaryOp, a: f64) -> f64 {
    match op {
        UnaryOp::Neg => -a,
        UnaryOp::Sqrt => a.sqrt(),
        UnaryOp::Ln => a.ln(),
        UnaryOp::Exp => a.exp(),
        UnaryOp::Tanh => a.tanh(),
        UnaryOp::Abs => a.abs(),
        UnaryOp::Sin => a.sin(),
        UnaryOp::Cos => a.cos(),
    }
}

/// The f64 operation of a two-argument node.
pub fn apply_binary(op: BinaryOp, a: f64, b: f64) -> f64 {
    match op {
        BinaryOp::Add => a + b,
        BinaryOp::Sub => a - b,
        BinaryOp::Mul => a * b,
        BinaryOp::Div => a / b,
        BinaryOp::Pow => a.powf(b),
        BinaryOp::Min => a.min(b),
        BinaryOp::Max => a.max(b),
        BinaryOp::Atan2 => a.atan2(b),
    }
}
