//! A whole configured run: validate the [`RunConfig`], set the model's parameters,
//! build the initial adapted forest from the shapes, then step to `t_end` writing VTK
//! frames at equal time intervals (with a `.pvd` index), a CSV row of the totals every
//! `csv_every` steps and at every frame, and checkpoints; optionally resuming from a
//! checkpoint, after which the run continues bit for bit. [`run`] evolves the model
//! alone; [`run_coupled`] (a `[flow]` section, 2D) couples it to incompressible flow
//! ([`CoupledSimulation`]) and adds the velocity and pressure to every output.
//! Both measure the wall time of their phases ([`RunStats`]).

use super::simulation::{Simulation, SolverError};
use crate::config::{ConfigError, RunConfig};
use crate::flow::coupled::{CoupledError, CoupledOptions, CoupledSimulation};
use crate::flow::forest_projection::ForestFlowOptions;
use crate::flow::timestep::TimestepOptions;
use crate::io::checkpoint::FlowCheckpoint;
use crate::io::csv::FlowTotals;
use crate::io::vtk::CellArray;
use crate::io::{checkpoint, csv::CsvSeries, vtk};
use crate::mesh::IVec;
use crate::model::{Model, Point};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a configured run failed.
#[derive(Debug)]
pub enum RunError {
    /// The configuration is invalid.
    Config(ConfigError),
    /// The solver stopped.
    Solver(SolverError),
    /// The coupled flow–model step stopped.
    Coupled(CoupledError),
    /// A file could not be written or read.
    Io(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Config(e) => write!(f, "{e}"),
            RunError::Solver(e) => write!(f, "{e}"),
            RunError::Coupled(e) => write!(f, "{e}"),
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
impl From<CoupledError> for RunError {
    fn from(e: CoupledError) -> Self {
        RunError::Coupled(e)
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
    /// The limit that bound the last Δt (coupled runs).
    pub binding: Option<&'static str>,
}

/// Wall-clock seconds spent in each phase of the steps of one invocation
/// (`std::time::Instant`; reported, never compared). A run without flow counts its
/// whole step (model kernels and regridding) as `model`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseSeconds {
    /// The stable step (flow limits and the model's own).
    pub timestep: f64,
    /// Advection of the model fields.
    pub advection: f64,
    /// The model's own evolution (phase-field kernels).
    pub model: f64,
    /// Potentials, density, viscosity and the capillary force.
    pub forcing: f64,
    /// Momentum advection and the implicit viscous solve.
    pub viscous: f64,
    /// The pressure solve and the correction.
    pub pressure: f64,
    /// Regridding (with the flow's rebuild and projection).
    pub regrid: f64,
    /// VTK, CSV and checkpoint output.
    pub output: f64,
}

impl PhaseSeconds {
    /// Every phase with its name, in report order.
    pub fn named(&self) -> [(&'static str, f64); 8] {
        [
            ("time step", self.timestep),
            ("advection", self.advection),
            ("model kernels", self.model),
            ("forcing", self.forcing),
            ("viscous solve", self.viscous),
            ("pressure solve", self.pressure),
            ("regrid", self.regrid),
            ("output", self.output),
        ]
    }

    /// The sum over the phases.
    pub fn total(&self) -> f64 {
        self.named().iter().map(|(_, s)| s).sum()
    }
}

/// The multigrid iterations of the steps whose finest leaf level was one value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LevelSolves {
    /// Steps (one viscous and one pressure solve each).
    pub steps: u64,
    /// Viscous iterations summed over them.
    pub viscous_iterations: u64,
    /// Pressure iterations summed over them.
    pub pressure_iterations: u64,
}

/// What the steps of one invocation cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Steps taken by this invocation.
    pub steps: u64,
    /// Simulated time they covered, s.
    pub simulated: f64,
    /// Wall-clock seconds of the whole stepping loop (steps and output).
    pub wall: f64,
    /// Its split by phase.
    pub seconds: PhaseSeconds,
    /// Coupled runs: solver iterations by the finest leaf level present during the
    /// step.
    pub solves: BTreeMap<u8, LevelSolves>,
    /// Coupled runs: how many steps each limit bound, by name.
    pub binding: BTreeMap<&'static str, u64>,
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
    /// What the steps cost.
    pub stats: RunStats,
}

/// The file names a run writes into its output directory.
pub const CSV_NAME: &str = "series.csv";
/// Final (and periodic) checkpoint file name.
pub const CHECKPOINT_NAME: &str = "checkpoint.bin";
/// ParaView collection of the VTK frames.
pub const PVD_NAME: &str = "fields.pvd";

/// Frames at `t_end · k / frames`, `k = 0..=frames`: the interval, and on a resumed run
/// the `.pvd` entries an earlier invocation wrote (times up to `now`) and the next frame.
fn frame_schedule(
    frames: u64,
    t_end: f64,
    resumed: bool,
    now: f64,
) -> (f64, Vec<(f64, String)>, u64) {
    let interval = if frames > 0 {
        t_end / frames as f64
    } else {
        f64::INFINITY
    };
    let mut pvd = Vec::new();
    let mut next_frame = 0u64;
    if frames > 0 && resumed {
        while next_frame <= frames && (next_frame as f64) * interval <= now {
            pvd.push((next_frame as f64 * interval, frame_name(next_frame)));
            next_frame += 1;
        }
    }
    (interval, pvd, next_frame)
}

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
    if config.flow.is_some() {
        return Err(RunError::Config(ConfigError(vec![
            "flow: a configuration with a [flow] section runs with the coupled driver \
             (`run_coupled`)"
                .into(),
        ])));
    }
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
    let (interval, mut pvd, mut next_frame) =
        frame_schedule(frames, t_end, resume.is_some(), sim.time());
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
    let mut stats = RunStats::default();
    let (loop_clock, t0) = (Instant::now(), sim.time());
    while sim.time() < t_end && taken < max_steps {
        let target = if next_frame <= frames {
            (next_frame as f64 * interval).min(t_end)
        } else {
            t_end
        };
        let clock = Instant::now();
        sim.advance(target - sim.time())?;
        stats.seconds.model += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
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
        stats.seconds.output += clock.elapsed().as_secs_f64();
        progress(&Progress {
            time: sim.time(),
            t_end,
            step: sim.step_count(),
            dt: sim.last_dt(),
            cells: sim.cell_count(),
            binding: None,
        });
    }
    let clock = Instant::now();
    checkpoint::write(&ckpt_path, &sim).map_err(io(&ckpt_path))?;
    stats.seconds.output += clock.elapsed().as_secs_f64();
    stats.steps = taken;
    stats.simulated = sim.time() - t0;
    stats.wall = loop_clock.elapsed().as_secs_f64();
    Ok(RunSummary {
        time: sim.time(),
        steps: sim.step_count(),
        vtk_files,
        csv: csv_path,
        checkpoint: ckpt_path,
        stats,
    })
}

/// The smallest and largest density `ρ(ψ)` of the model over the interior cells (the
/// capillary limit's `ρ̄`); density depends on the field values only.
fn density_range<M: Model<2>>(phase: &Simulation<2, M>) -> [f64; 2] {
    let n = phase.n_fields();
    let zero_grad = vec![[0.0; 2]; n];
    let zeros = vec![0.0; n];
    let mut value = vec![0.0; n];
    let mut range = [f64::INFINITY, f64::NEG_INFINITY];
    let forest = phase.forest();
    for (id, b) in forest.ids().zip(phase.blocks()) {
        let geom = forest.geometry(id);
        for c in forest.layout().interior().iter() {
            for (k, v) in value.iter_mut().enumerate() {
                *v = b.get(k, c);
            }
            let p = Point {
                value: &value,
                grad: &zero_grad,
                potential: &zeros,
                grad_potential: &zero_grad,
                coord: geom.cell_centroid(c),
            };
            let rho = phase.model.density(&p);
            range = [range[0].min(rho), range[1].max(rho)];
        }
    }
    range
}

/// The coupled step's options stored in (or restored from) a checkpoint.
fn coupled_options(f: &FlowCheckpoint) -> CoupledOptions {
    CoupledOptions {
        forcing: f.forcing,
        gravity: f.gravity,
        boundary: f.boundaries,
        flow: ForestFlowOptions {
            viscous_tolerance: f.viscous_tolerance,
            pressure_tolerance: f.pressure_tolerance,
            max_iterations: f.max_iterations as usize,
            limiter: f.limiter,
        },
        timestep: TimestepOptions {
            cfl: f.cfl,
            rho: f.rho,
            surface_tension: f.surface_tension,
            viscous: None,
            phase_field: None,
            diffusion: None,
            ceiling: f.ceiling,
        },
        limiter: f.limiter,
        // The CLI's `[flow]` has no sub-step option: the model's step binds.
        model_substeps: None,
    }
}

/// The checkpoint's flow section of a coupled run now.
fn flow_checkpoint<M: Model<2>>(sim: &CoupledSimulation<M>, regrid_every: u64) -> FlowCheckpoint {
    let o = sim.options();
    FlowCheckpoint {
        boundaries: o.boundary,
        forcing: o.forcing,
        gravity: o.gravity,
        limiter: o.limiter,
        viscous_tolerance: o.flow.viscous_tolerance,
        pressure_tolerance: o.flow.pressure_tolerance,
        max_iterations: o.flow.max_iterations as u64,
        cfl: o.timestep.cfl,
        rho: o.timestep.rho,
        surface_tension: o.timestep.surface_tension,
        ceiling: o.timestep.ceiling,
        regrid_every,
        velocity: sim.velocity().to_vec(),
        pressure: sim.pressure().to_vec(),
    }
}

/// The cell-centred velocity `[u_0, u_1, 0]` of every leaf cell (VTU order), each
/// component the mean of the cell's two faces normal to it (a coarse face on a
/// coarse–fine interface holds the area-weighted mean of the fine ones; wall and axis
/// faces hold zero).
pub fn cell_velocity<M: Model<2>>(sim: &CoupledSimulation<M>) -> Vec<f64> {
    let grid = sim.grid();
    let faces = grid.faces_to_blocks(sim.velocity());
    let layout = sim.phase().forest().layout();
    let mut out = vec![0.0; 3 * grid.cell_count()];
    for (leaf, fd) in faces.iter().enumerate() {
        for i in layout.interior().iter() {
            let c = grid.block_cell(leaf, i);
            for a in 0..2 {
                let hi = i + IVec::unit(a, 1);
                out[3 * c + a] = 0.5 * (fd.get(0, a, i) + fd.get(0, a, hi));
            }
        }
    }
    out
}

/// The flow's CSV columns now (the iterations from the last step's report, zero
/// before the first step).
fn flow_totals<M: Model<2>>(
    sim: &CoupledSimulation<M>,
    last: Option<&crate::flow::forest_projection::ForestStepReport>,
) -> FlowTotals {
    let u = cell_velocity(sim);
    let rho = sim.density();
    let grid = sim.grid();
    let kinetic_energy = (0..grid.cell_count())
        .map(|c| {
            let u2 = u[3 * c] * u[3 * c] + u[3 * c + 1] * u[3 * c + 1];
            0.5 * rho[c] * u2 * grid.cell_volume(c)
        })
        .sum();
    let max_velocity = sim.velocity().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    FlowTotals {
        kinetic_energy,
        max_velocity,
        divergence: sim.divergence_norm(),
        viscous_iterations: last.map_or(0, |r| r.viscous.iterations),
        pressure_iterations: last.map_or(0, |r| r.pressure.iterations),
    }
}

/// The first non-finite pressure, as an error naming the cell and the time.
fn check_pressure<M: Model<2>>(sim: &CoupledSimulation<M>) -> Result<(), RunError> {
    match sim.pressure().iter().position(|p| !p.is_finite()) {
        None => Ok(()),
        Some(c) => Err(RunError::Solver(SolverError::Invalid(format!(
            "non-finite value {} of field `p` (pressure) in cell {c} at coordinates {:?}, \
             time {:e} s (step {})",
            sim.pressure()[c],
            sim.grid().cell_centre(c),
            sim.time(),
            sim.phase().step_count()
        )))),
    }
}

/// Run `model` coupled to incompressible flow as `config` (which has a `[flow]`
/// section) says, writing into `out_dir`: the VTK frames add the cell-centred velocity
/// `u` and the pressure `p`, the CSV series the flow's columns
/// ([`crate::io::csv::FLOW_COLUMNS`]), the checkpoint the flow's section. Resume from
/// `resume` (a checkpoint of a coupled run of the same model) if given; a checkpoint
/// without flow is refused. `progress` is called after every step.
pub fn run_coupled<M: Model<2>>(
    mut model: M,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    mut progress: impl FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    let info = model.info();
    config.validate(info, 2)?;
    let Some(flow_config) = &config.flow else {
        return Err(RunError::Config(ConfigError(vec![
            "flow: the coupled driver needs a [flow] section".into(),
        ])));
    };
    let boundaries = config
        .flow_boundaries()
        .ok_or_else(|| RunError::Config(ConfigError(vec!["flow.boundary".into()])))?;
    for (name, &v) in &config.params {
        model
            .set_param(name, v)
            .map_err(|e| RunError::Config(ConfigError(vec![format!("params.{name}: {e}")])))?;
    }
    let t_end = config.time.t_end;
    let max_level = config.mesh.max_level;
    let csv_path = out_dir.join(CSV_NAME);
    let ckpt_path = out_dir.join(CHECKPOINT_NAME);
    let (mut sim, mut csv, regrid_every) = match resume {
        Some(p) => {
            let (mut phase, flow) = checkpoint::read_with::<2, M>(model, p)?;
            let flow = flow.ok_or_else(|| {
                RunError::Solver(SolverError::Invalid(format!(
                    "checkpoint {}: written by a run without flow; a run with a [flow] \
                     section cannot resume from it",
                    p.display()
                )))
            })?;
            phase.options.regrid_every = flow.regrid_every;
            let mut sim = CoupledSimulation::new(phase, coupled_options(&flow))?;
            let (nu, nc) = (sim.grid().velocity_len(), sim.grid().cell_count());
            if flow.velocity.len() != nu || flow.pressure.len() != nc {
                return Err(RunError::Solver(SolverError::Invalid(format!(
                    "checkpoint {}: {} velocities and {} pressures for a grid of {nu} faces \
                     and {nc} cells",
                    p.display(),
                    flow.velocity.len(),
                    flow.pressure.len()
                ))));
            }
            sim.velocity_mut().copy_from_slice(&flow.velocity);
            sim.pressure_mut().copy_from_slice(&flow.pressure);
            std::fs::create_dir_all(out_dir).map_err(io(out_dir))?;
            let csv =
                CsvSeries::append_with(&csv_path, info, max_level, true).map_err(io(&csv_path))?;
            (sim, csv, flow.regrid_every)
        }
        None => {
            let base = config.forest::<2>()?;
            let mut phase =
                Simulation::with_initial(model, base, config.regrid_policy(), |x, out| {
                    config.initial_value(info, &x, out)
                })?;
            phase.options = config.step_options();
            let regrid_every = phase.options.regrid_every;
            let f = flow_config;
            let options = CoupledOptions {
                forcing: f.forcing,
                gravity: f.gravity,
                boundary: boundaries,
                flow: ForestFlowOptions {
                    viscous_tolerance: f.viscous_tolerance,
                    pressure_tolerance: f.pressure_tolerance,
                    max_iterations: f.max_iterations,
                    limiter: f.limiter,
                },
                timestep: TimestepOptions {
                    cfl: f.cfl,
                    rho: density_range(&phase),
                    surface_tension: f.surface_tension,
                    viscous: None,
                    phase_field: None,
                    diffusion: None,
                    ceiling: config.time.dt_max,
                },
                limiter: f.limiter,
                model_substeps: None,
            };
            let mut sim = CoupledSimulation::new(phase, options)?;
            let u0 = f.initial_velocity;
            if u0 != [0.0; 2] {
                let axes: Vec<usize> = sim.grid().faces().iter().map(|f| f.axis).collect();
                for (u, a) in sim.velocity_mut().iter_mut().zip(axes) {
                    *u = u0[a];
                }
                sim.project_velocity()?;
            }
            std::fs::create_dir_all(out_dir).map_err(io(out_dir))?;
            let csv =
                CsvSeries::create_with(&csv_path, info, max_level, true).map_err(io(&csv_path))?;
            (sim, csv, regrid_every)
        }
    };
    let frames = config.output.vtk_frames;
    let (interval, mut pvd, mut next_frame) =
        frame_schedule(frames, t_end, resume.is_some(), sim.time());
    let mut vtk_files = Vec::new();
    let write_frame = |sim: &CoupledSimulation<M>,
                       k: u64,
                       pvd: &mut Vec<(f64, String)>,
                       files: &mut Vec<PathBuf>| {
        let name = frame_name(k);
        let path = out_dir.join(&name);
        let u = cell_velocity(sim);
        let extra = [
            CellArray {
                name: "u",
                components: 3,
                values: &u,
            },
            CellArray {
                name: "p",
                components: 1,
                values: sim.pressure(),
            },
        ];
        let phase = sim.phase();
        vtk::write_vtu_with(
            &path,
            phase.forest(),
            phase.blocks(),
            info,
            sim.time(),
            &extra,
        )
        .map_err(io(&path))?;
        pvd.push((sim.time(), name));
        let pvd_path = out_dir.join(PVD_NAME);
        vtk::write_pvd(&pvd_path, pvd).map_err(io(&pvd_path))?;
        files.push(path);
        Ok::<(), RunError>(())
    };
    let write_checkpoint = |sim: &CoupledSimulation<M>| {
        let flow = flow_checkpoint(sim, regrid_every);
        checkpoint::write_with(&ckpt_path, sim.phase(), Some(&flow)).map_err(io(&ckpt_path))
    };
    if resume.is_none() {
        let row = flow_totals(&sim, None);
        csv.write_with(&sim.phase().totals(), &row)
            .map_err(io(&csv_path))?;
        if frames > 0 {
            write_frame(&sim, 0, &mut pvd, &mut vtk_files)?;
            next_frame = 1;
        }
    }
    let max_steps = config.time.max_steps.unwrap_or(u64::MAX);
    let mut taken = 0u64;
    let mut stats = RunStats::default();
    let (loop_clock, t0) = (Instant::now(), sim.time());
    while sim.time() < t_end && taken < max_steps {
        let target = if next_frame <= frames {
            (next_frame as f64 * interval).min(t_end)
        } else {
            t_end
        };
        let finest = sim
            .phase()
            .forest()
            .leaves()
            .iter()
            .map(|k| k.level)
            .max()
            .unwrap_or(0);
        let report = sim.step_limited(target - sim.time())?;
        check_pressure(&sim)?;
        taken += 1;
        let s = &report.seconds;
        let acc = &mut stats.seconds;
        acc.timestep += s.timestep;
        acc.advection += s.advection;
        acc.model += s.model;
        acc.forcing += s.forcing;
        acc.viscous += s.viscous;
        acc.pressure += s.pressure;
        acc.regrid += s.regrid;
        let level = stats.solves.entry(finest).or_default();
        level.steps += 1;
        level.viscous_iterations += report.flow.viscous.iterations as u64;
        level.pressure_iterations += report.flow.pressure.iterations as u64;
        *stats.binding.entry(report.binding.name()).or_default() += 1;
        let clock = Instant::now();
        if (target - sim.time()).abs() <= 1e-12 * t_end {
            let phase = sim.phase_mut();
            let (s, dt) = (phase.step_count(), phase.last_dt());
            phase.set_clock(target, s, dt);
        }
        let step = sim.phase().step_count();
        let at_frame = frames > 0 && next_frame <= frames && sim.time() >= target;
        let every = config.output.csv_every;
        if at_frame || (every > 0 && step.is_multiple_of(every)) || sim.time() >= t_end {
            let row = flow_totals(&sim, Some(&report.flow));
            csv.write_with(&sim.phase().totals(), &row)
                .map_err(io(&csv_path))?;
        }
        if at_frame {
            write_frame(&sim, next_frame, &mut pvd, &mut vtk_files)?;
            next_frame += 1;
        }
        let ck = config.output.checkpoint_every;
        if ck > 0 && step.is_multiple_of(ck) {
            write_checkpoint(&sim)?;
        }
        stats.seconds.output += clock.elapsed().as_secs_f64();
        progress(&Progress {
            time: sim.time(),
            t_end,
            step,
            dt: report.dt,
            cells: sim.phase().cell_count(),
            binding: Some(report.binding.name()),
        });
    }
    let clock = Instant::now();
    write_checkpoint(&sim)?;
    stats.seconds.output += clock.elapsed().as_secs_f64();
    stats.steps = taken;
    stats.simulated = sim.time() - t0;
    stats.wall = loop_clock.elapsed().as_secs_f64();
    Ok(RunSummary {
        time: sim.time(),
        steps: sim.phase().step_count(),
        vtk_files,
        csv: csv_path,
        checkpoint: ckpt_path,
        stats,
    })
}
