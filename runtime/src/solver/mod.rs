//! The finite-volume solver: the compiled cell graph of a leaf set, the model-driven
//! operators, explicit time integration with automatic Δt, regridding and the driver.

pub mod adapt;
pub mod cells;
pub mod forest;
pub mod integrate;
pub mod operators;
pub mod run;
pub mod simulation;

pub use cells::{BoundaryKind, CellKey, CellMesh, Domain, Geometry, MeshError};
pub use integrate::Integrator;
pub use run::{run, Progress, RunError, RunSummary};
pub use simulation::{Simulation, SolverError, StepOptions, Totals};
