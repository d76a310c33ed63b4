//! The `model!` macro.
#![warn(missing_docs)]
