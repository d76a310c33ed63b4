//! `onsager models`: the built-in models, one a line, with the dimensions they
//! are generated for and their description.

use std::fmt::Write;

use super::CliError;

/// The listing.
pub fn run() -> Result<String, CliError> {
    let entries = onsager_models::builtin();
    let width = entries.iter().map(|e| e.name.len()).max().unwrap_or(0);
    let mut out = String::new();
    for e in entries {
        let mut dims = Vec::new();
        if e.new_1d.is_some() {
            dims.push("1D");
        }
        dims.push("2D");
        if e.new_3d.is_some() {
            dims.push("3D");
        }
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
