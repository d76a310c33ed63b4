//! A whole configured run: validate the [`RunConfig`], set the model's parameters,
//! build the initial adapted forest from the shapes, then step to `t_end` writing VTK
//! frames at equal time intervals (with a `.pvd` index), a CSV row of the totals every
//! `csv_every` steps and at every frame, and checkpoints; optionally resuming from a
//! checkpoint, after which the run continues bit for bit.

use super::simulation::{Simulation, SolverError};
use crate::config::{ConfigError, RunConfig};
use crate::io::{checkpoint, csv::CsvSeries, vtk};
use crate::model::Model;
use std::path::{Path, PathBuf};

/// Why a configured run failed.
#[derive(Debug)]
pub enum RunError {
    /// The configuration is invalid.
    Config(ConfigError),
    /// The solver stopped.
    Solver(SolverError),
    /// A file could not be written or read.
    Io(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Config(e) => write!(f, "{e}"),
            RunError::Solver(e) => write!(f, "{e}"),
            RunError::Io(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for RunError {}

impl From<SolverError> for RunError {
    fn from(e: SolverError) -> Self {
        RunError::Solver(e)
    }
}
impl From<ConfigError> for RunError {
    fn from(e: ConfigError) -> Self {
        RunError::Config(e)
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |e| RunError::Io(format!("{}: {e}", path.display()))
}

/// Where a run stands, for progress reporting.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Time (s).
    pub time: f64,
    /// End time (s).
    pub t_end: f64,
    /// Steps taken.
    pub step: u64,
    /// Last Δt (s).
    pub dt: f64,
    /// Leaf cells.
    pub cells: usize,
}

/// What a finished run produced.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Final time (s).
    pub time: f64,
    /// Steps taken in total.
    pub steps: u64,
    /// VTK files written by this invocation.
    pub vtk_files: Vec<PathBuf>,
    /// The CSV series.
    pub csv: PathBuf,
    /// The final checkpoint.
    pub checkpoint: PathBuf,
}

/// The file names a run writes into its output directory.
pub const CSV_NAME: &str = "series.csv";
/// Final (and periodic) checkpoint file name.
pub const CHECKPOINT_NAME: &str = "checkpoint.bin";
/// ParaView collection of the VTK frames.
pub const PVD_NAME: &str = "fields.pvd";

fn frame_name(k: u64) -> String {
    format!("fields_{k:05}.vtu")
}

/// Run `model` as `config` says, writing into `out_dir`; resume from `resume` (a
/// checkpoint of the same model) if given. `progress` is called after every step.
pub fn run<const D: usize, M: Model<D>>(
    mut model: M,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    mut progress: impl FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    let info = model.info();
    config.validate(info, D)?;
    for (name, &v) in &config.params {
        model
            .set_param(name, v)
            .map_err(|e| RunError::Config(ConfigError(vec![format!("params.{name}: {e}")])))?;
    }
    std::fs::create_dir_all(out_dir).map_err(io(out_dir))?;
    let t_end = config.time.t_end;
    let max_level = config.mesh.max_level;
    let csv_path = out_dir.join(CSV_NAME);
    let ckpt_path = out_dir.join(CHECKPOINT_NAME);
    let (mut sim, mut csv) = match resume {
        Some(p) => {
            let sim = checkpoint::read::<D, M>(model, p)?;
            let csv = CsvSeries::append(&csv_path, info, max_level).map_err(io(&csv_path))?;
            (sim, csv)
        }
        None => {
            let base = config.forest::<D>()?;
            let mut sim =
                Simulation::with_initial(model, base, config.regrid_policy(), |x, out| {
                    config.initial_value(info, &x, out)
                })?;
            sim.options = config.step_options();
            let csv = CsvSeries::create(&csv_path, info, max_level).map_err(io(&csv_path))?;
            (sim, csv)
        }
    };
    let frames = config.output.vtk_frames;
    let interval = if frames > 0 {
        t_end / frames as f64
    } else {
        f64::INFINITY
    };
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut next_frame = 0u64;
    if frames > 0 && resume.is_some() {
        // The frames an earlier invocation wrote: those at times up to now.
        while next_frame <= frames && (next_frame as f64) * interval <= sim.time() {
            pvd.push((next_frame as f64 * interval, frame_name(next_frame)));
            next_frame += 1;
        }
    }
    let mut vtk_files = Vec::new();
    let write_frame =
        |sim: &Simulation<D, M>, k: u64, pvd: &mut Vec<(f64, String)>, files: &mut Vec<PathBuf>| {
            let name = frame_name(k);
            let path = out_dir.join(&name);
            vtk::write_vtu(&path, sim.forest(), sim.blocks(), info, sim.time())
                .map_err(io(&path))?;
            pvd.push((sim.time(), name));
            let pvd_path = out_dir.join(PVD_NAME);
            vtk::write_pvd(&pvd_path, pvd).map_err(io(&pvd_path))?;
            files.push(path);
            Ok::<(), RunError>(())
        };
    if resume.is_none() {
        csv.write(&sim.totals()).map_err(io(&csv_path))?;
        if frames > 0 {
            write_frame(&sim, 0, &mut pvd, &mut vtk_files)?;
            next_frame = 1;
        }
    }
    let max_steps = config.time.max_steps.unwrap_or(u64::MAX);
    let mut taken = 0u64;
    while sim.time() < t_end && taken < max_steps {
        let target = if next_frame <= frames {
            (next_frame as f64 * interval).min(t_end)
        } else {
            t_end
        };
        sim.advance(target - sim.time())?;
        taken += 1;
        if (target - sim.time()).abs() <= 1e-12 * t_end {
            let (s, dt) = (sim.step_count(), sim.last_dt());
            sim.set_clock(target, s, dt);
        }
        let at_frame = frames > 0 && next_frame <= frames && sim.time() >= target;
        let every = config.output.csv_every;
        if at_frame || (every > 0 && sim.step_count().is_multiple_of(every)) || sim.time() >= t_end
        {
            csv.write(&sim.totals()).map_err(io(&csv_path))?;
        }
        if at_frame {
            write_frame(&sim, next_frame, &mut pvd, &mut vtk_files)?;
            next_frame += 1;
        }
        let ck = config.output.checkpoint_every;
        if ck > 0 && sim.step_count().is_multiple_of(ck) {
            checkpoint::write(&ckpt_path, &sim).map_err(io(&ckpt_path))?;
        }
        progress(&Progress {
            time: sim.time(),
            t_end,
            step: sim.step_count(),
            dt: sim.last_dt(),
            cells: sim.cell_count(),
        });
    }
    checkpoint::write(&ckpt_path, &sim).map_err(io(&ckpt_path))?;
    Ok(RunSummary {
        time: sim.time(),
        steps: sim.step_count(),
        vtk_files,
        csv: csv_path,
        checkpoint: ckpt_path,
    })
}
