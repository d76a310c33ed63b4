//! onsager's adaptive-mesh runtime.
#![warn(missing_docs)]

pub mod config;
pub mod flow;
pub mod harness;
pub mod interface;
pub mod io;
pub mod mesh;
pub mod model;
pub mod solver;

pub use model::{ForcingForm, Model, ModelInfo, Point};

/// Paths that generated code names; not a stable API.
#[doc(hidden)]
pub mod __private {
    pub use crate::harness;
    pub use crate::model::*;
    pub use serde;
}
