//! The finite-volume solver on the block forest of [`crate::mesh`]: the model-driven
//! block operators, explicit time integration with automatic Δt, regridding and the
//! driver.

pub mod ghosts;
pub mod integrate;
pub mod operators;
pub mod run;
pub mod simulation;

pub use integrate::Integrator;
pub use run::{run, Progress, RunError, RunSummary};
pub use simulation::{RegridPolicy, Simulation, SolverError, StepOptions, Totals};
