//! `onsager run [<model>] [--config FILE.toml] [--out DIR] [--stats]`: a model on the
//! adaptive mesh from a run configuration, coupled to incompressible flow when the
//! configuration has a `[flow]` section, with a progress bar; without a
//! configuration the embedded default of the model (the reference drop spreading on
//! and dissolving a substrate, with flow, for `dissolutive-wetting`). `--stats`
//! prints the wall time per step and its split, the multigrid iterations by finest
//! level and the wall time projected to t/t_c = 100.
//!
//! On a terminal the progress is a bar; otherwise (a log file, a batch job) one line
//! on stderr every [`PROGRESS_PERCENT`] % of the simulated time or
//! [`PROGRESS_SECONDS`] s of wall time, with the ETA. SIGINT or SIGTERM (Ctrl-C)
//! finishes the step under way, writes the checkpoint, closes the series and exits
//! non-zero naming the checkpoint to resume from; a second signal exits at once.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use onsager_runtime::driver::{Progress, RunConfig, RunError, RunStats, RunSummary, Shape};
use onsager_runtime::interface::{interfaces_report, InterfaceOptions, InterfaceReport};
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

/// What `onsager run` was asked to do: print the embedded configuration, or run
/// the entry's model as the configuration says.
enum Request<'a> {
    Print(String),
    Run(&'a ModelEntry, Box<RunConfig>),
}

/// The model and its configuration (read, parsed), or the text to print.
fn request<'a>(models: &'a [ModelEntry], args: &RunArgs) -> Result<Request<'a>, CliError> {
    let entry = find_model(models, args.model.as_deref())?;
    if args.print_default_config {
        return entry
            .default_config
            .map(|c| Request::Print(c.to_string()))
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
    Ok(Request::Run(entry, Box::new(config)))
}

/// Run the model and report what was written. Built with the feature `mpi` and
/// started by `mpirun -n N` (N > 1), the run is split over the ranks
/// ([`run_on_ranks`]).
pub fn run(models: &[ModelEntry], args: &RunArgs) -> Result<String, CliError> {
    #[cfg(feature = "mpi")]
    {
        let universe = mpi::initialize();
        let world = mpi::topology::SimpleCommunicator::world();
        if mpi::traits::Communicator::size(&world) > 1 {
            return run_on_ranks(&world, universe, models, args);
        }
    }
    match request(models, args)? {
        Request::Print(text) => Ok(text),
        Request::Run(entry, config) => run_serial(entry, &config, args),
    }
}

/// `onsager run` on every rank of `world` (N > 1): rank 0 writes the files, shows
/// the progress and prints the report or the error; the other ranks print nothing
/// but an error of their own. Every rank fails or none, and `universe` (MPI, if
/// initialised here) is finalised before any rank returns or exits.
#[cfg(feature = "mpi")]
fn run_on_ranks(
    world: &mpi::topology::SimpleCommunicator,
    universe: Option<mpi::environment::Universe>,
    models: &[ModelEntry],
    args: &RunArgs,
) -> Result<String, CliError> {
    use mpi::traits::{Communicator, CommunicatorCollectives, Root};
    use onsager_runtime::driver::distributed::{on_every_rank, WRITER};
    let writer = world.rank() as usize == WRITER;
    // Each rank reads the configuration; one rank's failure stops them all.
    let asked = on_every_rank(world, request(models, args).map_err(|e| RunError::Io(e.0)))
        .map_err(|e| cli_error!("{e}"));
    let result = asked.and_then(|r| match r {
        Request::Print(text) => Ok(text),
        Request::Run(entry, config) => run_split(world, entry, &config, args),
    });
    // The writer prints its error (the run's errors are collective: the same on
    // every rank), a rank that failed where the writer did not prints its own, all
    // before any rank exits, as mpirun ends the job at the first non-zero exit.
    let mut writer_failed = u8::from(result.is_err());
    world
        .process_at_rank(WRITER as i32)
        .broadcast_into(&mut writer_failed);
    match (&result, writer) {
        (Err(e), true) => eprintln!("error: {e}"),
        (Err(e), false) if writer_failed == 0 => eprintln!("error: rank {}: {e}", world.rank()),
        _ => {}
    }
    world.barrier();
    drop(universe);
    match (result, writer) {
        (Err(_), _) => std::process::exit(1),
        (Ok(text), true) => Ok(text),
        (Ok(_), false) => Ok(String::new()),
    }
}

/// The run on this process alone.
fn run_serial(entry: &ModelEntry, config: &RunConfig, args: &RunArgs) -> Result<String, CliError> {
    // The dimension picks the model's form, the configuration (a `[flow]` section or
    // not) the stepper: `onsager::run_entry`, as for any model.
    run_reporting(entry, config, args, true, |report| {
        crate::run::run_entry_stoppable(
            entry,
            config,
            &args.out,
            args.resume.as_deref(),
            report,
            Some(&STOP),
        )
    })
}

/// `run`, stopped by SIGINT/SIGTERM, with its progress (a bar on a terminal, lines
/// otherwise, unless `--quiet`) and its report on the `writer` process (every
/// serial run; rank 0 of a split one).
fn run_reporting(
    entry: &ModelEntry,
    config: &RunConfig,
    args: &RunArgs,
    writer: bool,
    run: impl FnOnce(&mut dyn FnMut(&Progress)) -> Result<RunSummary, RunError>,
) -> Result<String, CliError> {
    install_stop_handler();
    let lines = writer && !args.quiet && !std::io::stderr().is_terminal();
    let bar = progress_bar(!writer || args.quiet || lines);
    let t_end = config.time.t_end;
    let mut log = LineProgress::new(lines);
    let mut report = |p: &Progress| {
        reporter(&bar, t_end)(p);
        log.report(p);
    };
    let summary = run(&mut report).map_err(|e| cli_error!("{e}"));
    bar.finish_and_clear();
    let summary = summary?;
    if !writer {
        return Ok(String::new());
    }
    summary_report(entry, config, args, &summary)
}

/// What `onsager run` prints at the end of a run.
fn summary_report(
    entry: &ModelEntry,
    config: &RunConfig,
    args: &RunArgs,
    summary: &RunSummary,
) -> Result<String, CliError> {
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
            capillary_time(entry, config),
            summary.time,
        ));
    }
    Ok(out)
}

/// The run split over the ranks of `world` (`mpirun -n N onsager run …`, N > 1),
/// a collective: rank 0 writes the files and shows the progress.
#[cfg(feature = "mpi")]
fn run_split(
    world: &mpi::topology::SimpleCommunicator,
    entry: &ModelEntry,
    config: &RunConfig,
    args: &RunArgs,
) -> Result<String, CliError> {
    use mpi::traits::Communicator;
    let writer = world.rank() as usize == onsager_runtime::driver::distributed::WRITER;
    run_reporting(entry, config, args, writer, |report| {
        crate::run::run_entry_split(
            world,
            entry,
            config,
            &args.out,
            args.resume.as_deref(),
            report,
            Some(&STOP),
        )
    })
}

/// `t_c = μ_L R0 / σ_LV` of the reference model's configured run, with `σ_LV` from
/// the 1D equilibrium profile (`onsager interfaces`) and `R0` the radius of the last
/// sphere of the initial conditions (the drop); why not, if it cannot be computed.
pub fn capillary_time(entry: &ModelEntry, config: &RunConfig) -> Result<(f64, f64, f64), String> {
    let (report, radius) = interface_report(entry, config)?;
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

/// The interface tool's report (1D σ, angles, estimates, `t_c`) for the model's
/// parameters after the configuration's `[params]`, with `R0` the radius of the last
/// sphere of the initial conditions (the drop), and that radius.
pub fn interface_report(
    entry: &ModelEntry,
    config: &RunConfig,
) -> Result<(InterfaceReport, f64), String> {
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
    Ok((report, radius))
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

/// Set by the SIGINT/SIGTERM handler: the run stops after the step under way.
pub(crate) static STOP: AtomicBool = AtomicBool::new(false);

/// The wall-clock seconds between two progress lines at most.
pub const PROGRESS_SECONDS: u64 = 60;
/// The percentage of the simulated time between two progress lines at most.
pub const PROGRESS_PERCENT: f64 = 5.0;

/// On SIGINT or SIGTERM, ask the run to stop after its step (a second signal exits at
/// once, with the shell's code for SIGINT).
pub(crate) fn install_stop_handler() {
    // A second installation (a test calling `run` twice) keeps the first handler.
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond interrupt: exiting without a checkpoint");
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: finishing the current step and writing the checkpoint (interrupt \
             again to exit at once)"
        );
    });
}

/// Progress as lines (stderr not a terminal): one every [`PROGRESS_PERCENT`] % of
/// the simulated time or [`PROGRESS_SECONDS`] s, with the elapsed time and the ETA
/// from the simulated time covered by this invocation.
struct LineProgress {
    on: bool,
    start: Instant,
    last: Instant,
    t_start: Option<f64>,
    last_fraction: f64,
}

impl LineProgress {
    fn new(on: bool) -> Self {
        let now = Instant::now();
        LineProgress {
            on,
            start: now,
            last: now,
            t_start: None,
            last_fraction: f64::NEG_INFINITY,
        }
    }

    fn report(&mut self, p: &Progress) {
        if !self.on {
            return;
        }
        let t_start = *self.t_start.get_or_insert(p.time - p.dt);
        let fraction = (p.time / p.t_end).clamp(0.0, 1.0);
        let due = fraction - self.last_fraction >= PROGRESS_PERCENT / 100.0
            || self.last.elapsed() >= Duration::from_secs(PROGRESS_SECONDS)
            || fraction >= 1.0;
        if !due {
            return;
        }
        let elapsed = self.start.elapsed().as_secs_f64();
        let covered = p.time - t_start;
        let eta = if covered > 0.0 {
            clock(elapsed / covered * (p.t_end - p.time).max(0.0))
        } else {
            "?".into()
        };
        let limit = p.binding.map(|b| format!(" ({b})")).unwrap_or_default();
        eprintln!(
            "progress: {:5.1} % t = {:.3e} s, step {}, Δt = {:.2e} s{limit}, {} cells, \
             elapsed {}, ETA {eta}",
            100.0 * fraction,
            p.time,
            p.step,
            p.dt,
            p.cells,
            clock(elapsed)
        );
        self.last = Instant::now();
        self.last_fraction = fraction;
    }
}

/// Seconds as `1h02m03s`, `2m03s` or `3s`.
fn clock(seconds: f64) -> String {
    let s = seconds.round() as u64;
    let (h, m, s) = (s / 3600, s / 60 % 60, s % 60);
    if h > 0 {
        format!("{h}h{m:02}m{s:02}s")
    } else if m > 0 {
        format!("{m}m{s:02}s")
    } else {
        format!("{s}s")
    }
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
