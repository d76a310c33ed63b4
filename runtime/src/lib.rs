//! onsager's adaptive-mesh runtime, in layers whose imports point one way (checked by
//! `tests/layers.rs`):
//!
//! 1. [`mesh`]: index algebra, blocks, the block forest, ghosts, conservative
//!    transfer, regridding;
//! 2. [`model`]: the [`Model`] trait that generated kernels implement;
//! 3. [`solver`]: the finite-volume phase-field [`solver::Simulation`]; and
//!    [`interface`], the 1D equilibrium tool;
//! 4. [`flow`]: incompressible flow on the forest and a model coupled to it
//!    ([`flow::coupled`]);
//! 5. [`io`]: VTU frames, CSV series, checkpoints;
//! 6. [`driver`]: the run configuration, the [`driver::Stepper`] trait and the one
//!    schedule loop behind [`driver::run`].
#![warn(missing_docs)]

pub mod driver;
pub mod flow;
pub mod interface;
pub mod io;
pub mod mesh;
pub mod model;
pub mod solver;

pub use model::{ForcingForm, Model, ModelInfo, Point};

/// Paths that generated code names; not a stable API.
#[doc(hidden)]
pub mod __private {
    pub use crate::model::*;
    pub use serde;
}
