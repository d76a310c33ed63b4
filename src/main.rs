//! The `onsager` command line over the built-in models: list them, print what was
//! derived for one, evaluate its pointwise kernels at a state, compute its
//! interface equilibria, run it on the adaptive mesh, verify the solvers against
//! analytic solutions. A downstream crate gets the same binary for its own models
//! with `onsager::cli::main_with`.

use std::process::ExitCode;

fn main() -> ExitCode {
    onsager::cli::main_with(&onsager::cli::builtin_models())
}
