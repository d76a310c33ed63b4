//! The explicit phase-field step `∂ψ/∂t = R(ψ, t)` on one rank's blocks: the serial
//! integrator ([`step`]) and right-hand side (`rates_on`, the operators of
//! [`Simulation`](crate::solver::Simulation)) on the owned leaves, with the ghosts of
//! every stage filled across ranks ([`DistributedGhosts`]) and, on a coarse–fine
//! face whose fine side lies on another rank, the fine face fluxes `A F·n` sent to
//! the coarse block's owner before it refluxes: the coarse flux is the same sum
//! `Σ_f A_f F_f·n` of the same values added in the same order, so the update — and
//! with it `Σ V ψ` of a conserved field — equals the serial one bit for bit. The
//! stable Δt is `cfl · 2/λ` of the global maximum of the stiffness bound (exact),
//! the totals are Morton-ordered sums ([`ordered_sum`](super::ordered_sum)), and the non-finite and
//! domain checks find the serial run's first cell. A regrid runs the serial
//! decision and transfer on the field gathered onto rank 0, which broadcasts the
//! new leaves and scatters the blocks by the new partition ([`RepartitionRule`]).

use super::reduce::{any_rank, global_max};
use super::{
    distributed_total_energy, distributed_volume_sum, first_non_finite, send_and_receive, tags,
    DistributedGhosts, RankForest,
};
use crate::mesh::{
    cell_weights, BlockData, BlockId, BlockKey, Forest, IVec, Parity, Partition, RepartitionRule,
};
use crate::model::{FieldKind, Model, Point};
use crate::solver::integrate::{dt_of_stiffness, max_stiffness, step, Stages};
use crate::solver::operators::{
    even_components, face_roles, rates_on, Exchange, FaceRole, FluxLink, Source, Workspace,
    MAX_FIELDS,
};
use crate::solver::simulation::regridded;
use crate::solver::{RegridPolicy, Simulation, SolverError, StepOptions, Totals};
use mpi::datatype::PartitionMut;
use mpi::traits::{Communicator, CommunicatorCollectives, Root};
use mpi::Count;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The fine face fluxes exchanged with one peer, in message order: `(flux array,
/// index in it)` — owned slots when sending, foreign slots `j` when receiving.
#[derive(Clone, Debug, PartialEq)]
struct FluxMessage {
    peer: usize,
    faces: Vec<(usize, usize)>,
}

/// The fine-flux messages of one rank. Both sides list a pair's faces by filtering
/// the one global order of [`FluxLink`]s (coarse–fine face, field, fine face), so
/// the sender's and the receiver's lists agree without a handshake.
#[derive(Clone, Debug, Default, PartialEq)]
struct FineFluxes {
    sends: Vec<FluxMessage>,
    receives: Vec<FluxMessage>,
}

impl FineFluxes {
    fn new<const D: usize>(rf: &RankForest<D>, ws: &Workspace<D>) -> Self {
        let owned = rf.owned().len();
        let group = |links: &[FluxLink], slot: &dyn Fn(usize) -> usize| {
            let mut by_peer: BTreeMap<usize, Vec<(usize, usize)>> = BTreeMap::new();
            for l in links {
                by_peer
                    .entry(rf.partition().owner(l.foreign_leaf))
                    .or_default()
                    .push((slot(l.slot), l.index));
            }
            by_peer
                .into_iter()
                .map(|(peer, faces)| FluxMessage { peer, faces })
                .collect()
        };
        FineFluxes {
            sends: group(&ws.flux_sends, &|s| s),
            receives: group(&ws.flux_reads, &|s| s - owned),
        }
    }
}

/// The exchanges of one right-hand side on this rank (see [`Exchange`]).
struct RankExchange<'a, C, const D: usize> {
    comm: &'a C,
    ghosts: &'a mut DistributedGhosts<D>,
    fluxes: &'a FineFluxes,
}

impl<C: Communicator, const D: usize> Exchange<D> for RankExchange<'_, C, D> {
    fn halo(&mut self, data: &[BlockData<D>], comps: &[(usize, Parity)]) -> &[BlockData<D>] {
        self.ghosts.exchange(self.comm, data, comps);
        self.ghosts.halo()
    }

    fn fine_fluxes(&mut self, own: &[&[f64]], foreign: &mut [Vec<f64>]) {
        let packed: Vec<Vec<f64>> = self
            .fluxes
            .sends
            .iter()
            .map(|m| m.faces.iter().map(|&(s, i)| own[s][i]).collect())
            .collect();
        let mut received: Vec<Vec<f64>> = self
            .fluxes
            .receives
            .iter()
            .map(|m| vec![0.0; m.faces.len()])
            .collect();
        send_and_receive(
            self.comm,
            self.fluxes
                .sends
                .iter()
                .map(|m| m.peer)
                .zip(packed.iter().map(Vec::as_slice)),
            self.fluxes
                .receives
                .iter()
                .map(|m| m.peer)
                .zip(received.iter_mut().map(Vec::as_mut_slice)),
            tags::FINE_FLUXES,
        );
        for (buf, m) in received.iter().zip(&self.fluxes.receives) {
            for (&v, &(j, i)) in buf.iter().zip(&m.faces) {
                foreign[j][i] = v;
            }
        }
    }
}

/// A phase-field run of model `M` on one rank's part of a partitioned forest: the
/// state of the owned leaves, stepped as [`Simulation`](crate::solver::Simulation)
/// steps the whole forest (see the module documentation). Every method taking a
/// communicator is a collective: every rank calls it, in the same order.
pub struct DistributedSimulation<const D: usize, M: Model<D>> {
    /// The model.
    pub model: M,
    rf: RankForest<D>,
    blocks: Vec<BlockData<D>>,
    time: f64,
    step: u64,
    dt: f64,
    /// The automatic Δt last computed, reused for `dt_every` steps.
    dt_auto: Option<f64>,
    /// Stepping options (the same on every rank).
    pub options: StepOptions,
    /// Refinement policy (used when `options.regrid_every > 0`).
    pub regrid: Option<RegridPolicy>,
    /// When a regrid is followed by a repartition.
    pub repartition: RepartitionRule,
    source: Option<Arc<Source<D>>>,
    ws: Workspace<D>,
    stages: Stages<D>,
    ghosts: DistributedGhosts<D>,
    fluxes: FineFluxes,
    /// The face roles of every leaf (the energy partials read the owned ones).
    roles: Vec<[FaceRole; 12]>,
}

/// Every leaf's block (`ncomp` components, ghosts included) in leaf order on rank
/// `root` (`None` elsewhere), from each rank's owned blocks.
fn gather_blocks_on<C: Communicator, const D: usize>(
    comm: &C,
    rf: &RankForest<D>,
    blocks: &[BlockData<D>],
    ncomp: usize,
    root: usize,
) -> Option<Vec<BlockData<D>>> {
    let layout = rf.forest().layout();
    let per_block = ncomp * layout.cells_with_ghosts();
    let count = |r: &std::ops::Range<usize>| {
        Count::try_from(r.len() * per_block).expect("a rank's data fit an MPI count")
    };
    let ranges = rf.partition().ranges();
    let counts: Vec<Count> = ranges.iter().map(count).collect();
    let displs: Vec<Count> = ranges.iter().map(|r| count(&(0..r.start))).collect();
    let mine: Vec<f64> = blocks
        .iter()
        .flat_map(|b| b.as_slice().iter().copied())
        .collect();
    let receives = root == rf.rank();
    let mut all = vec![
        0.0;
        if receives {
            rf.forest().len() * per_block
        } else {
            0
        }
    ];
    let process = comm.process_at_rank(root as i32);
    if receives {
        let mut recv = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        process.gather_varcount_into_root(&mine[..], &mut recv);
    } else {
        process.gather_varcount_into(&mine[..]);
    }
    receives.then(|| {
        all.chunks_exact(per_block)
            .map(|values| {
                let mut b = BlockData::zeros(layout, ncomp);
                b.as_mut_slice().copy_from_slice(values);
                b
            })
            .collect()
    })
}

/// Each rank's blocks of `rf`'s owned leaves (`ncomp` components, ghosts
/// included) from `all`, one block per leaf on rank `root` (a collective; `all` is
/// read on `root` only).
fn scatter_blocks<C: Communicator, const D: usize>(
    comm: &C,
    root: usize,
    rf: &RankForest<D>,
    all: Option<&[BlockData<D>]>,
    ncomp: usize,
) -> Vec<BlockData<D>> {
    let layout = rf.forest().layout();
    let per_block = ncomp * layout.cells_with_ghosts();
    let mut mine = vec![0.0; rf.owned().len() * per_block];
    let process = comm.process_at_rank(root as i32);
    if rf.rank() == root {
        let all = all.expect("the root holds every block");
        let count = |r: &std::ops::Range<usize>| {
            Count::try_from(r.len() * per_block).expect("a rank's data fit an MPI count")
        };
        let ranges = rf.partition().ranges();
        let counts: Vec<Count> = ranges.iter().map(count).collect();
        let displs: Vec<Count> = ranges.iter().map(|r| count(&(0..r.start))).collect();
        let flat: Vec<f64> = all
            .iter()
            .flat_map(|b| b.as_slice().iter().copied())
            .collect();
        let send = mpi::datatype::Partition::new(&flat[..], &counts[..], &displs[..]);
        process.scatter_varcount_into_root(&send, &mut mine[..]);
    } else {
        process.scatter_varcount_into(&mut mine[..]);
    }
    mine.chunks_exact(per_block)
        .map(|values| {
            let mut b = BlockData::zeros(layout, ncomp);
            b.as_mut_slice().copy_from_slice(values);
            b
        })
        .collect()
}

impl<const D: usize, M: Model<D>> DistributedSimulation<D, M> {
    /// A run on this rank's part `rf` with one block of data per owned leaf (`n`
    /// components, the model's fields in order; interiors are the state). A
    /// collective; an invalid input on any rank is an error on every rank.
    pub fn new<C: Communicator>(
        comm: &C,
        model: M,
        rf: RankForest<D>,
        blocks: Vec<BlockData<D>>,
    ) -> Result<Self, SolverError> {
        let n = model.info().fields.len();
        let layout = rf.forest().layout();
        let local = if n > MAX_FIELDS {
            Some(format!("{n} fields, the solver holds at most {MAX_FIELDS}"))
        } else if blocks.len() != rf.owned().len() {
            Some(format!(
                "rank {}: {} blocks of data for {} owned leaves",
                rf.rank(),
                blocks.len(),
                rf.owned().len()
            ))
        } else {
            blocks
                .iter()
                .position(|b| b.ncomp() != n || b.layout() != layout)
                .map(|i| {
                    format!(
                        "rank {}: the block of leaf {} has {} components on {} cells per side; \
                         the model has {n} fields and the forest {} cells per side",
                        rf.rank(),
                        rf.owned().start + i,
                        blocks[i].ncomp(),
                        blocks[i].layout().n,
                        layout.n
                    )
                })
        };
        if any_rank(comm, local.is_some()) {
            return Err(SolverError::Invalid(local.unwrap_or_else(|| {
                format!("rank {}: invalid block data on another rank", rf.rank())
            })));
        }
        let ghosts = DistributedGhosts::new(comm, &rf);
        let ws =
            Workspace::for_leaves(rf.forest(), n, rf.owned(), ghosts.local_plan().plan.clone());
        let fluxes = FineFluxes::new(&rf, &ws);
        let stages = Stages::like(&blocks);
        let roles = face_roles(rf.forest());
        Ok(DistributedSimulation {
            model,
            rf,
            blocks,
            time: 0.0,
            step: 0,
            dt: 0.0,
            dt_auto: None,
            options: StepOptions::default(),
            regrid: None,
            repartition: RepartitionRule::default(),
            source: None,
            ws,
            stages,
            ghosts,
            fluxes,
            roles,
        })
    }

    /// The serial run `sim` split over the ranks of `comm` by `partition` (a
    /// collective; every rank passes the same whole run, e.g. built from the same
    /// configuration or read from the same checkpoint): each rank keeps its owned
    /// blocks, and the options, refinement policy, clock and cached Δt carry over,
    /// so the split run continues `sim` step for step. A source term is not carried
    /// over ([`Self::set_source`]).
    pub fn from_serial<C: Communicator>(
        comm: &C,
        sim: Simulation<D, M>,
        partition: Partition,
    ) -> Result<Self, SolverError> {
        let (options, regrid) = (sim.options, sim.regrid);
        let (time, step, dt, cached) =
            (sim.time(), sim.step_count(), sim.last_dt(), sim.cached_dt());
        let (model, forest, whole) = sim.into_parts();
        let rf = RankForest::new(comm, forest, partition)
            .map_err(|e| SolverError::Invalid(format!("split over ranks: {e}")))?;
        let owned = rf.owned_part(&whole);
        drop(whole);
        let mut split = Self::new(comm, model, rf, owned)?;
        split.options = options;
        split.regrid = regrid;
        split.time = time;
        split.step = step;
        split.dt = dt;
        split.dt_auto = cached;
        Ok(split)
    }

    /// Set the clock to `time`, keeping the step count and the last Δt (the
    /// schedule lands a step that ended within round-off of a frame time on it).
    pub fn snap_clock(&mut self, time: f64) {
        self.time = time;
    }

    /// The cached automatic Δt (checkpoints store it so restarts are bit for bit).
    pub fn cached_dt(&self) -> Option<f64> {
        self.dt_auto
    }

    /// Every leaf's block in leaf order on rank `root`, `None` on the others (a
    /// collective): the whole field where one rank writes it.
    pub fn gather_on<C: Communicator>(&self, comm: &C, root: usize) -> Option<Vec<BlockData<D>>> {
        gather_blocks_on(comm, &self.rf, &self.blocks, self.n_fields(), root)
    }

    /// Add a source term `s(x, t)` per field to the rates (manufactured solutions).
    pub fn set_source(&mut self, source: Arc<Source<D>>) {
        self.source = Some(source);
    }

    /// The forest, its partition and this rank.
    pub fn rank_forest(&self) -> &RankForest<D> {
        &self.rf
    }

    /// The owned leaves' field data, one block per owned leaf in leaf order
    /// (interiors are the state; ghosts are scratch).
    pub fn blocks(&self) -> &[BlockData<D>] {
        &self.blocks
    }

    /// Time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Last Δt (s).
    pub fn last_dt(&self) -> f64 {
        self.dt
    }

    /// The fine face fluxes (one per coarse–fine fine face and field) this rank
    /// receives per flux exchange for its coarse blocks' refluxing.
    pub fn received_fine_fluxes(&self) -> usize {
        self.fluxes.receives.iter().map(|m| m.faces.len()).sum()
    }

    /// Number of independent fields.
    pub fn n_fields(&self) -> usize {
        self.model.info().fields.len()
    }

    fn fill_state_ghosts<C: Communicator>(&mut self, comm: &C) {
        let n = self.n_fields();
        self.ghosts
            .fill(comm, &mut self.blocks, &even_components(n));
    }

    /// The Δt the next step will take (before clipping to an end time): the
    /// serial rule, with `λ_max` the maximum over every rank's leaves.
    pub fn next_dt<C: Communicator>(&mut self, comm: &C) -> Result<f64, SolverError> {
        if let Some(dt) = self.options.dt_fixed {
            return Ok(dt);
        }
        let every = self.options.dt_every.max(1);
        if let Some(dt) = self.dt_auto {
            if !self.step.is_multiple_of(every) {
                return Ok(dt);
            }
        }
        self.fill_state_ghosts(comm);
        let local = max_stiffness(
            &self.model,
            self.rf.forest(),
            &self.blocks,
            self.rf.owned().start,
        );
        let dt = dt_of_stiffness(global_max(comm, local), self.options.cfl)
            .unwrap_or(f64::INFINITY)
            .min(self.options.dt_max);
        self.dt_auto = Some(dt);
        Ok(dt)
    }

    /// Take one step of at most `dt_limit` (the automatic or fixed Δt of the
    /// options, clipped), then regrid if the options' schedule says so; returns
    /// the Δt taken.
    pub fn advance<C: Communicator>(
        &mut self,
        comm: &C,
        dt_limit: f64,
    ) -> Result<f64, SolverError> {
        let dt = self.next_dt(comm)?.min(dt_limit);
        self.integrate(comm, dt)?;
        if self.options.regrid_every > 0 && self.step.is_multiple_of(self.options.regrid_every) {
            self.regrid_now(comm)?;
        }
        Ok(dt)
    }

    /// Regrid now by the policy (no-op without one), as the serial run regrids:
    /// the ghosts filled across ranks, the owned blocks gathered onto rank 0, which
    /// runs the serial decision and transfer ([`regridded`]) on the whole forest and
    /// broadcasts the new leaves; the new forest is split by the partition inherited
    /// from the old one, or the balanced cut when the [`RepartitionRule`] says so,
    /// and rank 0 scatters each rank its part. Rank 0 holds the whole field while it
    /// regrids (memory `O(whole)` there, `O(whole/ranks)` elsewhere).
    pub fn regrid_now<C: Communicator>(&mut self, comm: &C) -> Result<(), SolverError> {
        const ROOT: usize = 0;
        let Some(policy) = self.regrid else {
            return Ok(());
        };
        self.fill_state_ghosts(comm);
        let old = self.rf.forest();
        let decided = self
            .gather_on(comm, ROOT)
            .map(|whole| regridded(self.model.info(), old, &whole, &policy));
        // `[changed, leaves, (level, coords…) per leaf]`, from rank 0.
        let root = comm.process_at_rank(ROOT as i32);
        let mut head = [0u64; 2];
        if let Some(d) = &decided {
            head = [
                u64::from(d.is_some()),
                d.as_ref().map_or(0, |(f, _)| f.len() as u64),
            ];
        }
        root.broadcast_into(&mut head[..]);
        if head[0] == 0 {
            return Ok(());
        }
        let mut keys = vec![0i64; head[1] as usize * (1 + D)];
        if let Some(Some((new, _))) = &decided {
            for (k, w) in new.leaves().iter().zip(keys.chunks_exact_mut(1 + D)) {
                w[0] = i64::from(k.level);
                w[1..].copy_from_slice(&k.coords.0);
            }
        }
        root.broadcast_into(&mut keys[..]);
        let (new, data) = match decided {
            Some(Some((new, data))) => (new, Some(data)),
            _ => {
                let leaves = keys
                    .chunks_exact(1 + D)
                    .map(|w| BlockKey {
                        level: w[0] as u8,
                        coords: IVec(std::array::from_fn(|a| w[1 + a])),
                    })
                    .collect();
                let new = Forest::from_leaves(*old.domain(), old.roots(), old.layout(), leaves)
                    .map_err(|e| SolverError::Invalid(format!("regrid: rank 0's forest: {e}")))?;
                (new, None)
            }
        };
        let inherited = self.rf.partition().inherited(old, &new);
        let partition = self.repartition.decide(&inherited, &cell_weights(&new));
        let rf = RankForest::for_rank(self.rf.rank(), partition.parts(), new, partition)
            .map_err(|e| SolverError::Invalid(format!("regrid: {e}")))?;
        let owned = scatter_blocks(comm, ROOT, &rf, data.as_deref(), self.n_fields());
        self.replace(comm, rf, owned);
        Ok(())
    }

    /// Replaces the forest, partition and owned data (a collective): the exchanges
    /// and the workspace rebuilt for the new layout, the cached Δt cleared.
    fn replace<C: Communicator>(&mut self, comm: &C, rf: RankForest<D>, blocks: Vec<BlockData<D>>) {
        let n = self.n_fields();
        rf.check_data(&blocks, n);
        self.ghosts = DistributedGhosts::new(comm, &rf);
        self.ws = Workspace::for_leaves(
            rf.forest(),
            n,
            rf.owned(),
            self.ghosts.local_plan().plan.clone(),
        );
        self.fluxes = FineFluxes::new(&rf, &self.ws);
        self.stages = Stages::like(&blocks);
        self.roles = face_roles(rf.forest());
        self.rf = rf;
        self.blocks = blocks;
        self.dt_auto = None;
    }

    /// One step of exactly `dt`: the integrator's stages, the clock, the checks.
    fn integrate<C: Communicator>(&mut self, comm: &C, dt: f64) -> Result<(), SolverError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SolverError::BadTimeStep(dt));
        }
        let DistributedSimulation {
            model,
            blocks,
            ws,
            stages,
            source,
            ghosts,
            fluxes,
            ..
        } = self;
        let src = source.as_deref();
        step::<D, SolverError>(
            self.options.integrator,
            self.time,
            dt,
            blocks,
            stages,
            |t, y, out| {
                let mut x = RankExchange {
                    comm,
                    ghosts: &mut *ghosts,
                    fluxes: &*fluxes,
                };
                rates_on(&*model, y, t, src, ws, &mut x, out);
                Ok(())
            },
        )?;
        self.time += dt;
        self.step += 1;
        self.dt = dt;
        self.check_finite(comm)?;
        self.check_domain(comm)?;
        Ok(())
    }

    /// Step until `t_end` (the last step clipped to land on it) or `max_steps` more
    /// steps, as [`Simulation::run_until`](crate::solver::Simulation::run_until).
    pub fn run_until<C: Communicator>(
        &mut self,
        comm: &C,
        t_end: f64,
        max_steps: u64,
    ) -> Result<(), SolverError> {
        let mut taken = 0;
        while self.time < t_end && taken < max_steps {
            let remaining = t_end - self.time;
            self.advance(comm, remaining)?;
            if (t_end - self.time).abs() <= 1e-12 * t_end.abs() {
                self.time = t_end;
            }
            taken += 1;
        }
        Ok(())
    }

    /// `(level, global cell index, centroid)` of interior cell `c` of leaf `b`.
    fn cell_location(&self, b: usize, c: IVec<D>) -> (u8, Vec<i64>, Vec<f64>) {
        let forest = self.rf.forest();
        let key = forest.key(BlockId(b));
        let n = forest.layout().n as i64;
        (
            key.level,
            (key.coords * n + c).0.to_vec(),
            forest.geometry(BlockId(b)).cell_centroid(c).to_vec(),
        )
    }

    /// The first non-finite interior value in (block, cell, field) order over every
    /// rank, as the serial run's error (on every rank).
    pub fn check_finite<C: Communicator>(&self, comm: &C) -> Result<(), SolverError> {
        let names: Vec<&str> = self.model.info().fields.iter().map(|f| f.name).collect();
        let Some(found) = first_non_finite(comm, &self.rf, &self.blocks, &names) else {
            return Ok(());
        };
        let key = self.rf.forest().key(BlockId(found.block));
        let n = self.rf.forest().layout().n as i64;
        let local = IVec::<D>(std::array::from_fn(|a| found.cell[a] - key.coords.0[a] * n));
        let (level, cell, coord) = self.cell_location(found.block, local);
        Err(SolverError::NonFinite {
            field: found.name,
            level,
            cell,
            block: found.block,
            coord,
            value: found.value,
            time: self.time,
            step: self.step,
        })
    }

    /// The first cell (in forest order) over every rank whose state violates
    /// [`Model::check_domain`], evaluated on the cell values alone, as the serial
    /// run's error (on every rank: the owner sends the cell's values and every rank
    /// evaluates the condition on them).
    pub fn check_domain<C: Communicator>(&self, comm: &C) -> Result<(), SolverError> {
        let n = self.n_fields();
        let forest = self.rf.forest();
        let start = self.rf.owned().start;
        let zeros = [0.0; MAX_FIELDS];
        let zero_grad = [[0.0; D]; MAX_FIELDS];
        let violates = |b: usize, value: &[f64], c: IVec<D>| {
            let p = Point {
                value,
                grad: &zero_grad[..n],
                potential: &zeros[..n],
                grad_potential: &zero_grad[..n],
                coord: forest.geometry(BlockId(b)).cell_centroid(c),
            };
            self.model.check_domain(&p).err()
        };
        let interior = forest.layout().interior();
        let found = self.blocks.iter().enumerate().find_map(|(i, data)| {
            interior.iter().find_map(|c| {
                let mut value = [0.0; MAX_FIELDS];
                for (k, v) in value[..n].iter_mut().enumerate() {
                    *v = data.get(k, c);
                }
                violates(start + i, &value[..n], c).map(|_| (start + i, c, value))
            })
        });
        // `[found, block, cell…, value bits…]` from every rank, in rank order.
        let len = 2 + D + n;
        let mut record = vec![0u64; len];
        if let Some((b, c, value)) = found {
            record[0] = 1;
            record[1] = b as u64;
            for a in 0..D {
                record[2 + a] = c.0[a] as u64;
            }
            for k in 0..n {
                record[2 + D + k] = value[k].to_bits();
            }
        }
        let mut all = vec![0u64; len * self.rf.partition().parts()];
        comm.all_gather_into(&record[..], &mut all[..]);
        // Ranks own increasing leaf ranges: the first rank with a find has the lowest.
        let Some(r) = all.chunks_exact(len).find(|r| r[0] == 1) else {
            return Ok(());
        };
        let b = r[1] as usize;
        let c = IVec::<D>(std::array::from_fn(|a| r[2 + a] as i64));
        let value: Vec<f64> = r[2 + D..].iter().map(|&x| f64::from_bits(x)).collect();
        let error = violates(b, &value, c).expect("the owner's cell violates the domain");
        let (level, cell, coord) = self.cell_location(b, c);
        Err(SolverError::OutsideDomain {
            error: Box::new(error),
            level,
            cell,
            block: b,
            coord,
            time: self.time,
            step: self.step,
        })
    }

    /// Integral quantities now, on every rank: the serial [`Totals`] bit for bit
    /// (`∫ ψ_k dV` and `∫ f dV` as Morton-ordered sums of the same per-block
    /// partials).
    pub fn totals<C: Communicator>(&mut self, comm: &C) -> Totals {
        let info = self.model.info();
        let start = self.rf.owned().start;
        let species = info
            .fields
            .iter()
            .enumerate()
            .filter(|(_, f)| f.kind == FieldKind::Species)
            .map(|(k, f)| {
                let blocks = &self.blocks;
                (
                    f.name,
                    distributed_volume_sum(comm, &self.rf, |b, c| blocks[b - start].get(k, c)),
                )
            })
            .collect();
        let mut filled = self.blocks.clone();
        self.ghosts
            .fill(comm, &mut filled, &even_components(self.n_fields()));
        let free_energy =
            distributed_total_energy(comm, &self.rf, &self.model, &filled, &self.roles);
        let forest = self.rf.forest();
        let mut cells_per_level = vec![0; forest.max_level() as usize + 1];
        for k in forest.leaves() {
            cells_per_level[k.level as usize] += forest.layout().interior_cells();
        }
        Totals {
            time: self.time,
            step: self.step,
            dt: self.dt,
            free_energy,
            species,
            cells_per_level,
        }
    }
}
