//! `onsager run [<model>] [--config FILE.toml] [--out DIR]`: a model on the
//! adaptive mesh from a run configuration, with a progress bar; without a
//! configuration the embedded default of the model (the reference drop on a
//! dissolving substrate for `dissolutive-wetting`).

use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use onsager_runtime::config::RunConfig;
use onsager_runtime::solver::{self, Progress};
use onsager_runtime::Model;

use super::{cli_error, find_model, CliError};

/// The embedded default run of the reference model (spec §6, without flow).
pub const DISSOLUTIVE_WETTING_DEFAULT: &str = include_str!("dissolutive_wetting_drop.toml");

/// Arguments of `onsager run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Built-in model name (see `onsager models`).
    #[arg(default_value = "dissolutive-wetting")]
    pub model: String,
    /// Run configuration (TOML); default: the model's embedded configuration.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory (VTK frames, CSV series, checkpoint).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Continue from a checkpoint written by an earlier run of the same configuration.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Print the embedded default configuration and exit.
    #[arg(long)]
    pub print_default_config: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The embedded default configuration of a model, if it has one.
pub fn default_config(model: &str) -> Option<&'static str> {
    match model {
        "dissolutive-wetting" => Some(DISSOLUTIVE_WETTING_DEFAULT),
        _ => None,
    }
}

/// Run the model and report what was written.
pub fn run(args: &RunArgs) -> Result<String, CliError> {
    let entry = find_model(&args.model)?;
    if args.print_default_config {
        return default_config(entry.name)
            .map(str::to_string)
            .ok_or_else(|| cli_error!("model `{}` has no embedded configuration", entry.name));
    }
    let text = match &args.config {
        Some(path) => std::fs::read_to_string(path)
            .map_err(|e| cli_error!("cannot read {}: {e}", path.display()))?,
        None => default_config(entry.name)
            .ok_or_else(|| {
                cli_error!(
                    "model `{}` has no embedded configuration; give one with --config FILE.toml",
                    entry.name
                )
            })?
            .to_string(),
    };
    let source = args
        .config
        .as_deref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "the embedded default configuration".to_string());
    let config = RunConfig::from_toml_str(&text).map_err(|e| cli_error!("{source}: {e}"))?;
    let dim = config.domain.hi.len();
    let resume = args.resume.as_deref();
    let bar = progress_bar(args.quiet);
    let summary = match dim {
        1 => {
            let new = entry
                .new_1d
                .ok_or_else(|| cli_error!("model `{}` has no 1D form", entry.name))?;
            drive(new(), &config, &args.out, resume, &bar)
        }
        2 => drive((entry.new_2d)(), &config, &args.out, resume, &bar),
        3 => {
            let new = entry
                .new_3d
                .ok_or_else(|| cli_error!("model `{}` has no 3D form", entry.name))?;
            drive(new(), &config, &args.out, resume, &bar)
        }
        n => Err(cli_error!(
            "{source}: domain.hi has {n} entries; a run is 1D, 2D or 3D"
        )),
    };
    bar.finish_and_clear();
    let summary = summary?;
    Ok(format!(
        "reached t = {:.6e} s after {} steps\nwrote {} VTK frames, {} and {}\n",
        summary.time,
        summary.steps,
        summary.vtk_files.len(),
        summary.csv.display(),
        summary.checkpoint.display()
    ))
}

fn drive<const D: usize>(
    model: Box<dyn Model<D>>,
    config: &RunConfig,
    out: &Path,
    resume: Option<&Path>,
    bar: &ProgressBar,
) -> Result<solver::RunSummary, CliError> {
    let t_end = config.time.t_end;
    solver::run(model, config, out, resume, |p: &Progress| {
        // The bar counts in parts per million of t_end so the ETA follows simulated time.
        bar.set_position((p.time / t_end * 1e6).round() as u64);
        bar.set_message(format!(
            "t = {:.3e} s, step {}, Δt = {:.2e} s, {} cells",
            p.time, p.step, p.dt, p.cells
        ));
    })
    .map_err(|e| cli_error!("{e}"))
}

fn progress_bar(quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1_000_000);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {percent:>3}% ETA {eta} {msg}")
            .expect("static progress template"),
    );
    bar
}
