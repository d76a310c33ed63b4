//! onsager: phase-field models from a free energy.
#![warn(missing_docs)]
pub use onsager_codegen as codegen;
pub use onsager_runtime as runtime;
