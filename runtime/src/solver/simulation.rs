//! The driver: owns the model, the compiled mesh and the cell-major field data, steps
//! `∂ψ/∂t = R(ψ, t)` with an explicit SSP integrator and automatic Δt, regrids every
//! k steps, stops on the first non-finite value, and reports the totals
//! `∫ f dV`, `∫ ψ_k dV` per conserved species and the cells per level.

use super::adapt::{adapt_leaves, flag_cells, transfer, RegridPolicy};
use super::cells::{CellKey, CellMesh, Domain, MeshError};
use super::integrate::{stable_dt, step, Integrator, Stages};
use super::operators::{
    centre_gradients, rates, total_energy, volume_sum, Source, Workspace, CHUNK,
};
use crate::model::{FieldKind, Model};
use rayon::prelude::*;
use std::sync::Arc;

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum SolverError {
    /// A field became NaN or infinite.
    NonFinite {
        /// Field name.
        field: String,
        /// The leaf holding the value.
        cell: CellKey<3>,
        /// Dimension of `cell` (only the first `dim` entries of its index are used).
        dim: usize,
        /// Level-0 cell (block) id containing it.
        block: usize,
        /// Cell centre.
        coord: Vec<f64>,
        /// The value found.
        value: f64,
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
                cell,
                dim,
                block,
                coord,
                value,
                time,
                step,
            } => write!(
                f,
                "non-finite value {value} of field `{field}` in cell level {} index {:?} \
                 (block {block}) at coordinates {coord:?}, time {time:e} s (step {step})",
                cell.level,
                &cell.index[..*dim]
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

/// A run of model `M` in `D` dimensions.
pub struct Simulation<const D: usize, M: Model<D>> {
    /// The model.
    pub model: M,
    mesh: CellMesh<D>,
    state: Vec<f64>,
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
    stages: Stages,
}

impl<const D: usize, M: Model<D>> Simulation<D, M> {
    /// A run on `mesh` with cell-major data `state` (`state[cell * n + k]`).
    pub fn new(model: M, mesh: CellMesh<D>, state: Vec<f64>) -> Result<Self, SolverError> {
        let n = model.info().fields.len();
        if state.len() != mesh.len() * n {
            return Err(SolverError::Invalid(format!(
                "state has {} values, mesh needs {} cells × {n} fields",
                state.len(),
                mesh.len()
            )));
        }
        let ws = Workspace::new(&mesh, n);
        Ok(Simulation {
            model,
            mesh,
            state,
            time: 0.0,
            step: 0,
            dt: 0.0,
            dt_auto: None,
            options: StepOptions::default(),
            regrid: None,
            source: None,
            ws,
            stages: Stages::default(),
        })
    }

    /// A run whose initial leaves follow `policy` around `initial(x, out)`: starting from
    /// the level-0 grid, flagged cells are refined and the data re-sampled
    /// `policy.max_level` times.
    pub fn with_initial(
        model: M,
        domain: Domain<D>,
        policy: Option<RegridPolicy>,
        initial: impl Fn([f64; D], &mut [f64]),
    ) -> Result<Self, SolverError> {
        let n = model.info().fields.len();
        let sample = |mesh: &CellMesh<D>| {
            let mut u = vec![0.0; mesh.len() * n];
            for (c, x) in mesh.centres.iter().enumerate() {
                initial(*x, &mut u[c * n..(c + 1) * n]);
            }
            u
        };
        let mut mesh = CellMesh::new(domain, domain.base_leaves())?;
        let mut u = sample(&mesh);
        if let Some(p) = policy {
            for _ in 0..p.max_level {
                let mut grad = vec![[0.0; D]; mesh.len() * n];
                centre_gradients(&mesh, &u, n, &mut grad);
                let flags = flag_cells(&mesh, model.info(), &u, &grad, &p)?;
                let leaves = adapt_leaves(&mesh, &flags, p.max_level)?;
                if leaves == mesh.leaves {
                    break;
                }
                mesh = CellMesh::new(domain, leaves)?;
                u = sample(&mesh);
            }
        }
        let mut s = Self::new(model, mesh, u)?;
        s.regrid = policy;
        Ok(s)
    }

    /// Add a source term `s(x, t)` per field to the rates (manufactured solutions).
    pub fn set_source(&mut self, source: Arc<Source<D>>) {
        self.source = Some(source);
    }

    /// The compiled mesh.
    pub fn mesh(&self) -> &CellMesh<D> {
        &self.mesh
    }

    /// Cell-major field data.
    pub fn state(&self) -> &[f64] {
        &self.state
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
        let n = self.n_fields();
        centre_gradients(&self.mesh, &self.state, n, &mut self.ws.grad);
        let dt = stable_dt(
            &self.model,
            &self.mesh,
            &self.state,
            &self.ws.grad,
            self.options.cfl,
        )
        .unwrap_or(f64::INFINITY)
        .min(self.options.dt_max);
        self.dt_auto = Some(dt);
        Ok(dt)
    }

    /// Take one step of at most `dt_limit`; returns the Δt taken.
    pub fn advance(&mut self, dt_limit: f64) -> Result<f64, SolverError> {
        let dt = self.next_dt()?.min(dt_limit);
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SolverError::BadTimeStep(dt));
        }
        let Simulation {
            model,
            mesh,
            state,
            ws,
            stages,
            source,
            ..
        } = self;
        let src = source.as_deref();
        step::<SolverError>(
            self.options.integrator,
            self.time,
            dt,
            state,
            stages,
            |t, y, out| {
                rates(&*model, mesh, y, t, src, ws, out);
                Ok(())
            },
        )?;
        self.time += dt;
        self.step += 1;
        self.dt = dt;
        self.check_finite()?;
        if self.options.regrid_every > 0 && self.step.is_multiple_of(self.options.regrid_every) {
            self.regrid_now()?;
        }
        Ok(dt)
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

    /// Regrid now by the policy (no-op without one).
    pub fn regrid_now(&mut self) -> Result<(), SolverError> {
        let Some(policy) = self.regrid else {
            return Ok(());
        };
        let n = self.n_fields();
        centre_gradients(&self.mesh, &self.state, n, &mut self.ws.grad);
        let flags = flag_cells(
            &self.mesh,
            self.model.info(),
            &self.state,
            &self.ws.grad,
            &policy,
        )?;
        let leaves = adapt_leaves(&self.mesh, &flags, policy.max_level)?;
        if leaves == self.mesh.leaves {
            return Ok(());
        }
        let new = CellMesh::new(self.mesh.domain, leaves)?;
        self.dt_auto = None;
        self.state = transfer(&self.mesh, &self.state, n, &new);
        self.ws = Workspace::new(&new, n);
        self.mesh = new;
        Ok(())
    }

    /// Replace mesh and data (restart).
    pub fn replace(&mut self, mesh: CellMesh<D>, state: Vec<f64>) -> Result<(), SolverError> {
        let n = self.n_fields();
        if state.len() != mesh.len() * n {
            return Err(SolverError::Invalid(
                "state size does not match the mesh".into(),
            ));
        }
        self.ws = Workspace::new(&mesh, n);
        self.mesh = mesh;
        self.state = state;
        self.dt_auto = None;
        Ok(())
    }

    /// The first non-finite value in cell order, as an error.
    pub fn check_finite(&self) -> Result<(), SolverError> {
        let n = self.n_fields();
        let first = self
            .state
            .par_chunks(CHUNK * n)
            .enumerate()
            .find_map_first(|(chunk, s)| {
                s.iter()
                    .position(|v| !v.is_finite())
                    .map(|i| chunk * CHUNK * n + i)
            });
        let Some(i) = first else { return Ok(()) };
        let (c, k) = (i / n, i % n);
        let key = self.mesh.leaves[c];
        let mut index = [0i64; 3];
        index[..D].copy_from_slice(&key.index);
        Err(SolverError::NonFinite {
            field: self.model.info().fields[k].name.to_string(),
            cell: CellKey {
                level: key.level,
                index,
            },
            dim: D,
            block: self.mesh.domain.root_id(&key),
            coord: self.mesh.centres[c].to_vec(),
            value: self.state[i],
            time: self.time,
            step: self.step,
        })
    }

    /// The rates `∂ψ/∂t` of the current state (cell-major).
    pub fn current_rates(&mut self) -> Vec<f64> {
        let mut out = vec![0.0; self.state.len()];
        rates(
            &self.model,
            &self.mesh,
            &self.state,
            self.time,
            self.source.as_deref(),
            &mut self.ws,
            &mut out,
        );
        out
    }

    /// The potentials μ of the current state (cell-major).
    pub fn current_potentials(&mut self) -> Vec<f64> {
        super::operators::potentials(&self.model, &self.mesh, &self.state, &mut self.ws);
        self.ws.potential.clone()
    }

    /// Integral quantities now.
    pub fn totals(&self) -> Totals {
        let info = self.model.info();
        let n = info.fields.len();
        let species = info
            .fields
            .iter()
            .enumerate()
            .filter(|(_, f)| f.kind == FieldKind::Species)
            .map(|(k, f)| (f.name, volume_sum(&self.mesh, |c| self.state[c * n + k])))
            .collect();
        Totals {
            time: self.time,
            step: self.step,
            dt: self.dt,
            free_energy: total_energy(&self.model, &self.mesh, &self.state),
            species,
            cells_per_level: self.mesh.cells_per_level(),
        }
    }
}
