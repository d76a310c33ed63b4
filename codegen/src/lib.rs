//! onsager's symbolic core: from a free-energy density and mobilities to the
//! simplified, common-subexpression-eliminated kernels a finite-volume runtime
//! evaluates, as Rust tokens.
#![warn(missing_docs)]

pub mod expr;
pub mod model;

pub use expr::{Axis, BinaryOp, Cmp, Expr, Name, Node, UnaryOp, Var};
pub use model::{Evolution, FieldDecl, FieldKind, Flow, LinearConstraint, Mobility, ModelSpec, ParamDecl};
