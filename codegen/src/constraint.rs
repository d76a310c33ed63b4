//! Elimination of the linearly constrained (dependent) fields: every `ψ_d =
//! c₀ + Σ c_k ψ_k` is replaced by its right-hand side and every `∂_a ψ_d` by the
//! gradient of the constraint `Σ c_k ∂_a ψ_k`, before any differentiation, so that
//! derivatives with respect to the independent fields carry the chain rule
//! through the dependent ones.

use std::collections::BTreeMap;
use std::fmt;

use crate::diff::{smart, substitute};
use crate::expr::{Expr, Name, Node};
use crate::model::{FieldKind, LinearConstraint, ModelSpec};

/// Why the dependents of a model could not be eliminated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConstraintError {
    /// A dependent field defined through another dependent field.
    DependentOnDependent {
        /// The dependent field being defined.
        dependent: Name,
        /// The dependent field its constraint names.
        via: Name,
    },
    /// A constraint naming a field the model does not declare.
    UnknownField {
        /// The dependent field being defined.
        dependent: Name,
        /// The undeclared name.
        field: Name,
    },
}

impl fmt::Display for ConstraintError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConstraintError::DependentOnDependent { dependent, via } => write!(
                f,
                "dependent field `{dependent}` is defined through `{via}`, which is itself dependent"
            ),
            ConstraintError::UnknownField { dependent, field } => write!(
                f,
                "the constraint of `{dependent}` names `{field}`, which is not a declared field"
            ),
        }
    }
}

impl std::error::Error for ConstraintError {}

/// Check every constraint of `spec` and return them by dependent name.
pub fn constraints(spec: &ModelSpec) -> Result<BTreeMap<Name, LinearConstraint>, ConstraintError> {
    let mut out = BTreeMap::new();
    for decl in &spec.fields {
        if let FieldKind::Dependent(c) = &decl.kind {
            for (_, k) in &c.terms {
                match spec.field(k).map(|d| &d.kind) {
                    None => {
                        return Err(ConstraintError::UnknownField {
                            dependent: decl.name.clone(),
                            field: k.clone(),
                        })
                    }
                    Some(FieldKind::Dependent(_)) => {
                        return Err(ConstraintError::DependentOnDependent {
                            dependent: decl.name.clone(),
                            via: k.clone(),
                        })
                    }
                    Some(FieldKind::Phase) | Some(FieldKind::Species) => {}
                }
            }
            out.insert(decl.name.clone(), c.clone());
        }
    }
    Ok(out)
}

/// `c₀ + Σ c_k leaf(k)`, written with subtraction for negative unit coefficients
/// (so `1 − phi_L − phi_S` reads as the constraint does).
fn linear_combination(constant: f64, terms: &[(f64, Name)], leaf: &dyn Fn(&Name) -> Expr) -> Expr {
    let mut acc = Expr::num(constant);
    for (c, k) in terms {
        let x = leaf(k);
        acc = if *c == -1.0 {
            smart::sub(acc, x)
        } else if *c < 0.0 {
            smart::sub(acc, smart::mul(Expr::num(-c), x))
        } else {
            smart::add(acc, smart::mul(Expr::num(*c), x))
        };
    }
    acc
}

/// `e` with `Field(dep)` replaced by `constant + Σ c_k Field(k)` and `Grad(dep, a)`
/// by `Σ c_k Grad(k, a)` for every dependent field of `spec`.
pub fn eliminate_dependents(e: &Expr, spec: &ModelSpec) -> Result<Expr, ConstraintError> {
    let cs = constraints(spec)?;
    let mut values: BTreeMap<Name, Expr> = BTreeMap::new();
    for (dep, c) in &cs {
        values.insert(
            dep.clone(),
            linear_combination(c.constant, &c.terms, &|k| Expr::new(Node::Field(k.clone()))),
        );
    }
    let mut grads: BTreeMap<(Name, usize), Expr> = BTreeMap::new();
    Ok(substitute(e, &mut |node| match node {
        Node::Field(n) => values.get(n).cloned(),
        Node::Grad(n, a) => {
            let c = cs.get(n)?;
            Some(
                grads
                    .entry((n.clone(), *a))
                    .or_insert_with(|| {
                        linear_combination(0.0, &c.terms, &|k| Expr::new(Node::Grad(k.clone(), *a)))
                    })
                    .clone(),
            )
        }
        Node::Num(_) | Node::Param(_) | Node::Coord(_) => None,
        Node::Unary(..) | Node::Binary(..) | Node::Powi(..) | Node::Select { .. } => None,
    }))
}
