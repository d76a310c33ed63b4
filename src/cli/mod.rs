//! The subcommands of the `onsager` binary. Each one returns its whole output as
//! a string (printed only on success, so an error never leaves half an output)
//! or a [`CliError`].

pub mod analyze;
pub mod check;
pub mod derive;
pub mod eval;
pub mod interfaces;
pub mod models;
pub mod run;
pub mod theory;
pub mod verdict;
pub mod verify;

use onsager_models::ModelEntry;

/// A command-line error, printed as `error: …` with a non-zero exit.
#[derive(Debug, Clone, PartialEq)]
pub struct CliError(pub String);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CliError {}

/// Build a [`CliError`] from a format string.
macro_rules! cli_error {
    ($($arg:tt)*) => { $crate::cli::CliError(format!($($arg)*)) };
}
pub(crate) use cli_error;

/// The built-in model of a name, or an error listing the known ones.
pub fn find_model(name: &str) -> Result<&'static ModelEntry, CliError> {
    onsager_models::find(name).ok_or_else(|| {
        let known: Vec<&str> = onsager_models::builtin().iter().map(|e| e.name).collect();
        cli_error!(
            "unknown model `{name}`; the built-in models are: {}",
            if known.is_empty() {
                "(none)".to_string()
            } else {
                known.join(", ")
            }
        )
    })
}
