//! The driver: owns the model, the block forest and one block of field data per
//! leaf, steps `∂ψ/∂t = R(ψ, t)` with an explicit SSP integrator and automatic Δt,
//! regrids every k steps (mark, adapt, conservative transfer), stops on the first
//! non-finite value, and reports the totals `∫ f dV`, `∫ ψ_k dV` per conserved
//! species and the cells per level.

use super::integrate::{stable_dt, step, Integrator, Stages};
use super::operators::{
    even_components, rates, total_energy, volume_sum, Source, Workspace, MAX_FIELDS,
};
use crate::mesh::adapt::{refinement_marks, stable_coarsening, transfer, RefinementCriteria};
use crate::mesh::{
    fill_ghosts, BlockData, BlockGeometry, BlockId, Forest, IVec, MeshError, Parity, GHOSTS,
};
use crate::model::{DomainError, FieldKind, Model, ModelInfo, Point};
use rayon::prelude::*;
use std::sync::Arc;

/// When and how to refine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegridPolicy {
    /// Deepest level.
    pub max_level: u8,
    /// Refine where any phase field lies strictly inside `(band[0], band[1])`.
    pub band: [f64; 2],
    /// Refine where a field jumps by more than this across a cell face (≈ `h |∇ψ|`);
    /// none: no gradient indicator.
    pub gradient_threshold: Option<f64>,
    /// Cells of buffer around flagged cells (at most the ghost width, 2).
    pub buffer: usize,
}

impl RegridPolicy {
    /// The mesh layer's criteria for a model with these fields.
    pub fn criteria(&self, info: &crate::model::ModelInfo) -> RefinementCriteria {
        RefinementCriteria {
            phase_components: info
                .fields
                .iter()
                .enumerate()
                .filter(|(_, f)| f.kind == FieldKind::Phase)
                .map(|(k, _)| k)
                .collect(),
            band: (self.band[0], self.band[1]),
            gradient: match self.gradient_threshold {
                Some(t) => (0..info.fields.len()).map(|k| (k, t)).collect(),
                None => Vec::new(),
            },
            buffer: self.buffer.min(GHOSTS),
            min_level: 0,
            max_level: self.max_level,
        }
    }
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum SolverError {
    /// A field became NaN or infinite.
    NonFinite {
        /// Field name.
        field: String,
        /// Refinement level of the cell.
        level: u8,
        /// Global cell index at that level.
        cell: Vec<i64>,
        /// The leaf (block id, in forest order) holding the cell.
        block: usize,
        /// Cell centroid.
        coord: Vec<f64>,
        /// The value found.
        value: f64,
        /// Time at the end of the step that produced it.
        time: f64,
        /// That step's number.
        step: u64,
    },
    /// A cell's state left the domain of the model's expressions (`ln` or real-power
    /// base ≤ 0, `sqrt` of a negative, a zero divisor). Checked because simplification
    /// under the domain's facts (e.g. `exp(ln x) → x` for `x > 0`) may leave a kernel
    /// finite outside the domain, where the maths it implements is undefined.
    OutsideDomain {
        /// The model's condition that failed (boxed: it would double the error's size).
        error: Box<DomainError>,
        /// Refinement level of the cell.
        level: u8,
        /// Global cell index at that level.
        cell: Vec<i64>,
        /// The leaf (block id, in forest order) holding the cell.
        block: usize,
        /// Cell centroid.
        coord: Vec<f64>,
        /// Time at the end of the step that produced it.
        time: f64,
        /// That step's number.
        step: u64,
    },
    /// The time step is not positive and finite.
    BadTimeStep(f64),
    /// Mesh construction failed.
    Mesh(MeshError),
    /// Wrong data size or other inconsistent input.
    Invalid(String),
}

impl std::fmt::Display for SolverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolverError::NonFinite {
                field,
                level,
                cell,
                block,
                coord,
                value,
                time,
                step,
            } => write!(
                f,
                "non-finite value {value} of field `{field}` in cell level {level} index \
                 {cell:?} (block {block}) at coordinates {coord:?}, time {time:e} s (step {step})"
            ),
            SolverError::OutsideDomain {
                error,
                level,
                cell,
                block,
                coord,
                time,
                step,
            } => write!(
                f,
                "state outside the model's domain in cell level {level} index {cell:?} \
                 (block {block}) at coordinates {coord:?}, time {time:e} s (step {step}): {error}"
            ),
            SolverError::BadTimeStep(dt) => write!(f, "time step {dt} is not positive and finite"),
            SolverError::Mesh(e) => write!(f, "{e}"),
            SolverError::Invalid(s) => write!(f, "{s}"),
        }
    }
}
impl std::error::Error for SolverError {}

impl From<MeshError> for SolverError {
    fn from(e: MeshError) -> Self {
        SolverError::Mesh(e)
    }
}

/// How to step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOptions {
    /// Integrator.
    pub integrator: Integrator,
    /// Fraction of the stable explicit step taken (see [`super::integrate`]).
    pub cfl: f64,
    /// Upper bound on Δt (s).
    pub dt_max: f64,
    /// A fixed Δt instead of the automatic one (s).
    pub dt_fixed: Option<f64>,
    /// Recompute the automatic Δt every this many steps (≥ 1).
    pub dt_every: u64,
    /// Regrid every this many steps (0: never).
    pub regrid_every: u64,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            integrator: Integrator::SspRk3,
            cfl: 0.9,
            dt_max: f64::INFINITY,
            dt_fixed: None,
            dt_every: 1,
            regrid_every: 0,
        }
    }
}

/// Integral quantities at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct Totals {
    /// Time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Last Δt (s), 0 before the first step.
    pub dt: f64,
    /// `∫ f dV`.
    pub free_energy: f64,
    /// `(name, ∫ ψ dV)` for each conserved (species) field.
    pub species: Vec<(&'static str, f64)>,
    /// Leaf cells per level.
    pub cells_per_level: Vec<usize>,
}

/// A run of model `M` in `D` dimensions on a block forest.
pub struct Simulation<const D: usize, M: Model<D>> {
    /// The model.
    pub model: M,
    forest: Forest<D>,
    blocks: Vec<BlockData<D>>,
    time: f64,
    step: u64,
    dt: f64,
    /// The automatic Δt last computed (unclipped), reused for `dt_every` steps; cleared
    /// when the mesh changes.
    dt_auto: Option<f64>,
    /// Stepping options.
    pub options: StepOptions,
    /// Refinement policy (used when `options.regrid_every > 0`).
    pub regrid: Option<RegridPolicy>,
    source: Option<Arc<Source<D>>>,
    ws: Workspace<D>,
    stages: Stages<D>,
}

/// Samples `initial(x, out)` at every interior cell centroid of `forest`.
fn sample<const D: usize>(
    forest: &Forest<D>,
    n: usize,
    initial: &impl Fn([f64; D], &mut [f64]),
) -> Vec<BlockData<D>> {
    let layout = forest.layout();
    let mut out = vec![0.0; n];
    forest
        .ids()
        .map(|id| {
            let geom = forest.geometry(id);
            let mut b = BlockData::zeros(layout, n);
            for c in layout.interior().iter() {
                initial(geom.cell_centroid(c), &mut out);
                for (k, &v) in out.iter().enumerate() {
                    b.set(k, c, v);
                }
            }
            b
        })
        .collect()
}

/// The forest adapted around `initial(x, out)` and its sampled data: sample on
/// `base`, then, up to `policy.max_level` times, refine every leaf the policy flags
/// and resample, until the forest no longer changes. `before_level(level, &next)` sees
/// each adapted forest before its data are sampled and may refuse it (the driver holds
/// its projected size to the memory limit there).
pub fn adapted_initial<const D: usize, E>(
    info: &ModelInfo,
    base: Forest<D>,
    policy: Option<RegridPolicy>,
    initial: impl Fn([f64; D], &mut [f64]),
    mut before_level: impl FnMut(u8, &Forest<D>) -> Result<(), E>,
) -> Result<(Forest<D>, Vec<BlockData<D>>), E> {
    let n = info.fields.len();
    let mut forest = base;
    let mut blocks = sample(&forest, n, &initial);
    if let Some(p) = policy {
        let criteria = p.criteria(info);
        for level in 1..=p.max_level {
            fill_ghosts(&forest, &mut blocks, &even_components(n));
            let marks = refinement_marks(&forest, &blocks, &criteria);
            let next = forest.adapt(&marks);
            if next == forest {
                break;
            }
            before_level(level, &next)?;
            forest = next;
            blocks = sample(&forest, n, &initial);
        }
    }
    Ok((forest, blocks))
}

/// The regrid of `forest` with data `blocks` (one per leaf, ghosts filled) by
/// `policy` for a model with fields `info`: mark leaves ([`refinement_marks`],
/// keeping families whose parent would be flagged again, [`stable_coarsening`]),
/// adapt the forest (2:1 balanced) and move the data conservatively
/// ([`transfer`]); `None` if the forest does not change.
pub fn regridded<const D: usize>(
    info: &ModelInfo,
    forest: &Forest<D>,
    blocks: &[BlockData<D>],
    policy: &RegridPolicy,
) -> Option<(Forest<D>, Vec<BlockData<D>>)> {
    let criteria = policy.criteria(info);
    let parities = vec![Parity::EVEN; info.fields.len()];
    let mut marks = refinement_marks(forest, blocks, &criteria);
    stable_coarsening(forest, blocks, &parities, &criteria, &mut marks);
    let new = forest.adapt(&marks);
    if new == *forest {
        return None;
    }
    let blocks = transfer(forest, blocks, &new, &parities);
    Some((new, blocks))
}

impl<const D: usize, M: Model<D>> Simulation<D, M> {
    /// A run on `forest` with one block of data per leaf (`n` components, the model's
    /// independent fields in order; interiors are used, ghosts are refilled).
    pub fn new(
        model: M,
        forest: Forest<D>,
        blocks: Vec<BlockData<D>>,
    ) -> Result<Self, SolverError> {
        let n = model.info().fields.len();
        if n > MAX_FIELDS {
            return Err(SolverError::Invalid(format!(
                "{n} fields, the solver holds at most {MAX_FIELDS}"
            )));
        }
        if blocks.len() != forest.len() {
            return Err(SolverError::Invalid(format!(
                "{} blocks of data for {} leaves",
                blocks.len(),
                forest.len()
            )));
        }
        if let Some(b) = blocks
            .iter()
            .find(|b| b.ncomp() != n || b.layout() != forest.layout())
        {
            return Err(SolverError::Invalid(format!(
                "block data of {} components on {} cells per side; the model has {n} fields \
                 and the forest {} cells per side",
                b.ncomp(),
                b.layout().n,
                forest.layout().n
            )));
        }
        let ws = Workspace::new(&forest, n);
        let stages = Stages::like(&blocks);
        Ok(Simulation {
            model,
            forest,
            blocks,
            time: 0.0,
            step: 0,
            dt: 0.0,
            dt_auto: None,
            options: StepOptions::default(),
            regrid: None,
            source: None,
            ws,
            stages,
        })
    }

    /// A run whose initial forest follows `policy` around `initial(x, out)`: starting
    /// from `base` (usually the level-0 forest), leaves are marked by the policy, the
    /// forest adapted and the initial condition re-sampled, up to `policy.max_level`
    /// times or until the forest no longer changes.
    pub fn with_initial(
        model: M,
        base: Forest<D>,
        policy: Option<RegridPolicy>,
        initial: impl Fn([f64; D], &mut [f64]),
    ) -> Result<Self, SolverError> {
        let (forest, blocks) = adapted_initial(model.info(), base, policy, initial, |_, _| {
            Ok::<(), SolverError>(())
        })?;
        let mut s = Self::new(model, forest, blocks)?;
        s.regrid = policy;
        Ok(s)
    }

    /// Add a source term `s(x, t)` per field to the rates (manufactured solutions).
    pub fn set_source(&mut self, source: Arc<Source<D>>) {
        self.source = Some(source);
    }

    /// The forest.
    pub fn forest(&self) -> &Forest<D> {
        &self.forest
    }

    /// Field data, one block per leaf in forest order (interiors are the state; ghosts
    /// are scratch).
    pub fn blocks(&self) -> &[BlockData<D>] {
        &self.blocks
    }

    /// The model, the forest and the field data (one block per leaf), the run's
    /// clock, options and policy dropped: the pieces a run split over ranks starts
    /// from.
    pub fn into_parts(self) -> (M, Forest<D>, Vec<BlockData<D>>) {
        (self.model, self.forest, self.blocks)
    }

    /// Field data for an update by an outer operator (advection by a flow, in
    /// place): the interiors are the state. Like a step of the model, this keeps the
    /// cached automatic Δt for the rest of its `dt_every` steps.
    pub fn blocks_mut(&mut self) -> &mut [BlockData<D>] {
        &mut self.blocks
    }

    /// Number of leaf cells.
    pub fn cell_count(&self) -> usize {
        self.forest.len() * self.forest.layout().interior_cells()
    }

    /// Leaf cells per level, up to the deepest leaf.
    pub fn cells_per_level(&self) -> Vec<usize> {
        let mut v = vec![0; self.forest.max_level() as usize + 1];
        for k in self.forest.leaves() {
            v[k.level as usize] += self.forest.layout().interior_cells();
        }
        v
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

    /// Restore time, step and last Δt (checkpoint restart).
    pub fn set_clock(&mut self, time: f64, step: u64, dt: f64) {
        self.time = time;
        self.step = step;
        self.dt = dt;
    }

    /// The cached automatic Δt (checkpoints store it so restarts are bit for bit).
    pub fn cached_dt(&self) -> Option<f64> {
        self.dt_auto
    }

    /// Restore the cached automatic Δt (checkpoint restart).
    pub fn set_cached_dt(&mut self, dt: Option<f64>) {
        self.dt_auto = dt;
    }

    /// Number of independent fields.
    pub fn n_fields(&self) -> usize {
        self.model.info().fields.len()
    }

    fn fill_state_ghosts(&mut self) {
        let n = self.n_fields();
        self.ws.ghosts.fill(
            &mut self.blocks,
            &even_components(n),
            &mut self.ws.ghost_scratch,
        );
    }

    /// The Δt the next step will take (before clipping to an end time).
    pub fn next_dt(&mut self) -> Result<f64, SolverError> {
        if let Some(dt) = self.options.dt_fixed {
            return Ok(dt);
        }
        let every = self.options.dt_every.max(1);
        if let Some(dt) = self.dt_auto {
            if !self.step.is_multiple_of(every) {
                return Ok(dt);
            }
        }
        self.fill_state_ghosts();
        let dt = stable_dt(&self.model, &self.forest, &self.blocks, self.options.cfl)
            .unwrap_or(f64::INFINITY)
            .min(self.options.dt_max);
        self.dt_auto = Some(dt);
        Ok(dt)
    }

    /// Take one step of at most `dt_limit` (the automatic or fixed Δt of the options,
    /// clipped), then regrid if the options' schedule says so; returns the Δt taken.
    pub fn advance(&mut self, dt_limit: f64) -> Result<f64, SolverError> {
        let dt = self.next_dt()?.min(dt_limit);
        self.integrate(dt)?;
        if self.options.regrid_every > 0 && self.step.is_multiple_of(self.options.regrid_every) {
            self.regrid_now()?;
        }
        Ok(dt)
    }

    /// Integrate `∂ψ/∂t = R(ψ, t)` over `[t, t + dt]` by `substeps` equal steps of the
    /// options' integrator, `dt / substeps` each, counted as one step of `dt` (the
    /// clock ends at `t + dt`, one step later, last Δt `dt`), for an outer operator
    /// that chooses Δt itself (the coupled flow step). The options' Δt (automatic or
    /// fixed) and their regrid schedule play no part, and the cached automatic Δt is
    /// kept. Every sub-step is checked for non-finite values and the model's domain.
    pub fn advance_by(&mut self, dt: f64, substeps: u32) -> Result<(), SolverError> {
        if substeps <= 1 {
            return self.integrate(dt);
        }
        let (time, step) = (self.time, self.step);
        let dt_sub = dt / f64::from(substeps);
        for _ in 0..substeps {
            self.integrate(dt_sub)?;
        }
        // `n · (dt/n)` summed may miss `t + dt` by round-off.
        self.set_clock(time + dt, step + 1, dt);
        Ok(())
    }

    /// One step of exactly `dt`: the integrator's stages, the clock, the checks.
    fn integrate(&mut self, dt: f64) -> Result<(), SolverError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SolverError::BadTimeStep(dt));
        }
        let Simulation {
            model,
            forest,
            blocks,
            ws,
            stages,
            source,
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
                rates(&*model, forest, y, t, src, ws, out);
                Ok(())
            },
        )?;
        self.time += dt;
        self.step += 1;
        self.dt = dt;
        self.check_finite()?;
        self.check_domain()?;
        Ok(())
    }

    /// Step until `t_end` (the last step clipped to land on it) or `max_steps` more steps.
    pub fn run_until(&mut self, t_end: f64, max_steps: u64) -> Result<(), SolverError> {
        let mut taken = 0;
        while self.time < t_end && taken < max_steps {
            let remaining = t_end - self.time;
            self.advance(remaining)?;
            if (t_end - self.time).abs() <= 1e-12 * t_end.abs() {
                self.time = t_end;
            }
            taken += 1;
        }
        Ok(())
    }

    /// Regrid now by the policy (no-op without one): mark leaves
    /// ([`refinement_marks`], keeping families whose parent would be flagged again,
    /// [`stable_coarsening`]), adapt the forest (2:1 balanced) and move the data
    /// conservatively ([`transfer`]).
    pub fn regrid_now(&mut self) -> Result<(), SolverError> {
        let Some(policy) = self.regrid else {
            return Ok(());
        };
        self.fill_state_ghosts();
        match regridded(self.model.info(), &self.forest, &self.blocks, &policy) {
            Some((new, blocks)) => self.replace(new, blocks),
            None => Ok(()),
        }
    }

    /// Replace forest and data (regrid, restart).
    pub fn replace(
        &mut self,
        forest: Forest<D>,
        blocks: Vec<BlockData<D>>,
    ) -> Result<(), SolverError> {
        let n = self.n_fields();
        if blocks.len() != forest.len()
            || blocks
                .iter()
                .any(|b| b.ncomp() != n || b.layout() != forest.layout())
        {
            return Err(SolverError::Invalid(
                "block data do not match the forest".into(),
            ));
        }
        self.ws = Workspace::new(&forest, n);
        self.stages = Stages::like(&blocks);
        self.forest = forest;
        self.blocks = blocks;
        self.dt_auto = None;
        Ok(())
    }

    /// The first interior cell, in (block, cell) order, where `probe` finds something,
    /// with its block and block-local index; parallel over blocks, the same answer for
    /// every thread count.
    fn first_cell<T: Send>(
        &self,
        probe: impl Fn(&BlockData<D>, &BlockGeometry<D>, IVec<D>) -> Option<T> + Sync,
    ) -> Option<(usize, IVec<D>, T)> {
        let interior = self.forest.layout().interior();
        self.blocks
            .par_iter()
            .zip(self.ws.geometry.par_iter())
            .enumerate()
            .find_map_first(|(b, (data, geom))| {
                interior
                    .iter()
                    .find_map(|c| probe(data, geom, c).map(|t| (b, c, t)))
            })
    }

    /// `(level, global cell index, centroid)` of interior cell `c` of block `b`.
    fn cell_location(&self, b: usize, c: IVec<D>) -> (u8, Vec<i64>, Vec<f64>) {
        let key = self.forest.key(BlockId(b));
        let n = self.forest.layout().n as i64;
        (
            key.level,
            (key.coords * n + c).0.to_vec(),
            self.ws.geometry[b].cell_centroid(c).to_vec(),
        )
    }

    /// The first non-finite interior value in (block, cell, field) order, as an error.
    pub fn check_finite(&self) -> Result<(), SolverError> {
        let n = self.n_fields();
        let Some((b, c, k)) =
            self.first_cell(|data, _, c| (0..n).find(|&k| !data.get(k, c).is_finite()))
        else {
            return Ok(());
        };
        let (level, cell, coord) = self.cell_location(b, c);
        Err(SolverError::NonFinite {
            field: self.model.info().fields[k].name.to_string(),
            level,
            cell,
            block: b,
            coord,
            value: self.blocks[b].get(k, c),
            time: self.time,
            step: self.step,
        })
    }

    /// The first cell (in forest order) whose state violates [`Model::check_domain`],
    /// evaluated on the cell values alone (gradients and potentials zero: the domain
    /// conditions of the generated models are on field values).
    pub fn check_domain(&self) -> Result<(), SolverError> {
        let n = self.n_fields();
        let zeros = [0.0; MAX_FIELDS];
        let zero_grad = [[0.0; D]; MAX_FIELDS];
        let Some((b, c, error)) = self.first_cell(|data, geom, c| {
            let mut value = [0.0; MAX_FIELDS];
            for (k, v) in value[..n].iter_mut().enumerate() {
                *v = data.get(k, c);
            }
            let p = Point {
                value: &value[..n],
                grad: &zero_grad[..n],
                potential: &zeros[..n],
                grad_potential: &zero_grad[..n],
                coord: geom.cell_centroid(c),
            };
            self.model.check_domain(&p).err()
        }) else {
            return Ok(());
        };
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

    /// The rates `∂ψ/∂t` of the current state (one block per leaf, interiors).
    pub fn current_rates(&mut self) -> Vec<BlockData<D>> {
        let mut out: Vec<BlockData<D>> = self
            .blocks
            .iter()
            .map(|b| BlockData::zeros(b.layout(), b.ncomp()))
            .collect();
        rates(
            &self.model,
            &self.forest,
            &mut self.blocks,
            self.time,
            self.source.as_deref(),
            &mut self.ws,
            &mut out,
        );
        out
    }

    /// The potentials μ of the current state (one block per leaf, ghosts filled).
    pub fn current_potentials(&mut self) -> Vec<BlockData<D>> {
        super::operators::potentials(&self.model, &self.forest, &mut self.blocks, &mut self.ws);
        self.ws.potential.clone()
    }

    /// Integral quantities now.
    pub fn totals(&self) -> Totals {
        let info = self.model.info();
        let species = info
            .fields
            .iter()
            .enumerate()
            .filter(|(_, f)| f.kind == FieldKind::Species)
            .map(|(k, f)| {
                (
                    f.name,
                    volume_sum(&self.forest, |b, c| self.blocks[b].get(k, c)),
                )
            })
            .collect();
        let mut filled = self.blocks.clone();
        self.ws.ghosts.fill(
            &mut filled,
            &even_components(self.n_fields()),
            &mut Vec::new(),
        );
        Totals {
            time: self.time,
            step: self.step,
            dt: self.dt,
            free_energy: total_energy(&self.model, &self.forest, &filled, &self.ws.roles),
            species,
            cells_per_level: self.cells_per_level(),
        }
    }
}
