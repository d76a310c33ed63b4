//! `onsager derive <model>`: every equation the macro derived for a model, as
//! plain text or LaTeX, and with `--stats` the weighted operation counts of each
//! generated kernel (derived → simplified → emitted) and the derivation time
//! the macro recorded.

use std::fmt::Write;

use clap::Args;

use super::{find_model, CliError};
use crate::runtime::registry::ModelEntry;

/// Arguments of `onsager derive`.
#[derive(Args, Debug)]
pub struct DeriveArgs {
    /// Model name (see `onsager models`).
    pub model: String,
    /// Print the equations in LaTeX instead of plain text.
    #[arg(long)]
    pub latex: bool,
    /// Also print per-kernel operation counts and the derivation time.
    #[arg(long)]
    pub stats: bool,
}

/// The derived equations (and statistics).
pub fn run(models: &[ModelEntry], args: &DeriveArgs) -> Result<String, CliError> {
    let entry = find_model(models, Some(&args.model))?;
    let model = (entry.new_2d)();
    let info = model.info();
    let mut out = String::new();
    let w = &mut out;
    writeln!(w, "# {} ({}): {}", entry.name, info.name, info.description).unwrap();
    // Each equation's text and LaTeX already carry its left-hand side.
    for eq in info.equations {
        writeln!(w, "{}", if args.latex { eq.latex } else { eq.text }).unwrap();
    }
    if args.stats {
        let width = info
            .stats
            .iter()
            .map(|s| s.name.len())
            .max()
            .unwrap_or(6)
            .max(6);
        writeln!(w).unwrap();
        writeln!(
            w,
            "{:width$}  {:>8}  {:>10}  {:>8}",
            "kernel", "derived", "simplified", "emitted"
        )
        .unwrap();
        for s in info.stats {
            writeln!(
                w,
                "{:width$}  {:>8}  {:>10}  {:>8}",
                s.name, s.ops_derived, s.ops_simplified, s.ops_emitted
            )
            .unwrap();
        }
        writeln!(
            w,
            "derivation + simplification + emission in the macro: {:.3} s",
            info.derive_seconds
        )
        .unwrap();
    }
    Ok(out)
}
