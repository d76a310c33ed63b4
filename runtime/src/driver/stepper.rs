//! The stepper: what the schedule loop ([`super::schedule`]) needs of a simulation —
//! one step of at most a given Δt with its report, the clock, the state for frames
//! and column providers, its own CSV columns, its own VTU cell arrays and its
//! checkpoint bytes. Implemented by the phase-field [`Simulation`] (any dimension) and
//! by the flow-coupled [`CoupledSimulation`] (2D), which composes the phase-field step
//! through [`Simulation::advance_by`].

use super::RunError;
use crate::flow::coupled::CoupledSimulation;
use crate::io::checkpoint;
use crate::io::csv::{
    flow_descriptions, totals_columns, totals_descriptions, totals_values, ColumnInfo, Value,
    FLOW_COLUMNS,
};
use crate::mesh::{BlockData, Forest};
use crate::model::Model;
use crate::solver::Simulation;
use std::time::Instant;

/// Wall-clock seconds spent in each phase of steps (`std::time::Instant`; reported,
/// never compared). A run without flow counts its whole step (model kernels and
/// regridding) as `model`.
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
    /// VTK, CSV and checkpoint output (the schedule loop's; 0 in a step report).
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

    /// Add `other` phase by phase.
    pub fn add(&mut self, other: &PhaseSeconds) {
        self.timestep += other.timestep;
        self.advection += other.advection;
        self.model += other.model;
        self.forcing += other.forcing;
        self.viscous += other.viscous;
        self.pressure += other.pressure;
        self.regrid += other.regrid;
        self.output += other.output;
    }
}

/// The Krylov solves of one coupled step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSolves {
    /// The finest leaf level present during the step (before its regrid).
    pub finest_level: u8,
    /// Iterations of the viscous solve.
    pub viscous_iterations: usize,
    /// Iterations of the pressure solve.
    pub pressure_iterations: usize,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// The Δt taken.
    pub dt: f64,
    /// The name of the Δt limit that bound it, for steppers that weigh several
    /// (`None`: the stepper's one stable step, or a fixed Δt).
    pub binding: Option<&'static str>,
    /// Timings per phase.
    pub seconds: PhaseSeconds,
    /// The linear solves, for steppers that make them.
    pub solves: Option<StepSolves>,
}

impl StepReport {
    /// The report of a phase-field step of `dt` begun at `clock`: one stable step,
    /// its whole wall time the model's.
    pub fn of_model(dt: f64, clock: Instant) -> Self {
        StepReport {
            dt,
            binding: None,
            seconds: PhaseSeconds {
                model: clock.elapsed().as_secs_f64(),
                ..PhaseSeconds::default()
            },
            solves: None,
        }
    }
}

/// A cell array of a VTU frame beyond the model fields (leaf cells in forest order).
#[derive(Clone, Debug, PartialEq)]
pub struct CellValues {
    /// Array name.
    pub name: &'static str,
    /// Components per cell (3 for vectors).
    pub components: usize,
    /// `components` values per cell.
    pub values: Vec<f64>,
}

/// A simulation the schedule loop can drive.
///
/// The model fields live on the stepper's block forest ([`Stepper::forest`],
/// [`Stepper::blocks`]); what a stepper holds beyond them (a flow's velocity and
/// pressure) reaches the outputs through its own CSV columns ([`Stepper::columns`],
/// [`Stepper::row`]), cell arrays ([`Stepper::cell_arrays`]) and checkpoint bytes
/// ([`Stepper::checkpoint`]).
pub trait Stepper<const D: usize> {
    /// The model (metadata, parameters, kernels).
    fn model(&self) -> &dyn Model<D>;
    /// The forest of the model fields.
    fn forest(&self) -> &Forest<D>;
    /// The model fields, one block per leaf in forest order (interiors are the
    /// state; ghosts are scratch).
    fn blocks(&self) -> &[BlockData<D>];
    /// Time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn step_count(&self) -> u64;
    /// Leaf cells.
    fn cell_count(&self) -> usize;
    /// Take one step of at most `dt_limit` (it binds when smaller than the
    /// stepper's own limits), regridding as the stepper's schedule says; every
    /// non-finite value stops it with an error naming field, cell and time.
    fn step(&mut self, dt_limit: f64) -> Result<StepReport, RunError>;
    /// Set the clock to `time` (the loop lands a step that ended within round-off of
    /// a frame time on it), keeping the step count and the last Δt.
    fn snap_clock(&mut self, time: f64);
    /// The stepper's CSV column names.
    fn columns(&self) -> Vec<String>;
    /// Their units and meanings, in [`Stepper::columns`] order.
    fn column_info(&self) -> Vec<ColumnInfo>;
    /// Its values now, in [`Stepper::columns`] order; `last` is the report of the
    /// step just taken (none before the first step of a run).
    fn row(&self, last: Option<&StepReport>) -> Vec<Value>;
    /// The cell arrays of a frame beyond the model fields.
    fn cell_arrays(&self) -> Vec<CellValues>;
    /// The checkpoint bytes of the whole state ([`crate::io::checkpoint`]).
    fn checkpoint(&self) -> Vec<u8>;

    /// Whether this process writes the run's files and evaluates its column
    /// providers: every process of a serial run; of a run split over ranks only the
    /// writing rank, the others taking part in the collectives alone.
    fn writes_output(&self) -> bool {
        true
    }
    /// Make what the outputs read current: [`Stepper::row`] always, and
    /// [`Stepper::blocks`] and [`Stepper::checkpoint`] when `whole_field`; the
    /// schedule calls it on every process before the rows and checkpoints of a step,
    /// and before its frames where there are no [`Stepper::frame_piece`]s, asking
    /// for the whole field only where a checkpoint, a column provider or such a frame
    /// reads it. A run split over ranks computes its totals and, for the whole field,
    /// gathers its blocks onto the writing rank here (a collective).
    fn prepare_output(&mut self, whole_field: bool) {
        let _ = whole_field;
    }
    /// The writing process's `value` on every process (a broadcast where the run is
    /// split over ranks), for the schedule's decisions that must agree: whether a
    /// series continues, whether to stop, the number of the next frame.
    fn writer_value(&self, value: u64) -> u64 {
        value
    }
    /// Whether `ok` holds on every process (an all-reduce where the run is split
    /// over ranks): whether every process wrote its output.
    fn all_agree(&self, ok: bool) -> bool {
        ok
    }
    /// This process's piece of a frame where the run is split over ranks (each
    /// process writes one `.vtu` of its leaves, the writer the `.pvtu` naming
    /// them); `None` (the default) for one `.vtu` of the whole forest from
    /// [`Stepper::blocks`] and [`Stepper::cell_arrays`], written by the writer.
    fn frame_piece(&self) -> Option<FramePiece<'_, D>> {
        None
    }
}

/// One process's piece of a frame of a run split over ranks.
pub struct FramePiece<'a, const D: usize> {
    /// This process's rank.
    pub rank: usize,
    /// The number of ranks (and pieces).
    pub ranks: usize,
    /// Its leaves, a contiguous range of the forest's.
    pub leaves: std::ops::Range<usize>,
    /// Their blocks, one per leaf.
    pub blocks: &'a [BlockData<D>],
    /// Its cell arrays beyond the model fields, over its leaves' cells.
    pub cell_arrays: Vec<CellValues>,
}

/// The deepest level a simulation's refinement policy allows (0 without one): the
/// totals' `cells_level_<l>` columns.
fn max_level<const D: usize, M: Model<D>>(sim: &Simulation<D, M>) -> u8 {
    sim.regrid.map_or(0, |p| p.max_level)
}

impl<const D: usize, M: Model<D>> Stepper<D> for Simulation<D, M> {
    fn model(&self) -> &dyn Model<D> {
        &self.model
    }
    fn forest(&self) -> &Forest<D> {
        Simulation::forest(self)
    }
    fn blocks(&self) -> &[BlockData<D>] {
        Simulation::blocks(self)
    }
    fn time(&self) -> f64 {
        Simulation::time(self)
    }
    fn step_count(&self) -> u64 {
        Simulation::step_count(self)
    }
    fn cell_count(&self) -> usize {
        Simulation::cell_count(self)
    }
    fn step(&mut self, dt_limit: f64) -> Result<StepReport, RunError> {
        let clock = Instant::now();
        let dt = self.advance(dt_limit)?;
        Ok(StepReport::of_model(dt, clock))
    }
    fn snap_clock(&mut self, time: f64) {
        let (step, dt) = (self.step_count(), self.last_dt());
        self.set_clock(time, step, dt);
    }
    fn columns(&self) -> Vec<String> {
        totals_columns(self.model.info(), max_level(self))
    }
    fn column_info(&self) -> Vec<ColumnInfo> {
        let geometry = Simulation::forest(self).domain().geometry;
        totals_descriptions(self.model.info(), max_level(self), geometry)
    }
    fn row(&self, _last: Option<&StepReport>) -> Vec<Value> {
        totals_values(&self.totals(), max_level(self) as usize + 1)
    }
    fn cell_arrays(&self) -> Vec<CellValues> {
        Vec::new()
    }
    fn checkpoint(&self) -> Vec<u8> {
        checkpoint::to_bytes(self)
    }
}

impl<M: Model<2>> Stepper<2> for CoupledSimulation<M> {
    fn model(&self) -> &dyn Model<2> {
        &self.phase().model
    }
    fn forest(&self) -> &Forest<2> {
        self.phase().forest()
    }
    fn blocks(&self) -> &[BlockData<2>] {
        self.phase().blocks()
    }
    fn time(&self) -> f64 {
        CoupledSimulation::time(self)
    }
    fn step_count(&self) -> u64 {
        self.phase().step_count()
    }
    fn cell_count(&self) -> usize {
        self.phase().cell_count()
    }
    fn step(&mut self, dt_limit: f64) -> Result<StepReport, RunError> {
        let finest_level = self
            .phase()
            .forest()
            .leaves()
            .iter()
            .map(|k| k.level)
            .max()
            .unwrap_or(0);
        let report = self.step_limited(dt_limit)?;
        self.check_pressure()?;
        let s = &report.seconds;
        Ok(StepReport {
            dt: report.dt,
            binding: Some(report.binding.name()),
            seconds: PhaseSeconds {
                timestep: s.timestep,
                advection: s.advection,
                model: s.model,
                forcing: s.forcing,
                viscous: s.viscous,
                pressure: s.pressure,
                regrid: s.regrid,
                output: 0.0,
            },
            solves: Some(StepSolves {
                finest_level,
                viscous_iterations: report.flow.viscous.iterations,
                pressure_iterations: report.flow.pressure.iterations,
            }),
        })
    }
    fn snap_clock(&mut self, time: f64) {
        self.phase_mut().snap_clock(time);
    }
    fn columns(&self) -> Vec<String> {
        let mut cols = self.phase().columns();
        cols.extend(FLOW_COLUMNS.iter().map(|c| c.to_string()));
        cols
    }
    fn column_info(&self) -> Vec<ColumnInfo> {
        let mut cols = self.phase().column_info();
        cols.extend(flow_descriptions(self.phase().forest().domain().geometry));
        cols
    }
    fn row(&self, last: Option<&StepReport>) -> Vec<Value> {
        let mut row = self.phase().row(last);
        let solves = last.and_then(|r| r.solves);
        row.extend([
            Value::Real(self.kinetic_energy()),
            Value::Real(self.max_velocity()),
            Value::Real(self.divergence_norm()),
            Value::Count(solves.map_or(0, |s| s.viscous_iterations as u64)),
            Value::Count(solves.map_or(0, |s| s.pressure_iterations as u64)),
        ]);
        row
    }
    fn cell_arrays(&self) -> Vec<CellValues> {
        vec![
            CellValues {
                name: "u",
                components: 3,
                values: self.cell_velocity(),
            },
            CellValues {
                name: "p",
                components: 1,
                values: self.pressure().to_vec(),
            },
        ]
    }
    fn checkpoint(&self) -> Vec<u8> {
        checkpoint::to_bytes_coupled(self)
    }
}
