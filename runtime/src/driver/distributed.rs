//! A configured run split over the ranks of an MPI communicator (feature `mpi`):
//! the phase-field step of [`DistributedSimulation`] driven by the one
//! [`schedule`](super::schedule()) loop. Every rank builds the run the serial
//! [`run`](super::run) builds (the validated configuration, the initial state or the
//! checkpoint) and keeps the blocks of its contiguous Morton range of leaves
//! ([`Partition::by_cells`]). Before each checkpoint, and each row when column
//! providers read the field, the owned blocks are gathered onto rank 0, which
//! writes them, and the totals are the Morton-ordered sums, so the CSV series and the checkpoint are the serial run's byte for byte,
//! whatever the number of ranks: a checkpoint stores the global Morton order, not
//! the rank layout, and any number of ranks resumes from it. Each rank writes its
//! piece of a frame (its leaves' `.vtu`), rank 0 the `.pvtu` naming them; the
//! pieces in order hold the serial frame's cells and values.
//!
//! A run with a `[flow]` section is split differently: every rank holds and steps the
//! whole coupled state, as the serial run does, and only the flow's two Krylov solves
//! are split over the ranks ([`SplitSolves`], the serial multicolour solves bit for
//! bit), the iterates gathered onto every rank after each ([`ReplicatedStepper`]).
//! Every rank then computes the same bits, so the writer's files are the serial
//! run's. The phase field, the forcing, the advection, the assembly and the regrids
//! of such a run are not split yet: they cost every rank the whole run's work.

use super::schedule::{schedule, Columns, Progress, RunSummary};
use super::stepper::{CellValues, FramePiece, StepReport, Stepper};
use super::RunError;
use super::{
    check_resume, configured, initial_simulation, plan_of, providers, Coupling, Dim, RunConfig,
};
use crate::distributed::{any_rank, DistributedSimulation};
use crate::flow::distributed::SplitSolves;
use crate::io::checkpoint::{self, PhaseState};
use crate::io::csv::{totals_columns, totals_descriptions, totals_values, ColumnInfo, Value};
use crate::mesh::{BlockData, Forest, Partition};
use crate::model::Model;
use crate::solver::Totals;
use mpi::traits::{Communicator, Root};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// The rank that writes the files of a split run.
pub const WRITER: usize = 0;

/// The writing rank's `value` on every rank of `comm` (a broadcast).
fn writer_value<C: Communicator>(comm: &C, value: u64) -> u64 {
    let mut v = value;
    comm.process_at_rank(WRITER as i32).broadcast_into(&mut v);
    v
}

/// The [`Stepper`] of one rank of a phase-field run split over `comm`'s ranks (see
/// the module documentation). Its [`Stepper::forest`] is the whole forest on every
/// rank; its [`Stepper::blocks`] are the whole field on the writing rank as of the
/// last [`Stepper::prepare_output`] that asked for it, and empty elsewhere.
pub struct RankStepper<'c, C: Communicator, const D: usize, M: Model<D>> {
    comm: &'c C,
    sim: DistributedSimulation<D, M>,
    /// Every leaf's block on the writer at the last output, none elsewhere.
    whole: Vec<BlockData<D>>,
    /// The totals at the last output.
    totals: Option<Totals>,
}

impl<'c, C: Communicator, const D: usize, M: Model<D>> RankStepper<'c, C, D, M> {
    /// The stepper of this rank of `sim`.
    pub fn new(comm: &'c C, sim: DistributedSimulation<D, M>) -> Self {
        RankStepper {
            comm,
            sim,
            whole: Vec::new(),
            totals: None,
        }
    }

    /// The split simulation.
    pub fn simulation(&self) -> &DistributedSimulation<D, M> {
        &self.sim
    }

    fn is_writer(&self) -> bool {
        self.comm.rank() as usize == WRITER
    }

    fn max_level(&self) -> u8 {
        self.sim.regrid.map_or(0, |p| p.max_level)
    }
}

impl<C: Communicator, const D: usize, M: Model<D>> Stepper<D> for RankStepper<'_, C, D, M> {
    fn model(&self) -> &dyn Model<D> {
        &self.sim.model
    }
    fn forest(&self) -> &Forest<D> {
        self.sim.rank_forest().forest()
    }
    fn blocks(&self) -> &[BlockData<D>] {
        &self.whole
    }
    fn time(&self) -> f64 {
        self.sim.time()
    }
    fn step_count(&self) -> u64 {
        self.sim.step_count()
    }
    fn cell_count(&self) -> usize {
        let forest = self.forest();
        forest.len() * forest.layout().interior_cells()
    }
    fn step(&mut self, dt_limit: f64) -> Result<StepReport, RunError> {
        let clock = Instant::now();
        let dt = self.sim.advance(self.comm, dt_limit)?;
        // The gathered field is stale from here to the next output.
        self.whole.clear();
        self.totals = None;
        Ok(StepReport::of_model(dt, clock))
    }
    fn snap_clock(&mut self, time: f64) {
        self.sim.snap_clock(time);
    }
    fn columns(&self) -> Vec<String> {
        totals_columns(self.sim.model.info(), self.max_level())
    }
    fn column_info(&self) -> Vec<ColumnInfo> {
        let geometry = self.forest().domain().geometry;
        totals_descriptions(self.sim.model.info(), self.max_level(), geometry)
    }
    fn row(&self, _last: Option<&StepReport>) -> Vec<Value> {
        let totals = self
            .totals
            .as_ref()
            .expect("the schedule prepares the output before a row");
        totals_values(totals, self.max_level() as usize + 1)
    }
    fn cell_arrays(&self) -> Vec<CellValues> {
        Vec::new()
    }
    fn checkpoint(&self) -> Vec<u8> {
        assert_eq!(
            self.whole.len(),
            self.forest().len(),
            "the schedule prepares the output on the writer before a checkpoint"
        );
        checkpoint::state_to_bytes(&PhaseState {
            info: self.sim.model.info(),
            forest: self.forest(),
            blocks: &self.whole,
            options: &self.sim.options,
            regrid: self.sim.regrid,
            time: self.sim.time(),
            step: self.sim.step_count(),
            last_dt: self.sim.last_dt(),
            cached_dt: self.sim.cached_dt(),
        })
    }
    fn writes_output(&self) -> bool {
        self.is_writer()
    }
    fn prepare_output(&mut self, whole_field: bool) {
        self.totals = Some(self.sim.totals(self.comm));
        self.whole = if whole_field {
            self.sim.gather_on(self.comm, WRITER).unwrap_or_default()
        } else {
            Vec::new()
        };
    }
    fn writer_value(&self, value: u64) -> u64 {
        writer_value(self.comm, value)
    }
    fn all_agree(&self, ok: bool) -> bool {
        !any_rank(self.comm, !ok)
    }
    fn frame_piece(&self) -> Option<FramePiece<'_, D>> {
        let rf = self.sim.rank_forest();
        Some(FramePiece {
            rank: rf.rank(),
            ranks: rf.partition().parts(),
            leaves: rf.owned(),
            blocks: self.sim.blocks(),
            cell_arrays: Vec::new(),
        })
    }
}

/// `result` on every rank of `comm` once each rank knows whether all succeeded (a
/// collective): the rank's own error, or on a rank that succeeded where another
/// failed an error saying so. The steps before the first collective of a run that
/// read files (a checkpoint each rank reads) meet here, so that one rank's failure
/// stops every rank instead of leaving the others waiting.
pub fn on_every_rank<C: Communicator, T>(
    comm: &C,
    result: Result<T, RunError>,
) -> Result<T, RunError> {
    let failed = any_rank(comm, result.is_err());
    match result {
        Err(e) => Err(e),
        Ok(_) if failed => Err(RunError::Io(format!(
            "rank {}: another rank could not start the run (its error is on its stderr)",
            comm.rank()
        ))),
        Ok(v) => Ok(v),
    }
}

/// The [`Stepper`] of one rank of a coupled run whose flow solves are split over the
/// ranks (see the module documentation): the whole serial stepper on every rank,
/// rank [`WRITER`] writing and deciding.
pub struct ReplicatedStepper<'c, C: Communicator, const D: usize> {
    comm: &'c C,
    whole: Box<dyn Stepper<D>>,
}

impl<'c, C: Communicator, const D: usize> ReplicatedStepper<'c, C, D> {
    /// The stepper of this rank; `whole` is the same serial stepper on every rank.
    pub fn new(comm: &'c C, whole: Box<dyn Stepper<D>>) -> Self {
        Self { comm, whole }
    }
}

impl<C: Communicator, const D: usize> Stepper<D> for ReplicatedStepper<'_, C, D> {
    fn model(&self) -> &dyn Model<D> {
        self.whole.model()
    }
    fn forest(&self) -> &Forest<D> {
        self.whole.forest()
    }
    fn blocks(&self) -> &[BlockData<D>] {
        self.whole.blocks()
    }
    fn time(&self) -> f64 {
        self.whole.time()
    }
    fn step_count(&self) -> u64 {
        self.whole.step_count()
    }
    fn cell_count(&self) -> usize {
        self.whole.cell_count()
    }
    fn step(&mut self, dt_limit: f64) -> Result<StepReport, RunError> {
        self.whole.step(dt_limit)
    }
    fn snap_clock(&mut self, time: f64) {
        self.whole.snap_clock(time);
    }
    fn columns(&self) -> Vec<String> {
        self.whole.columns()
    }
    fn column_info(&self) -> Vec<ColumnInfo> {
        self.whole.column_info()
    }
    fn row(&self, last: Option<&StepReport>) -> Vec<Value> {
        self.whole.row(last)
    }
    fn cell_arrays(&self) -> Vec<CellValues> {
        self.whole.cell_arrays()
    }
    fn checkpoint(&self) -> Vec<u8> {
        self.whole.checkpoint()
    }
    fn writes_output(&self) -> bool {
        self.comm.rank() as usize == WRITER
    }
    fn prepare_output(&mut self, whole_field: bool) {
        self.whole.prepare_output(whole_field);
    }
    fn writer_value(&self, value: u64) -> u64 {
        writer_value(self.comm, value)
    }
    fn all_agree(&self, ok: bool) -> bool {
        !any_rank(self.comm, !ok)
    }
}

/// [`run_controlled`](super::run_controlled) on the ranks of `comm` (a collective:
/// every rank calls it with the same arguments): the run the serial driver builds,
/// split by cells over the ranks and driven by the schedule, rank 0 writing. The
/// progress callback and `stop` are called and read on every rank; the writer's
/// `stop` decides. A configuration with a `[flow]` section runs whole on every rank
/// with its flow solves split ([`ReplicatedStepper`]); it needs the multicolour
/// smoother, the one the split solves equal.
#[allow(clippy::too_many_arguments)]
pub fn run_split<C: Communicator, const D: usize, M: Model<D> + 'static>(
    comm: &C,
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
    let mut stepper: Box<dyn Stepper<D> + '_> = if config.flow.is_some() {
        // A collective (the solves' communicator is a duplicate of `comm`).
        let solves = Box::new(SplitSolves::new(comm));
        let whole = on_every_rank(
            comm,
            <Dim<D> as Coupling<D>>::coupled(model, config, resume, Some(solves)),
        )?;
        Box::new(ReplicatedStepper::new(comm, whole))
    } else {
        Box::new(rank_stepper(comm, model, config, resume)?)
    };
    schedule(
        &mut *stepper,
        &plan_of(config),
        out_dir,
        resume.is_some(),
        progress,
        &mut providers,
        stop,
    )
}

/// The [`RankStepper`] of this rank of a run without flow: the serial driver's
/// initial state or checkpoint, split by cells (a collective).
fn rank_stepper<'c, C: Communicator, const D: usize, M: Model<D> + 'static>(
    comm: &'c C,
    model: M,
    config: &RunConfig,
    resume: Option<&Path>,
) -> Result<RankStepper<'c, C, D, M>, RunError>
where
    Dim<D>: Coupling<D>,
{
    let whole = on_every_rank(
        comm,
        match resume {
            Some(p) => checkpoint::read::<D, M>(model, p)
                .map_err(RunError::from)
                .and_then(|sim| check_resume(config, &sim, p).map(|()| sim)),
            None => initial_simulation::<D, M>(model, config),
        },
    )?;
    let partition = Partition::by_cells(whole.forest(), comm.size() as usize);
    let sim = DistributedSimulation::from_serial(comm, whole, partition)?;
    Ok(RankStepper::new(comm, sim))
}
