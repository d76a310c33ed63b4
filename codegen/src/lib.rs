//! onsager's symbolic core: from a free-energy density and mobilities to the
//! simplified, common-subexpression-eliminated kernels a finite-volume runtime
//! evaluates, as Rust tokens.
#![warn(missing_docs)]

pub mod expr;
pub mod model;

// Symbolic passes.
pub mod bundle;
pub mod constraint;
pub mod diff;
pub mod forcing;
pub mod interp;
pub mod onsager;
pub mod print;
pub mod rounding;
pub mod sensitivity;
pub mod soundness;
pub mod variational;

// Simplification and code generation.
pub mod cost;
pub mod cse;
pub mod emit;
pub mod negation;
pub mod pipeline;
pub mod polynomial;
pub mod reassociate;
pub mod reciprocal;
pub mod schedule;
pub mod simplify;
pub mod sweep;

// The model! language.
pub mod dsl;
pub use dsl::expand;

pub use expr::{Axis, BinaryOp, Cmp, Expr, Name, Node, UnaryOp, Var};
pub use model::{
    Evolution, FieldDecl, FieldKind, Flow, LinearConstraint, Mobility, ModelSpec, ParamDecl,
};
