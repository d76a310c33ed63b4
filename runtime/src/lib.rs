//! onsager's adaptive-mesh runtime, in layers whose imports point one way (checked by
//! `tests/layers.rs`):
//!
//! 1. [`mesh`]: index algebra, blocks, the block forest, ghosts, conservative
//!    transfer, regridding;
//! 2. [`model`]: the [`Model`] trait of the point kernels that generated models
//!    implement, and its dimension-free supertrait [`ModelDescription`];
//! 3. [`solver`]: the finite-volume phase-field [`solver::Simulation`];
//!    [`interface`], the 1D equilibrium tool; and [`harness`], the verification a
//!    generated model runs on itself;
//! 4. `distributed` (feature `mpi`): the forest split over MPI ranks — ghost
//!    exchange, repartition, ordered reductions;
//! 5. [`flow`]: incompressible flow on the forest and a model coupled to it
//!    ([`flow::coupled`]); [`registry`], a model named for the command line (its
//!    constructors per dimension, its harness, its embedded configuration);
//! 6. [`io`]: VTU frames, CSV series, checkpoints;
//! 7. [`analysis`]: diagnostics of a run's frames (the triple junction of three
//!    phases, circle probes, interface angles, the wetting tracker, VTU frames read
//!    back) and the sharp-interface theories they are compared with;
//! 8. [`driver`]: the run configuration, the [`driver::Stepper`] trait and the one
//!    schedule loop behind [`driver::run`].

#![warn(missing_docs)]

pub mod analysis;
#[cfg(feature = "mpi")]
pub mod distributed;
pub mod driver;
pub mod flow;
pub mod harness;
pub mod interface;
pub mod io;
pub mod mesh;
pub mod model;
pub mod registry;
pub mod solver;

pub use model::{ForcingForm, Model, ModelDescription, ModelInfo, Point};

/// Paths that generated code names; not a stable API.
#[doc(hidden)]
pub mod __private {
    pub use crate::harness;
    pub use crate::mesh::Geometry;
    pub use crate::model::*;
    pub use crate::registry::{ModelEntry, Registered};
    pub use serde;
}
