//! The driver: a whole configured run, the top layer of the runtime. Its imports run
//! one way, from the layers below: mesh → model → solver → flow → io → driver (the
//! command line sits above it); `runtime/tests/layers.rs` holds every module to that
//! order.
//!
//! - [`schema`]: the run configuration ([`RunConfig`], TOML) and what is built from
//!   it (domain, forest, stepping options, refinement policy, the coupling's
//!   [`CoupledSettings`](crate::flow::coupled::CoupledSettings)); [`validate`]: every bad value reported at once;
//!   [`initial`]: the initial conditions.
//! - [`stepper`]: the [`Stepper`] trait — one step of at most a Δt with its
//!   [`StepReport`], and what the outputs need — implemented by the phase-field
//!   [`Simulation`] and the flow-coupled [`CoupledSimulation`].
//! - [`schedule`]: the one loop that drives any stepper (frames, CSV rows,
//!   checkpoints, progress, stats), with extra CSV [`Columns`] providers;
//!   [`wetting`]: the wetting diagnostics as such a provider (a `[wetting]` section).
//!
//! - `distributed` (feature `mpi`): the same run split over the ranks of an MPI
//!   communicator, rank 0 writing the serial run's files.
//! - [`estimate`]: the memory a mesh needs, checked against a limit before it is
//!   allocated.
//!
//! [`run`] validates the configuration (every key, then the parameters' physical
//! signs, the memory estimate and the sampled initial state: see
//! [`initial::check_initial_state`]), sets the model's parameters, builds the
//! stepper the configuration asks for — the model alone, or with a `[flow]` section
//! (2D) the model coupled to incompressible flow — from the initial conditions or a
//! checkpoint, and drives it with [`schedule()`]; a resumed run continues bit for bit.

#[cfg(feature = "mpi")]
pub mod distributed;
pub mod estimate;
pub mod initial;
pub mod schedule;
pub mod schema;
pub mod stepper;
pub mod validate;
pub mod wetting;

pub use initial::{InitialConfig, Shape};
pub use schedule::{
    schedule, Columns, FieldState, LevelSolves, Progress, RunStats, RunSummary, Schedule,
    CHECKPOINT_NAME, CSV_NAME, PVD_NAME,
};
pub use schema::{DomainConfig, FlowConfig, MeshConfig, OutputConfig, RunConfig, TimeConfig};
pub use stepper::{CellValues, FramePiece, PhaseSeconds, StepReport, StepSolves, Stepper};
pub use validate::ConfigError;

use crate::flow::coupled::{density_range, viscosity_range, CoupledError, CoupledSimulation};
use crate::flow::forest_projection::KrylovSolves;
use crate::io::checkpoint;
use crate::model::Model;
use crate::solver::{Simulation, SolverError};
use std::path::Path;
use std::sync::atomic::AtomicBool;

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
    /// The caller asked the run to stop (SIGINT, SIGTERM): the step under way
    /// finished and the state was checkpointed.
    Interrupted {
        /// The checkpoint written.
        checkpoint: std::path::PathBuf,
        /// Its time, s.
        time: f64,
        /// Its step.
        step: u64,
    },
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Config(e) => write!(f, "{e}"),
            RunError::Solver(e) => write!(f, "{e}"),
            RunError::Coupled(e) => write!(f, "{e}"),
            RunError::Io(e) => write!(f, "{e}"),
            RunError::Interrupted {
                checkpoint,
                time,
                step,
            } => write!(
                f,
                "interrupted at t = {time:e} s (step {step}); the state is in the checkpoint \
                 {} (continue with --resume {})",
                checkpoint.display(),
                checkpoint.display()
            ),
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

/// The dimension of a run, as a type: what coupling a model to flow means in it
/// ([`Coupling`]).
pub struct Dim<const D: usize>;

/// How a `D`-dimensional run couples its model to incompressible flow: the flow
/// solver is 2D, so [`Dim<2>`] builds a [`CoupledSimulation`] and the other
/// dimensions refuse a `[flow]` section (which validation reports first).
pub trait Coupling<const D: usize> {
    /// The coupled stepper of `model` (parameters set) as `config` says, from the
    /// initial conditions or from the checkpoint `resume` (of a coupled run), its
    /// flow's Krylov solves run by `solves` if given (split over ranks).
    fn coupled<M: Model<D> + 'static>(
        model: M,
        config: &RunConfig,
        resume: Option<&Path>,
        solves: Option<Box<dyn KrylovSolves>>,
    ) -> Result<Box<dyn Stepper<D>>, RunError>;

    /// The wetting diagnostics' columns of a `[wetting]` section (2D; validation
    /// refuses the section in other dimensions), for `model` with its parameters set.
    fn wetting_columns<M: Model<D>>(
        model: &M,
        config: &RunConfig,
    ) -> Result<Option<Box<dyn Columns<D>>>, RunError>;
}

fn flow_is_2d(dim: usize) -> RunError {
    RunError::Config(ConfigError(vec![format!(
        "flow: the coupled flow solver is 2D (Cartesian or axisymmetric), the run is \
         {dim}-dimensional"
    )]))
}

fn wetting_is_2d(dim: usize) -> RunError {
    RunError::Config(ConfigError(vec![format!(
        "wetting: the diagnostics are 2D (Cartesian or axisymmetric), the run is \
         {dim}-dimensional"
    )]))
}

impl Coupling<1> for Dim<1> {
    fn coupled<M: Model<1> + 'static>(
        _: M,
        _: &RunConfig,
        _: Option<&Path>,
        _: Option<Box<dyn KrylovSolves>>,
    ) -> Result<Box<dyn Stepper<1>>, RunError> {
        Err(flow_is_2d(1))
    }

    fn wetting_columns<M: Model<1>>(
        _: &M,
        config: &RunConfig,
    ) -> Result<Option<Box<dyn Columns<1>>>, RunError> {
        match config.wetting {
            None => Ok(None),
            Some(_) => Err(wetting_is_2d(1)),
        }
    }
}

impl Coupling<3> for Dim<3> {
    fn coupled<M: Model<3> + 'static>(
        _: M,
        _: &RunConfig,
        _: Option<&Path>,
        _: Option<Box<dyn KrylovSolves>>,
    ) -> Result<Box<dyn Stepper<3>>, RunError> {
        Err(flow_is_2d(3))
    }

    fn wetting_columns<M: Model<3>>(
        _: &M,
        config: &RunConfig,
    ) -> Result<Option<Box<dyn Columns<3>>>, RunError> {
        match config.wetting {
            None => Ok(None),
            Some(_) => Err(wetting_is_2d(3)),
        }
    }
}

impl Coupling<2> for Dim<2> {
    fn wetting_columns<M: Model<2>>(
        model: &M,
        config: &RunConfig,
    ) -> Result<Option<Box<dyn Columns<2>>>, RunError> {
        match &config.wetting {
            None => Ok(None),
            Some(spec) => Ok(Some(Box::new(wetting::WettingColumns::new(model, spec)?))),
        }
    }

    fn coupled<M: Model<2> + 'static>(
        model: M,
        config: &RunConfig,
        resume: Option<&Path>,
        solves: Option<Box<dyn KrylovSolves>>,
    ) -> Result<Box<dyn Stepper<2>>, RunError> {
        let split = |sim: &mut CoupledSimulation<M>| match solves {
            Some(s) => sim.set_split_solves(s).map_err(RunError::from),
            None => Ok(()),
        };
        if let Some(p) = resume {
            let (phase, flow) = checkpoint::read_with::<2, M>(model, p)?;
            let flow = flow.ok_or_else(|| {
                RunError::Solver(SolverError::Invalid(format!(
                    "checkpoint {}: written by a run without flow; a run with a [flow] \
                     section cannot resume from it",
                    p.display()
                )))
            })?;
            check_resume(config, &phase, p)?;
            let sim = CoupledSimulation::restore(
                phase,
                flow.settings,
                &flow.velocity,
                &flow.pressure,
                flow.previous.as_ref().map(|(u, dt)| (u.as_slice(), *dt)),
            )
            .map_err(|e| {
                RunError::Solver(SolverError::Invalid(format!(
                    "checkpoint {}: {e}",
                    p.display()
                )))
            })?;
            let mut sim = sim;
            split(&mut sim)?;
            return Ok(Box::new(sim));
        }
        let phase = initial_simulation::<2, M>(model, config)?;
        let settings = config
            .coupled_settings(density_range(&phase), viscosity_range(&phase))
            .ok_or_else(|| {
                RunError::Config(ConfigError(vec![
                    "flow: the coupled stepper needs a [flow] section with a boundary per axis \
                 and side of a 2D domain"
                        .into(),
                ]))
            })?;
        let mut sim = CoupledSimulation::new(phase, settings)?;
        let u0 = config
            .flow
            .as_ref()
            .map_or([0.0; 2], |f| f.initial_velocity);
        if u0 != [0.0; 2] {
            let axes: Vec<usize> = sim.grid().faces().iter().map(|f| f.axis).collect();
            for (u, a) in sim.velocity_mut().iter_mut().zip(axes) {
                *u = u0[a];
            }
            sim.project_velocity()?;
        }
        split(&mut sim)?;
        Ok(Box::new(sim))
    }
}

/// The phase-field simulation of the initial conditions: the forest adapted around
/// them ([`initial::initial_state`], as [`Simulation::with_initial`] adapts it, each
/// level's leaf count held to the memory limit before its data exist), checked
/// ([`initial::check_initial_state`]), with the configured stepping options.
fn initial_simulation<const D: usize, M: Model<D>>(
    model: M,
    config: &RunConfig,
) -> Result<Simulation<D, M>, RunError> {
    let info = model.info();
    let limit = estimate::MemoryLimit::of(config)?;
    limit.check(
        "domain.base_cells: the level-0 grid has",
        estimate::base_cells(config),
        estimate::bytes_per_cell(D, info.fields.len(), config.mesh.block_cells),
    )?;
    let base = config.forest::<D>()?;
    let (forest, mut blocks) =
        initial::initial_state(info, base, config.regrid_policy(), &limit, |x, out| {
            config.initial_value(info, &x, out)
        })?;
    config.correct_noise_means(info, &forest, &mut blocks);
    initial::check_initial_state(&model, config, &forest, &blocks)?;
    let mut sim = Simulation::new(model, forest, blocks)?;
    sim.regrid = config.regrid_policy();
    sim.options = config.step_options();
    Ok(sim)
}

/// What [`run`] checks and builds before its first output for a run from the initial
/// conditions, without writing anything: the configuration validated, the parameters
/// set and their signs checked, the memory estimated, the initial state sampled on
/// its adapted forest and checked ([`initial::check_initial_state`]).
pub fn initial_run_state<const D: usize, M: Model<D>>(
    model: M,
    config: &RunConfig,
) -> Result<Simulation<D, M>, RunError> {
    config.validate(model.info(), D)?;
    let mut model = model;
    config.apply_params::<D, M>(&mut model)?;
    validate::check_param_signs::<D, M>(&model)?;
    initial_simulation(model, config)
}

/// Refuse to resume from the checkpoint at `path` (restored as `sim`) a run whose
/// configuration changed what the checkpoint fixes: the refinement depth, the block
/// size and the level-0 grid (a resumed run keeps the checkpoint's mesh and stepping
/// options).
fn check_resume<const D: usize, M: Model<D>>(
    config: &RunConfig,
    sim: &Simulation<D, M>,
    path: &Path,
) -> Result<(), RunError> {
    let mut e = Vec::new();
    let had = sim.regrid.map_or(0, |p| p.max_level);
    if had != config.mesh.max_level {
        e.push(format!(
            "mesh.max_level is {} but the checkpoint was written with {had}",
            config.mesh.max_level
        ));
    }
    let forest = sim.forest();
    let n = forest.layout().n;
    if n != config.mesh.block_cells {
        e.push(format!(
            "mesh.block_cells is {} but the checkpoint was written with {n}",
            config.mesh.block_cells
        ));
    }
    let cells: Vec<usize> = forest.roots().iter().map(|r| r * n).collect();
    if cells != config.domain.base_cells {
        e.push(format!(
            "domain.base_cells is {:?} but the checkpoint was written with {cells:?}",
            config.domain.base_cells
        ));
    }
    if e.is_empty() {
        return Ok(());
    }
    Err(RunError::Config(ConfigError(vec![format!(
        "--resume {}: {}; a resumed run keeps the checkpoint's mesh: restore the setting, \
         or start a new run without --resume",
        path.display(),
        e.join("; ")
    )])))
}

/// Run `model` as `config` says, writing into `out_dir`; resume from `resume` (a
/// checkpoint of a run of the same model and kind: with flow if and only if `config`
/// has a `[flow]` section) if given. Without a `[flow]` section the model evolves
/// alone; with one (2D) it is coupled to incompressible flow, and the frames add the
/// cell-centred velocity `u` and the pressure `p`, the CSV series the flow's columns
/// ([`crate::io::csv::FLOW_COLUMNS`]), the checkpoint the flow's section.
/// `progress` is called after every step.
pub fn run<const D: usize, M: Model<D> + 'static>(
    model: M,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    progress: impl FnMut(&Progress),
) -> Result<RunSummary, RunError>
where
    Dim<D>: Coupling<D>,
{
    run_with(model, config, out_dir, resume, progress, &mut [])
}

/// [`run`] with extra CSV columns (see [`schedule`](mod@schedule)).
pub fn run_with<const D: usize, M: Model<D> + 'static>(
    model: M,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    progress: impl FnMut(&Progress),
    columns: &mut [&mut dyn Columns<D>],
) -> Result<RunSummary, RunError>
where
    Dim<D>: Coupling<D>,
{
    run_controlled(model, config, out_dir, resume, progress, columns, None)
}

/// [`run_with`] that stops when `stop` is set (e.g. by a SIGINT or SIGTERM handler):
/// the step under way finishes, the checkpoint is written and the run ends with
/// [`RunError::Interrupted`] naming it; resuming from it continues the same series.
pub fn run_controlled<const D: usize, M: Model<D> + 'static>(
    model: M,
    config: &RunConfig,
    out_dir: &Path,
    resume: Option<&Path>,
    progress: impl FnMut(&Progress),
    columns: &mut [&mut dyn Columns<D>],
    stop: Option<&AtomicBool>,
) -> Result<RunSummary, RunError>
where
    Dim<D>: Coupling<D>,
{
    let (model, mut wetting) = configured(model, config)?;
    let mut providers = providers(columns, &mut wetting);
    let mut stepper: Box<dyn Stepper<D>> = match (&config.flow, resume) {
        (None, Some(p)) => {
            let sim = checkpoint::read::<D, M>(model, p)?;
            check_resume(config, &sim, p)?;
            Box::new(sim)
        }
        (None, None) => Box::new(initial_simulation::<D, M>(model, config)?),
        (Some(_), _) => <Dim<D> as Coupling<D>>::coupled(model, config, resume, None)?,
    };
    let plan = plan_of(config);
    schedule::schedule(
        &mut *stepper,
        &plan,
        out_dir,
        resume.is_some(),
        progress,
        &mut providers,
        stop,
    )
}

/// `model` with the configuration's parameters, after the configuration is validated
/// and the parameters' signs checked, and the columns its `[wetting]` section asks
/// for.
fn configured<const D: usize, M: Model<D>>(
    model: M,
    config: &RunConfig,
) -> Result<(M, Option<Box<dyn Columns<D>>>), RunError>
where
    Dim<D>: Coupling<D>,
{
    config.validate(model.info(), D)?;
    let mut model = model;
    config.apply_params::<D, M>(&mut model)?;
    validate::check_param_signs::<D, M>(&model)?;
    let wetting = <Dim<D> as Coupling<D>>::wetting_columns(&model, config)?;
    Ok((model, wetting))
}

/// The column providers of a run: the caller's `columns`, then the wetting columns.
fn providers<'a, const D: usize>(
    columns: &'a mut [&mut dyn Columns<D>],
    wetting: &'a mut Option<Box<dyn Columns<D>>>,
) -> Vec<&'a mut dyn Columns<D>> {
    let mut all: Vec<&mut dyn Columns<D>> = Vec::with_capacity(columns.len() + 1);
    for c in columns.iter_mut() {
        all.push(&mut **c);
    }
    if let Some(w) = wetting.as_mut() {
        all.push(w.as_mut());
    }
    all
}

/// The schedule a configuration asks for.
fn plan_of(config: &RunConfig) -> Schedule {
    Schedule {
        t_end: config.time.t_end,
        max_steps: config.time.max_steps.unwrap_or(u64::MAX),
        output: config.output.clone(),
    }
}
