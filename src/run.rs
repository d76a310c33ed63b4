//! Running any `model!` type from a run configuration: the dimension of
//! `domain.hi` picks the model's generated form, a `[flow]` section couples it to
//! incompressible flow (2D), and [`runtime::driver::run`](crate::runtime::driver::run)
//! drives it. `onsager run` goes through [`run_entry`] too.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use crate::runtime::driver::{self, Progress, RunConfig, RunError, RunSummary};
use crate::runtime::registry::{ModelEntry, Registered};
use crate::runtime::Model;

/// Run the `model!` type `M` (default parameters, then the configuration's
/// `[params]`) as `config` says, writing frames, the CSV series and the checkpoint
/// into `out_dir`.
///
/// ```no_run
/// # onsager::model! { /// A double well.
/// #   pub struct MyModel; phase phi; energy bulk = phi.powi(2) * (1 - phi).powi(2);
/// #   energy gradient = norm_sq(grad(phi)) / 2; evolve phi = allen_cahn(1); }
/// let config = onsager::load_config("run.toml")?;
/// onsager::run::<MyModel>(&config, "out")?;
/// # Ok::<(), onsager::runtime::driver::RunError>(())
/// ```
pub fn run<M: Registered>(
    config: &RunConfig,
    out_dir: impl AsRef<Path>,
) -> Result<RunSummary, RunError> {
    run_entry(&M::ENTRY, config, out_dir.as_ref(), None, |_| {})
}

/// [`run`] from a TOML file.
pub fn run_toml<M: Registered>(
    config: impl AsRef<Path>,
    out_dir: impl AsRef<Path>,
) -> Result<RunSummary, RunError> {
    run::<M>(&load_config(config)?, out_dir)
}

/// A run configuration read from a TOML file; an error names the file.
pub fn load_config(path: impl AsRef<Path>) -> Result<RunConfig, RunError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| RunError::Io(format!("cannot read {}: {e}", path.display())))?;
    RunConfig::from_toml_str(&text).map_err(|e| {
        RunError::Config(driver::ConfigError(
            e.0.into_iter()
                .map(|m| format!("{}: {m}", path.display()))
                .collect(),
        ))
    })
}

/// The model of a registry entry run as `config` says (see [`run`]), resumed from
/// the checkpoint `resume` if given, `progress` called after every step.
pub fn run_entry(
    entry: &ModelEntry,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    progress: impl FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    run_entry_stoppable(entry, config, out_dir, resume, progress, None)
}

/// [`run_entry`] that stops after the step under way once `stop` is set (the CLI's
/// SIGINT/SIGTERM handler), writing the checkpoint and closing the series.
pub(crate) fn run_entry_stoppable(
    entry: &ModelEntry,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    progress: impl FnMut(&Progress),
    stop: Option<&AtomicBool>,
) -> Result<RunSummary, RunError> {
    by_dimension(
        entry,
        config,
        progress,
        |m, p| driver::run_controlled(m, config, out_dir, resume, p, &mut [], stop),
        |m, p| driver::run_controlled(m, config, out_dir, resume, p, &mut [], stop),
        |m, p| driver::run_controlled(m, config, out_dir, resume, p, &mut [], stop),
    )
}

/// [`run_entry_stoppable`] on the ranks of `comm` (feature `mpi`; a collective):
/// the run split over the ranks, rank 0 writing the serial run's files
/// ([`driver::distributed::run_split`](crate::runtime::driver::distributed::run_split)).
#[cfg(feature = "mpi")]
pub(crate) fn run_entry_split<C: mpi::traits::Communicator>(
    comm: &C,
    entry: &ModelEntry,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    progress: impl FnMut(&Progress),
    stop: Option<&AtomicBool>,
) -> Result<RunSummary, RunError> {
    use crate::runtime::driver::distributed::run_split;
    by_dimension(
        entry,
        config,
        progress,
        |m, p| run_split(comm, m, config, out_dir, resume, p, &mut [], stop),
        |m, p| run_split(comm, m, config, out_dir, resume, p, &mut [], stop),
        |m, p| run_split(comm, m, config, out_dir, resume, p, &mut [], stop),
    )
}

/// The form of the entry's model in the dimension of `domain.hi`, run by the
/// runner of that dimension with `progress`.
fn by_dimension<P, R>(
    entry: &ModelEntry,
    config: &RunConfig,
    progress: P,
    run_1d: impl FnOnce(Box<dyn Model<1>>, P) -> Result<R, RunError>,
    run_2d: impl FnOnce(Box<dyn Model<2>>, P) -> Result<R, RunError>,
    run_3d: impl FnOnce(Box<dyn Model<3>>, P) -> Result<R, RunError>,
) -> Result<R, RunError> {
    let no_form = |dim: usize| {
        RunError::Config(driver::ConfigError(vec![format!(
            "domain: model `{}` has no {dim}D form (the macro lowers it in {})",
            entry.name,
            entry
                .dimensions()
                .iter()
                .map(|d| format!("{d}D"))
                .collect::<Vec<_>>()
                .join(", ")
        )]))
    };
    match config.domain.hi.len() {
        1 => run_1d(entry.new_1d.ok_or_else(|| no_form(1))?(), progress),
        2 => run_2d((entry.new_2d)(), progress),
        3 => run_3d(entry.new_3d.ok_or_else(|| no_form(3))?(), progress),
        n => Err(RunError::Config(driver::ConfigError(vec![format!(
            "domain.hi has {n} entries; a run is 1D, 2D or 3D"
        )]))),
    }
}
