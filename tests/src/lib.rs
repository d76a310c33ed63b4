//! Shared code of the workspace integration tests (the tests themselves live in
//! `tests/tests/`): hand-written reference models against which the generated
//! kernels are compared.
#![warn(missing_docs)]

pub mod hand;
