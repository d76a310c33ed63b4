//! `onsager models`: the registry's models, one a line, with the dimensions they
//! are generated for and their description.

use std::fmt::Write;

use super::CliError;
use crate::runtime::registry::ModelEntry;

/// The listing.
pub fn run(entries: &[ModelEntry]) -> Result<String, CliError> {
    let width = entries.iter().map(|e| e.name.len()).max().unwrap_or(0);
    let mut out = String::new();
    for e in entries {
        let dims: Vec<String> = e.dimensions().iter().map(|d| format!("{d}D")).collect();
        writeln!(
            out,
            "{:width$}  {:8}  {}",
            e.name,
            dims.join(","),
            e.description()
        )
        .expect("writing to a String");
    }
    Ok(out)
}
