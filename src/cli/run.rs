//! `onsager run [<model>] [--config FILE.toml] [--out DIR] [--stats]`: a model on the
//! adaptive mesh from a run configuration, coupled to incompressible flow when the
//! configuration has a `[flow]` section, with a progress bar; without a
//! configuration the embedded default of the model (the reference drop spreading on
//! and dissolving a substrate, with flow, for `dissolutive-wetting`). `--stats`
//! prints the wall time per step and its split, the multigrid iterations by finest
//! level and the wall time projected to t/t_c = 100.

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use onsager_runtime::driver::{Progress, RunConfig, RunStats, Shape};
use onsager_runtime::interface::{interfaces_report, InterfaceOptions};
use std::fmt::Write;

use super::{cli_error, find_model, CliError};
use crate::runtime::registry::ModelEntry;

pub use super::DISSOLUTIVE_WETTING_DEFAULT;

/// Arguments of `onsager run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Model name (see `onsager models`); default: the registry's first
    /// (`dissolutive-wetting` for the built-in one).
    pub model: Option<String>,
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
    /// At the end, print the wall time per step and its split by phase, the mean
    /// multigrid iterations per solve by finest level, and the wall time projected to
    /// t/t_c = 100.
    #[arg(long)]
    pub stats: bool,
}

/// Run the model and report what was written.
pub fn run(models: &[ModelEntry], args: &RunArgs) -> Result<String, CliError> {
    let entry = find_model(models, args.model.as_deref())?;
    if args.print_default_config {
        return entry
            .default_config
            .map(str::to_string)
            .ok_or_else(|| cli_error!("model `{}` has no embedded configuration", entry.name));
    }
    let text = match &args.config {
        Some(path) => std::fs::read_to_string(path)
            .map_err(|e| cli_error!("cannot read {}: {e}", path.display()))?,
        None => entry
            .default_config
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
    let bar = progress_bar(args.quiet);
    // The dimension picks the model's form, the configuration (a `[flow]` section or
    // not) the stepper: `onsager::run_entry`, as for any model.
    let summary = crate::run::run_entry(
        entry,
        &config,
        &args.out,
        args.resume.as_deref(),
        reporter(&bar, config.time.t_end),
    )
    .map_err(|e| cli_error!("{e}"));
    bar.finish_and_clear();
    let summary = summary?;
    let mut out = format!(
        "reached t = {:.6e} s after {} steps\nwrote {} VTK frames, {} and {}\n",
        summary.time,
        summary.steps,
        summary.vtk_files.len(),
        summary.csv.display(),
        summary.checkpoint.display()
    );
    if args.stats {
        out.push_str(&stats_report(
            &summary.stats,
            capillary_time(entry, &config),
            summary.time,
        ));
    }
    Ok(out)
}

/// `t_c = μ_L R0 / σ_LV` of the reference model's configured run, with `σ_LV` from
/// the 1D equilibrium profile (`onsager interfaces`) and `R0` the radius of the last
/// sphere of the initial conditions (the drop); why not, if it cannot be computed.
pub fn capillary_time(entry: &ModelEntry, config: &RunConfig) -> Result<(f64, f64, f64), String> {
    let new_1d = entry.new_1d.ok_or_else(|| {
        format!(
            "model `{}` has no 1D form for the interface tool",
            entry.name
        )
    })?;
    let radius = config
        .initial
        .shapes
        .iter()
        .rev()
        .find_map(|s| match s {
            Shape::Sphere { radius, .. } => Some(*radius),
            Shape::Background { .. } | Shape::Noise { .. } | Shape::HalfSpace { .. } => None,
        })
        .ok_or("the initial conditions have no sphere (the drop of radius R0)")?;
    let mut model = new_1d();
    config
        .apply_params::<1, _>(&mut *model)
        .map_err(|e| e.0.join("; "))?;
    let options = InterfaceOptions {
        drop_radius: radius,
        params: super::interfaces::parameter_map(entry, &[]).map_err(|e| e.0)?,
        ..InterfaceOptions::default()
    };
    let report = interfaces_report(model.as_ref(), &options).map_err(|e| e.to_string())?;
    let t_c = report
        .t_c
        .ok_or("the interface tool found no liquid–vapor tension σ_LV")?;
    let sigma = report
        .sigma
        .get("LV")
        .copied()
        .ok_or("the interface tool found no liquid–vapor tension σ_LV")?;
    Ok((t_c, radius, sigma))
}

/// The `--stats` report of a run that reached `time`.
pub fn stats_report(
    stats: &RunStats,
    capillary: Result<(f64, f64, f64), String>,
    time: f64,
) -> String {
    let mut w = String::new();
    let steps = stats.steps.max(1) as f64;
    let _ = writeln!(
        w,
        "stats: {} steps in {:.3} s of wall time, {:.4} s per step; simulated {:.4e} s \
         (mean Δt {:.4e} s)",
        stats.steps,
        stats.wall,
        stats.wall / steps,
        stats.simulated,
        stats.simulated / steps
    );
    let _ = writeln!(w, "  split per step (s, % of the loop):");
    let total = stats.wall.max(f64::MIN_POSITIVE);
    for (name, s) in stats.seconds.named() {
        let _ = writeln!(
            w,
            "    {name:<15} {:>10.5} {:>6.1} %",
            s / steps,
            100.0 * s / total
        );
    }
    let rest = stats.wall - stats.seconds.total();
    let _ = writeln!(
        w,
        "    {:<15} {:>10.5} {:>6.1} %",
        "other",
        rest / steps,
        100.0 * rest / total
    );
    if !stats.solves.is_empty() {
        let _ = writeln!(
            w,
            "  mean multigrid-preconditioned Krylov iterations per solve, by finest level present:"
        );
        for (level, s) in &stats.solves {
            let n = s.steps.max(1) as f64;
            let _ = writeln!(
                w,
                "    level {level}: {} steps, viscous {:.2}, pressure {:.2}",
                s.steps,
                s.viscous_iterations as f64 / n,
                s.pressure_iterations as f64 / n
            );
        }
    }
    if !stats.binding.is_empty() {
        let limits: Vec<String> = stats
            .binding
            .iter()
            .map(|(name, n)| format!("{name} {n}"))
            .collect();
        let _ = writeln!(
            w,
            "  binding time-step limit (steps): {}",
            limits.join(", ")
        );
    }
    match capillary {
        Ok((t_c, r0, sigma)) => {
            let _ = writeln!(
                w,
                "  t_c = μ_L R0/σ_LV = {t_c:.4e} s (R0 = {r0:e} m, σ_LV = {sigma:.6} J/m² from \
                 the 1D profile); reached t/t_c = {:.4}",
                time / t_c
            );
            if stats.simulated > 0.0 {
                let remaining = 100.0 * t_c;
                let wall = stats.wall / stats.simulated * remaining;
                let _ = writeln!(
                    w,
                    "  projected to t/t_c = 100 from t = 0 at this run's wall time per simulated \
                     second: {:.4e} s of wall time ({:.1} min), {:.0} steps at the mean Δt",
                    wall,
                    wall / 60.0,
                    remaining / (stats.simulated / steps)
                );
            }
        }
        Err(why) => {
            let _ = writeln!(w, "  no t_c, so no projection to t/t_c = 100: {why}");
        }
    }
    w
}

/// The progress callback: the bar counts in parts per million of `t_end` so the ETA
/// follows simulated time.
fn reporter(bar: &ProgressBar, t_end: f64) -> impl FnMut(&Progress) + '_ {
    move |p: &Progress| {
        bar.set_position((p.time / t_end * 1e6).round() as u64);
        let limit = p.binding.map(|b| format!(" ({b})")).unwrap_or_default();
        bar.set_message(format!(
            "t = {:.3e} s, step {}, Δt = {:.2e} s{limit}, {} cells",
            p.time, p.step, p.dt, p.cells
        ));
    }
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
