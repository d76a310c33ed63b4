//! The finite-volume solver on the block forest of [`crate::mesh`]: the model-driven
//! block operators, explicit time integration with automatic Δt and regridding
//! ([`Simulation`]). A whole configured run is the [`crate::driver`]'s.

pub mod bandwidth;
pub mod integrate;
pub mod operators;
pub mod simulation;

pub use integrate::Integrator;
pub use simulation::{RegridPolicy, Simulation, SolverError, StepOptions, Totals};
