//! A generated phase-field model coupled to variable-density, variable-viscosity
//! incompressible flow on the composite MAC grid of an adaptive 2D forest (Cartesian
//! or axisymmetric): every model field `ψ` obeys `∂ψ/∂t + ∇·(uψ) = R_ψ` (the model's
//! Allen–Cahn / Cahn–Hilliard / Onsager rates `R_ψ`) and the velocity
//! `ρ(∂u/∂t + u·∇u) = −∇p + ∇·[μ(∇u+∇uᵀ)] + F_cap + ρ g`, `∇·u = 0`, with `ρ`, `μ` and
//! the capillary force `F_cap` from the model's own kernels.
//!
//! One step of `Δt = min(flow limits, the model's stable step)` (the binding one
//! reported; with model sub-steps, see below, the flow limits only), split in this
//! order (by default; [`Splitting::Lie`], first order in Δt between the parts;
//! [`Splitting::SecondOrder`] below):
//! 1. advection of every model field by the face velocity `uⁿ` (conservative refluxed
//!    TVD fluxes, [`super::advection`], with the phase simulation's SSP integrator):
//!    `Σ V ψ` is conserved to round-off whatever `u`, and `uⁿ` is the velocity the
//!    last projection made discretely divergence-free, which is what keeps bounded
//!    fields bounded;
//! 2. the model's own evolution over `Δt` by the phase simulation's explicit step of a
//!    given Δt ([`Simulation::advance_by`]: one step of `Δt`, or `n` equal sub-steps,
//!    below), which neither picks its own Δt nor regrids;
//! 3. the flow step ([`ForestFlow::step`]: momentum advection, implicit viscous step,
//!    pressure Poisson, correction) with `ρ`, `μ` and `F` evaluated on the state after
//!    1–2.
//!
//! Why this order: the force and the coefficients that the projection balances are
//! those of the fields the step returns, so at the end of every step `(ψ, u, p)` are
//! consistent — at an equilibrium (uniform potentials) the force is a discrete
//! gradient that `p` balances, `u` stays at rest to the solver tolerance and steps 1
//! and 2 are then the identity; and the velocity that advects is always a projected
//! one.
//!
//! Model sub-steps ([`CoupledSettings::model_substeps`]): an explicit Cahn–Hilliard
//! step is stable only for `Δt ≲ C h⁴/(Mκ)`, which at a useful mobility `M` lies far
//! below the flow's own limits (capillary `√(ρ̄h³/(2πσ))` or Galusinski & Vigneaux's
//! viscous-capillary bound, [`CapillaryLimit`], advective `Ch/|u|`). With
//! sub-steps on, `Δt` is the flow limits' alone and step 2 integrates
//! `∂ψ/∂t = R_ψ(ψ)` over `[tⁿ, tⁿ + Δt]` by `n = ⌈Δt/Δt_model⌉` equal steps of
//! `Δt/n ≤ Δt_model` (`Δt_model` the model solver's stable step at the start of the
//! step). The splitting is unchanged: the sub-steps resolve only the model's own
//! stiffness, the coupling between advection, model and flow stays first order in
//! `Δt`. `Σ V ψ` of a conserved field is conserved by every sub-step as by one step.
//!
//! [`Splitting::SecondOrder`] keeps the order of steps 1–3 and makes each second
//! order: the flow step is the variable-step BDF2 of [`ForestFlow::step`] (with
//! `uⁿ⁻¹`), and steps 1–2 alternate over the model's `n` sub-steps with the velocity
//! extrapolated linearly in time from `uⁿ⁻¹`, `uⁿ` to the middle of each. In the
//! spreading drop (Ohnesorge number ≈ 0.3, the cell's viscous time `ρh²/μ` near Δt)
//! the flow is not quasi-static, so the backward-Euler step's lag of the velocity
//! behind the force is a first-order error of the contact line's motion that
//! extrapolating the advecting velocity alone does not remove.
//!
//! The capillary force on every velocity unknown `f` (normal axis `a`, cells `−`/`+`)
//! is the model's [`Model::capillary_forcing`] kernel at a point gathered on the face:
//! values `ψ_f`, `μ_f` the means over the face control volume
//! ([`CompositeGrid::face_mean`]), normal derivatives the two-point differences
//! `(q₊ − q₋)/δ_f` of the MAC gradient `G`, tangential derivatives the mean of the two
//! cells' central differences, potentials `μ_ψ` from the phase simulation
//! ([`Simulation::current_potentials`]); plus gravity `ρ_f g_a` with `ρ_f` the same
//! face mean as the projection's. Well-balancedness, at a state of uniform
//! potentials `μ_ψ ≡ m_ψ`:
//! - [`ForcingForm::PhiGradMu`]: `F_f = −Σ ψ_f (G μ_ψ)_f = 0` exactly (every
//!   `(G μ_ψ)_f` is a difference of equal numbers);
//! - [`ForcingForm::MuGradPhi`]: `F_f = Σ μ_f (G ψ)_f = (G Σ m_ψ ψ)_f`, a discrete
//!   gradient, which the incremental pressure of the projection absorbs exactly (to
//!   the solver tolerance); the face mean of a uniform `μ` is `m` to round-off.
//!
//! Both hold with the same accuracy. Between cells of one depth the face means are
//! arithmetic, and `c₊μ₊ − c₋μ₋ = ½(c₊+c₋)(μ₊−μ₋) + ½(μ₊+μ₋)(c₊−c₋)` makes the two
//! forms differ by the exact discrete gradient `G(Σ ψ μ_ψ)` (coarse–fine faces, with
//! length-weighted means, break the identity): on a uniform grid the pressure
//! absorbs it, up to its change over one step, which the implicit viscous step sees
//! before the projection (the forms' velocities differ by 9e-6 of `max|u|` after 15
//! steps of a drop, `tests/flow_coupled.rs`). What differs between the forms is the
//! pressure:
//! with `MuGradPhi`, `p = P + f` with `P` the mechanical pressure and `f` the
//! free-energy density, with `PhiGradMu`, `p = P + f − Σ ψ μ_ψ` (from
//! `Σ μ_ψ ∇ψ = ∇·(f I − Σ ∇ψ ⊗ ∂f/∂∇ψ)` and `μ∇ψ = ∇(μψ) − ψ∇μ`);
//! [`CoupledSimulation::mechanical_pressure`] returns `P`.
//!
//! Regridding (every [`CoupledSettings::regrid_every`] coupled steps): the phase
//! simulation regrids (conservative transfer),
//! the composite grid and the flow solver are rebuilt, the velocity is carried over
//! face by face ([`CompositeGrid::velocity_form`] of the old grid at every new face:
//! the old unknown itself, the area-weighted mean of finer old faces, or the bilinear
//! interpolation of coarser ones), the pressure cell by cell (a new cell inside an old
//! one takes its value, a new cell covering old ones their volume mean), and the
//! velocity is projected once, `u ← u − β G φ` with `D β G φ = D u`, so that it is
//! divergence-free to the solver tolerance on the new grid.

use super::advection::{Advection, AdvectionError, AdvectionForm, Limiter};
use super::forest_mac::{CompositeError, CompositeGrid, Form, Slot};
use super::forest_projection::{
    ForestFlow, ForestFlowError, ForestFlowOptions, ForestStepInput, ForestStepReport,
    KrylovSolves, PreviousStep,
};
use super::mac::FlowBoundary;
use super::multigrid::Smoother;
use super::timestep::{
    stable_step, CapillaryLimit, Limit, StableStep, TimestepError, TimestepOptions,
};
use crate::mesh::{fill_ghosts, BlockData, BlockLayout, FaceData, Forest, IVec};
use crate::model::{ForcingForm, Model, Point};
use crate::solver::integrate::{step as integrate_step, Stages};
use crate::solver::operators::{even_components, MAX_FIELDS};
use crate::solver::{Simulation, SolverError};
use rayon::prelude::*;
use std::time::Instant;

/// How the coupled step runs: the one settings type of the coupling, built from a
/// run configuration's `[flow]` section (`driver::RunConfig::coupled_settings`),
/// held by [`CoupledSimulation`] and stored as it is in checkpoints
/// (`io::checkpoint`), so that a restart continues with the same settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CoupledSettings {
    /// The flow boundaries, per axis, per side (low, high); they must match the mesh
    /// boundaries of the forest.
    pub boundary: [[FlowBoundary; 2]; 2],
    /// The form of the capillary forcing.
    pub forcing: ForcingForm,
    /// Gravity `g`; the body force adds `ρ_f g`.
    pub gravity: [f64; 2],
    /// The limiter of the advected model fields and of the carried momentum.
    pub limiter: Limiter,
    /// Relative residual of the implicit viscous solve.
    pub viscous_tolerance: f64,
    /// Relative residual of the pressure solve.
    pub pressure_tolerance: f64,
    /// Iteration cap of each Krylov solve.
    pub max_iterations: usize,
    /// Advective Courant number `C`, `Δt ≤ C h/|u|`.
    pub cfl: f64,
    /// Smallest and largest density of the capillary limit `√(ρ̄h³/(2πσ))`: the
    /// caller's (they come from the model's parameters, whose names the coupling does
    /// not know).
    pub rho: [f64; 2],
    /// Surface tension `σ` of the capillary limit (`None`: no capillary limit).
    pub surface_tension: Option<f64>,
    /// The capillary limit's criterion (Brackbill, Kothe & Zemach unless a
    /// configuration asks for Galusinski & Vigneaux's); checkpoints store it from
    /// version 5.
    #[serde(default)]
    pub capillary: CapillaryLimit,
    /// The smallest viscosity of [`CapillaryLimit::GalusinskiVigneaux`], the caller's
    /// (as `rho`; [`viscosity_range`] of the initial state in a run).
    #[serde(default)]
    pub mu_min: Option<f64>,
    /// The largest step the caller allows.
    pub ceiling: Option<f64>,
    /// Regrid every this many coupled steps (0: never), by the phase simulation's
    /// policy; the coupled step regrids the fields and the flow together, so the
    /// phase simulation's own schedule is off (see [`CoupledSimulation::new`]).
    pub regrid_every: u64,
    /// Model sub-steps (see the module documentation): `None`, `Δt` is bound by the
    /// model's stable step too and the model takes one step of `Δt`; `Some(max)`, `Δt`
    /// is bound by the flow limits only and the model takes `n = ⌈Δt/Δt_model⌉ ≤ max`
    /// equal sub-steps ([`CoupledError::Substeps`] beyond `max`). A run
    /// configuration sets it as `flow.model_substeps`; checkpoints store it from
    /// version 4 (a version-3 file restores `None`).
    #[serde(default)]
    pub model_substeps: Option<u32>,
    /// How a step composes advection, the model's evolution and the flow step
    /// ([`Splitting`]); checkpoints store it from version 6.
    #[serde(default)]
    pub splitting: Splitting,
    /// The Gauss–Seidel ordering of the viscous and pressure V-cycles' smoothers
    /// ([`ForestFlowOptions::smoother`]); checkpoints store it from version 7.
    #[serde(default)]
    pub smoother: Smoother,
}

/// How one coupled step of `Δt` composes the advection `A(τ; u)` of the model fields
/// by a face velocity `u` over `τ`, the model's own evolution `M(τ)` and the flow step
/// `F` (whose force and coefficients are those of the fields it is given).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Splitting {
    /// `F ∘ M(Δt) ∘ A(Δt; uⁿ)` with the backward-Euler flow step: first order in `Δt`.
    #[default]
    Lie,
    /// The flow step's variable-step BDF2 ([`ForestFlow::step`] with the step
    /// before), and advection and model alternating over `m` chunks of the model's `n`
    /// sub-steps of `τ = Δt/n` (`n` 1 without sub-steps), `M(τ_j) ∘ A(τ_j; u(t_j +
    /// τ_j/2))` for chunk `j` of duration `τ_j` starting at `t_j`: as many chunks as
    /// keep each one's advective Courant number at most [`INTERLEAVE_COURANT`],
    /// `m = ⌈C Δt / (Δt_adv · INTERLEAVE_COURANT)⌉` in `[1, n]` (`C` the flow's CFL,
    /// `Δt_adv` its advective limit), the sub-steps shared as evenly as integers
    /// allow. The velocity is linear in time through `uⁿ` with the slope of the last step,
    /// `u(tⁿ + s) = uⁿ + min(s/Δtⁿ⁻¹, 1)(uⁿ − uⁿ⁻¹)` (the midpoint value, second order
    /// for a velocity smooth in time; a linear combination of two discretely
    /// divergence-free fields on one grid, hence divergence-free itself). The first
    /// step of a run has no step before and is the Lie step (a restart and a regrid
    /// carry `uⁿ⁻¹`).
    SecondOrder,
}

/// The advective Courant number of one chunk of the second-order splitting's
/// alternation of advection and model sub-steps ([`Splitting::SecondOrder`]): the
/// fields move by at most this fraction of a cell between two advections. Measured
/// on the paper's set-up (0.25 nm, to 2 t_c, 400 sub-steps allowed) against the
/// advection at every sub-step: see the README (issue 13, 18 Dec).
pub const INTERLEAVE_COURANT: f64 = 0.05;

impl Splitting {
    /// Every splitting.
    pub const ALL: [Splitting; 2] = [Splitting::Lie, Splitting::SecondOrder];

    /// The splitting's name in reports and configurations.
    pub fn name(self) -> &'static str {
        match self {
            Splitting::Lie => "lie",
            Splitting::SecondOrder => "second_order",
        }
    }

    /// Whether the step needs the step before (`uⁿ⁻¹`, `Δtⁿ⁻¹`).
    fn keeps_previous(self) -> bool {
        match self {
            Splitting::Lie => false,
            Splitting::SecondOrder => true,
        }
    }
}

impl CoupledSettings {
    /// Default solver settings ([`ForestFlowOptions::default`]), no gravity,
    /// `MuGradPhi`, monotonized-central limiter, the default time-step limits
    /// ([`TimestepOptions::default`]), no regridding, no model sub-steps, with the
    /// flow boundaries `boundary`.
    pub fn new(boundary: [[FlowBoundary; 2]; 2]) -> Self {
        let flow = ForestFlowOptions::default();
        let timestep = TimestepOptions::default();
        Self {
            boundary,
            forcing: ForcingForm::MuGradPhi,
            gravity: [0.0; 2],
            limiter: Limiter::MonotonizedCentral,
            viscous_tolerance: flow.viscous_tolerance,
            pressure_tolerance: flow.pressure_tolerance,
            max_iterations: flow.max_iterations,
            cfl: timestep.cfl,
            rho: timestep.rho,
            surface_tension: timestep.surface_tension,
            capillary: timestep.capillary,
            mu_min: timestep.mu_min,
            ceiling: timestep.ceiling,
            regrid_every: 0,
            model_substeps: None,
            splitting: Splitting::Lie,
            smoother: flow.smoother,
        }
    }

    /// The flow solver's options.
    pub fn flow_options(&self) -> ForestFlowOptions {
        ForestFlowOptions {
            viscous_tolerance: self.viscous_tolerance,
            pressure_tolerance: self.pressure_tolerance,
            max_iterations: self.max_iterations,
            limiter: self.limiter,
            smoother: self.smoother,
            ..ForestFlowOptions::default()
        }
    }

    /// The flow limits of the step, with the model's phase-field limit `phase_field`.
    pub fn timestep_options(&self, phase_field: Option<f64>) -> TimestepOptions {
        TimestepOptions {
            cfl: self.cfl,
            rho: self.rho,
            surface_tension: self.surface_tension,
            capillary: self.capillary,
            mu_min: self.mu_min,
            viscous: None,
            phase_field,
            diffusion: None,
            ceiling: self.ceiling,
        }
    }
}

/// Wall-clock seconds of the phases of one step (`std::time::Instant`; reported,
/// never compared).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepSeconds {
    /// The stable step (flow limits and the model's own).
    pub timestep: f64,
    /// Advection of the model fields.
    pub advection: f64,
    /// The model's own evolution (phase-field kernels).
    pub model: f64,
    /// Potentials, density, viscosity and the face force.
    pub forcing: f64,
    /// Momentum advection and the implicit viscous solve.
    pub viscous: f64,
    /// The pressure solve and the correction.
    pub pressure: f64,
    /// Regridding (mesh, transfer, flow rebuild and projection), 0 without.
    pub regrid: f64,
}

/// What one coupled step did.
#[derive(Clone, Debug, PartialEq)]
pub struct CoupledStepReport {
    /// The step taken.
    pub dt: f64,
    /// The limit that bound it ([`Limit::Ceiling`] when clipped to an end time).
    pub binding: Limit,
    /// Every limit (without [`Limit::PhaseField`] with model sub-steps).
    pub limits: StableStep,
    /// The model's stable step at the start of the step.
    pub model_dt: f64,
    /// The model's sub-steps of `dt / model_substeps` each (1 without sub-steps).
    pub model_substeps: u32,
    /// The flow step (solver iterations, divergence, CFL).
    pub flow: ForestStepReport,
    /// Whether the mesh changed at the end of the step.
    pub regridded: bool,
    /// Timings per phase.
    pub seconds: StepSeconds,
}

/// Why a coupled step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum CoupledError {
    /// The phase simulation failed: a non-finite model field (field, cell, time), a
    /// state outside the model's domain, a bad Δt.
    Model(SolverError),
    /// A non-finite advection rate.
    Advection {
        /// The model field.
        field: String,
        /// What the advection found.
        error: AdvectionError,
    },
    /// The flow step failed (solver non-convergence, non-finite velocity, bad input).
    Flow(ForestFlowError),
    /// No stable step (bad option, non-finite velocity, no limit).
    Timestep(TimestepError),
    /// The flow boundaries do not match the mesh.
    Grid(CompositeError),
    /// Inconsistent input (a model without flow, wrong lengths, a bad parameter).
    BadInput(String),
    /// The pressure became NaN or infinite.
    NonFinitePressure {
        /// The value found.
        value: f64,
        /// The composite grid's cell.
        cell: usize,
        /// Its centre.
        centre: [f64; 2],
        /// Time at the end of the step that produced it.
        time: f64,
        /// That step's number.
        step: u64,
    },
    /// The model would need more sub-steps than allowed.
    Substeps {
        /// `⌈Δt/Δt_model⌉`.
        needed: f64,
        /// The options' maximum.
        max: u32,
        /// The coupled step.
        dt: f64,
        /// The model's stable step.
        model_dt: f64,
    },
}

impl std::fmt::Display for CoupledError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CoupledError::Model(e) => write!(f, "model: {e}"),
            CoupledError::Advection { field, error } => {
                write!(f, "advection of `{field}`: {error}")
            }
            CoupledError::Flow(e) => write!(f, "flow: {e}"),
            CoupledError::Timestep(e) => write!(f, "time step: {e}"),
            CoupledError::Grid(e) => write!(f, "flow grid: {e}"),
            CoupledError::BadInput(m) => write!(f, "{m}"),
            CoupledError::NonFinitePressure {
                value,
                cell,
                centre,
                time,
                step,
            } => write!(
                f,
                "non-finite value {value} of field `p` (pressure) in cell {cell} at \
                 coordinates {centre:?}, time {time:e} s (step {step})"
            ),
            CoupledError::Substeps {
                needed,
                max,
                dt,
                model_dt,
            } => write!(
                f,
                "the step {dt:e} needs {needed} model sub-steps of at most {model_dt:e}, more \
                 than the {max} allowed"
            ),
        }
    }
}

impl std::error::Error for CoupledError {}

impl From<SolverError> for CoupledError {
    fn from(e: SolverError) -> Self {
        CoupledError::Model(e)
    }
}

impl From<ForestFlowError> for CoupledError {
    fn from(e: ForestFlowError) -> Self {
        CoupledError::Flow(e)
    }
}

impl From<TimestepError> for CoupledError {
    fn from(e: TimestepError) -> Self {
        CoupledError::Timestep(e)
    }
}

impl From<CompositeError> for CoupledError {
    fn from(e: CompositeError) -> Self {
        CoupledError::Grid(e)
    }
}

/// The chunks of the second-order splitting's alternation for a step `dt` of
/// `substeps` model sub-steps: `⌈C dt / (dt_adv · INTERLEAVE_COURANT)⌉` in `[1,
/// substeps]`, `dt_adv` the advective limit at Courant number `cfl` (`None`: the
/// fields do not move, one chunk).
fn interleave_chunks(dt: f64, advective_limit: Option<f64>, cfl: f64, substeps: u32) -> u32 {
    let courant = match advective_limit {
        Some(limit) if limit > 0.0 && limit.is_finite() => cfl * dt / limit,
        Some(_) | None => 0.0,
    };
    let chunks = (courant / INTERLEAVE_COURANT).ceil();
    if chunks >= f64::from(substeps) {
        substeps.max(1)
    } else {
        (chunks as u32).max(1)
    }
}

/// The composite-grid values of component `k` of per-leaf block data (interiors).
fn cells_of(
    grid: &CompositeGrid,
    forest: &Forest<2>,
    blocks: &[BlockData<2>],
    k: usize,
) -> Vec<f64> {
    let mut out = vec![0.0; grid.cell_count()];
    let interior = forest.layout().interior();
    for (leaf, b) in blocks.iter().enumerate() {
        for i in interior.iter() {
            out[grid.block_cell(leaf, i)] = b.get(k, i);
        }
    }
    out
}

/// Central differences `(q[i+e_a] − q[i−e_a])/(2h_a)` of component `k` at every
/// composite cell (ghosts filled), `[axis][cell]`.
fn cell_gradients(
    grid: &CompositeGrid,
    forest: &Forest<2>,
    blocks: &[BlockData<2>],
    k: usize,
) -> [Vec<f64>; 2] {
    let mut out = [vec![0.0; grid.cell_count()], vec![0.0; grid.cell_count()]];
    let interior = forest.layout().interior();
    for (leaf, (key, b)) in forest.leaves().iter().zip(blocks).enumerate() {
        let h = forest.cell_size(key.level);
        for i in interior.iter() {
            let c = grid.block_cell(leaf, i);
            for (a, g) in out.iter_mut().enumerate() {
                let e = IVec::unit(a, 1);
                g[c] = (b.get(k, i + e) - b.get(k, i - e)) / (2.0 * h[a]);
            }
        }
    }
    out
}

/// The cell and face state of the model fields and potentials on a composite grid,
/// from which `ρ`, `μ` and the face force are evaluated.
struct Gathered {
    /// `value[k][cell]`.
    value: Vec<Vec<f64>>,
    /// `grad[k][axis][cell]`.
    grad: Vec<[Vec<f64>; 2]>,
    /// Potentials `μ_k` at cells.
    potential: Vec<Vec<f64>>,
    /// Their central differences.
    grad_potential: Vec<[Vec<f64>; 2]>,
}

impl Gathered {
    fn new<M: Model<2>>(phase: &mut Simulation<2, M>, grid: &CompositeGrid) -> Self {
        let n = phase.n_fields();
        // Fills the state's ghosts too.
        let mut mu = phase.current_potentials();
        fill_ghosts(phase.forest(), &mut mu, &even_components(n));
        let forest = phase.forest();
        let blocks = phase.blocks();
        Gathered {
            value: (0..n).map(|k| cells_of(grid, forest, blocks, k)).collect(),
            grad: (0..n)
                .map(|k| cell_gradients(grid, forest, blocks, k))
                .collect(),
            potential: (0..n).map(|k| cells_of(grid, forest, &mu, k)).collect(),
            grad_potential: (0..n)
                .map(|k| cell_gradients(grid, forest, &mu, k))
                .collect(),
        }
    }

    fn n(&self) -> usize {
        self.value.len()
    }

    /// `(density, viscosity)` at every cell.
    fn coefficients<M: Model<2>>(&self, model: &M, grid: &CompositeGrid) -> (Vec<f64>, Vec<f64>) {
        let n = self.n();
        (0..grid.cell_count())
            .into_par_iter()
            .map(|c| {
                let mut value = [0.0; MAX_FIELDS];
                let mut grad = [[0.0; 2]; MAX_FIELDS];
                let mut potential = [0.0; MAX_FIELDS];
                let mut grad_potential = [[0.0; 2]; MAX_FIELDS];
                for k in 0..n {
                    value[k] = self.value[k][c];
                    potential[k] = self.potential[k][c];
                    for a in 0..2 {
                        grad[k][a] = self.grad[k][a][c];
                        grad_potential[k][a] = self.grad_potential[k][a][c];
                    }
                }
                let p = Point {
                    value: &value[..n],
                    grad: &grad[..n],
                    potential: &potential[..n],
                    grad_potential: &grad_potential[..n],
                    coord: grid.cell_centre(c),
                };
                (model.density(&p), model.viscosity(&p))
            })
            .unzip()
    }

    /// The capillary force of the model's kernel at every velocity unknown (see the
    /// module documentation for the gathered point).
    fn capillary_force<M: Model<2>>(
        &self,
        model: &M,
        grid: &CompositeGrid,
        form: ForcingForm,
    ) -> Vec<f64> {
        let n = self.n();
        let cells = grid.cells();
        grid.faces()
            .par_iter()
            .map(|f| {
                let (m, p, a) = (f.minus, f.plus, f.axis);
                let hm = grid.cell_size(cells[m].depth)[a];
                let hp = grid.cell_size(cells[p].depth)[a];
                let (wm, wp) = (hm / (hm + hp), hp / (hm + hp));
                let t = 1 - a;
                let mut value = [0.0; MAX_FIELDS];
                let mut grad = [[0.0; 2]; MAX_FIELDS];
                let mut potential = [0.0; MAX_FIELDS];
                let mut grad_potential = [[0.0; 2]; MAX_FIELDS];
                for k in 0..n {
                    let (v, mu) = (&self.value[k], &self.potential[k]);
                    value[k] = wm * v[m] + wp * v[p];
                    potential[k] = wm * mu[m] + wp * mu[p];
                    grad[k][a] = (v[p] - v[m]) / f.distance;
                    grad_potential[k][a] = (mu[p] - mu[m]) / f.distance;
                    grad[k][t] = 0.5 * (self.grad[k][t][m] + self.grad[k][t][p]);
                    grad_potential[k][t] =
                        0.5 * (self.grad_potential[k][t][m] + self.grad_potential[k][t][p]);
                }
                let point = Point {
                    value: &value[..n],
                    grad: &grad[..n],
                    potential: &potential[..n],
                    grad_potential: &grad_potential[..n],
                    coord: f.centre,
                };
                model.capillary_forcing(&point, form)[a]
            })
            .collect()
    }
}

/// The per-leaf face velocities as fixed linear forms of the unknowns
/// ([`CompositeGrid::faces_to_blocks`]'s values, built once per grid): every interior
/// face of every leaf in (leaf, axis, face) order.
struct FaceGather {
    layout: BlockLayout<2>,
    forms: Vec<Form>,
}

impl FaceGather {
    fn new(grid: &CompositeGrid, forest: &Forest<2>) -> Self {
        let layout = forest.layout();
        let n = layout.n as i64;
        let probe = FaceData::zeros(layout, 1);
        let mut forms = Vec::new();
        for key in forest.leaves() {
            // The depth of a level-l leaf's cells, as in `CompositeGrid::from_forest`.
            let depth = key.level + layout.n.trailing_zeros() as u8;
            let first = [key.coords.0[0] * n, key.coords.0[1] * n];
            for a in 0..2 {
                for i in probe.interior_faces(a).iter() {
                    forms.push(grid.velocity_form(
                        a,
                        depth,
                        [first[0] + i.0[0], first[1] + i.0[1]],
                    ));
                }
            }
        }
        Self { layout, forms }
    }

    /// One single-component [`FaceData`] per leaf of the velocity `u`.
    fn blocks(&self, u: &[f64]) -> Vec<FaceData<2>> {
        let per_leaf = self.forms.len() / self.leaves();
        self.forms
            .par_chunks(per_leaf)
            .map(|forms| {
                let mut fd = FaceData::zeros(self.layout, 1);
                let mut k = 0;
                for a in 0..2 {
                    for i in fd.interior_faces(a).iter() {
                        fd.set(0, a, i, forms[k].eval(u));
                        k += 1;
                    }
                }
                fd
            })
            .collect()
    }

    fn leaves(&self) -> usize {
        let per_leaf = 2 * self.layout.n * (self.layout.n + 1);
        self.forms.len() / per_leaf
    }
}

/// The forces and coefficients of one state.
struct Forcing {
    rho: Vec<f64>,
    mu: Vec<f64>,
    force: Vec<f64>,
}

/// A phase simulation coupled to the flow (see the module documentation).
pub struct CoupledSimulation<M: Model<2>> {
    phase: Simulation<2, M>,
    settings: CoupledSettings,
    grid: CompositeGrid,
    gather: FaceGather,
    flow: ForestFlow,
    advection: Advection<2>,
    stages: Stages<2>,
    u: Vec<f64>,
    p: Vec<f64>,
    /// `(uⁿ⁻¹, Δtⁿ⁻¹)` on the current grid, for [`Splitting::SecondOrder`].
    previous: Option<(Vec<f64>, f64)>,
    steps: u64,
}

impl<M: Model<2>> CoupledSimulation<M> {
    /// Couple `phase` (a model with density and viscosity) to the flow, at rest, with
    /// the pressure that balances the initial force ([`ForestFlow::balance_pressure`]),
    /// so that an equilibrium starts at rest. The coupled step regrids every
    /// `settings.regrid_every` steps, the fields and the flow together: the phase
    /// simulation's own schedule (`phase.options.regrid_every`) must be off or the
    /// same, and is switched off, since its step is composed here through
    /// [`Simulation::advance_by`], which never regrids.
    pub fn new(
        mut phase: Simulation<2, M>,
        settings: CoupledSettings,
    ) -> Result<Self, CoupledError> {
        let info = phase.model.info();
        if !info.has_flow {
            return Err(CoupledError::BadInput(format!(
                "model `{}` declares no density and viscosity: it cannot be coupled to a flow",
                info.name
            )));
        }
        if let Some((axis, g)) = settings
            .gravity
            .iter()
            .enumerate()
            .find(|(_, g)| !g.is_finite())
        {
            return Err(CoupledError::BadInput(format!(
                "gravity component {axis} = {g} is not finite"
            )));
        }
        let own = phase.options.regrid_every;
        if own != 0 && own != settings.regrid_every {
            return Err(CoupledError::BadInput(format!(
                "the phase simulation regrids every {own} steps, the coupling's settings every \
                 {}: the coupled step regrids by its settings",
                settings.regrid_every
            )));
        }
        phase.options.regrid_every = 0;
        // A restored phase simulation continues its step count, and the regrid
        // schedule with it (one phase step per coupled step).
        let steps = phase.step_count();
        let grid = CompositeGrid::from_forest(phase.forest(), settings.boundary)?;
        let flow = ForestFlow::new(&grid, settings.flow_options());
        let gather = FaceGather::new(&grid, phase.forest());
        let advection = Advection::new(
            phase.forest(),
            settings.limiter,
            AdvectionForm::Conservative,
        );
        let stages = Stages::like(phase.blocks());
        let nu = grid.velocity_len();
        let nc = grid.cell_count();
        let mut s = Self {
            phase,
            settings,
            grid,
            gather,
            flow,
            advection,
            stages,
            u: vec![0.0; nu],
            p: vec![0.0; nc],
            previous: None,
            steps,
        };
        s.rebalance_pressure()?;
        Ok(s)
    }

    /// Set `p` to the pressure that balances the force of the current state,
    /// `D β (F − G p) = 0` (start of a run; after changing the fields by hand).
    pub fn rebalance_pressure(&mut self) -> Result<(), CoupledError> {
        let forcing = self.forcing()?;
        let time = self.phase.time();
        let (p, _) = self
            .flow
            .balance_pressure(&forcing.rho, &forcing.force, time)?;
        self.p = p;
        Ok(())
    }

    /// The phase simulation (forest, blocks, time, model fields).
    pub fn phase(&self) -> &Simulation<2, M> {
        &self.phase
    }

    /// The phase simulation, mutable (model parameters, stepping options). Changing
    /// its forest or fields by hand leaves the flow on the old grid: use
    /// [`CoupledSimulation::set_fields`] for the fields.
    pub fn phase_mut(&mut self) -> &mut Simulation<2, M> {
        &mut self.phase
    }

    /// The settings.
    pub fn settings(&self) -> &CoupledSettings {
        &self.settings
    }

    /// A coupled run restored from a checkpoint: `phase` and `settings` as
    /// [`CoupledSimulation::new`] couples them, then the stored face velocities, cell
    /// pressures and the step before ([`CoupledSimulation::previous_step`]), whose
    /// lengths must be the grid's.
    pub fn restore(
        phase: Simulation<2, M>,
        settings: CoupledSettings,
        velocity: &[f64],
        pressure: &[f64],
        previous: Option<(&[f64], f64)>,
    ) -> Result<Self, CoupledError> {
        let mut sim = Self::new(phase, settings)?;
        let (nu, nc) = (sim.grid.velocity_len(), sim.grid.cell_count());
        if velocity.len() != nu
            || pressure.len() != nc
            || previous.is_some_and(|(u, _)| u.len() != nu)
        {
            return Err(CoupledError::BadInput(format!(
                "{} velocities, {} pressures and {} previous velocities for a grid of {nu} \
                 faces and {nc} cells",
                velocity.len(),
                pressure.len(),
                previous.map_or(0, |(u, _)| u.len())
            )));
        }
        if let Some((_, dt)) = previous.filter(|(_, dt)| !(dt.is_finite() && *dt > 0.0)) {
            return Err(CoupledError::BadInput(format!(
                "the step before has Δt = {dt}"
            )));
        }
        sim.u.copy_from_slice(velocity);
        sim.p.copy_from_slice(pressure);
        sim.previous = previous
            .filter(|_| settings.splitting.keeps_previous())
            .map(|(u, dt)| (u.to_vec(), dt));
        Ok(sim)
    }

    /// The step before, `(uⁿ⁻¹, Δtⁿ⁻¹)`, that [`Splitting::SecondOrder`] keeps
    /// (`None` before the first step, and with [`Splitting::Lie`]).
    pub fn previous_step(&self) -> Option<(&[f64], f64)> {
        self.previous.as_ref().map(|(u, dt)| (u.as_slice(), *dt))
    }

    /// The flow's composite grid of the forest.
    pub fn grid(&self) -> &CompositeGrid {
        &self.grid
    }

    /// The flow solver.
    pub fn flow(&self) -> &ForestFlow {
        &self.flow
    }

    /// Run the flow's Krylov solves by `solves` from now on, on this grid and every
    /// later one ([`ForestFlow::set_split_solves`]); refused unless the smoother is
    /// multicolour, the one the split solves equal.
    pub fn set_split_solves(&mut self, solves: Box<dyn KrylovSolves>) -> Result<(), CoupledError> {
        self.flow.set_split_solves(solves).map_err(|_| {
            CoupledError::BadInput(format!(
                "flow.smoother = \"{}\": the flow's solves split over ranks equal the serial \
                 multicolour solves only; set flow.smoother = \"multicolour\" (the default; a \
                 resumed run keeps its checkpoint's smoother) or run on one rank",
                match self.settings.smoother {
                    Smoother::Multicolour => "multicolour",
                    Smoother::Lexicographic => "lexicographic",
                }
            ))
        })
    }

    /// Face velocities in `grid().faces()` order.
    pub fn velocity(&self) -> &[f64] {
        &self.u
    }

    /// Face velocities, mutable (initial conditions).
    pub fn velocity_mut(&mut self) -> &mut [f64] {
        // A velocity set by hand has no step before.
        self.previous = None;
        &mut self.u
    }

    /// Pressure (the projection's, see the module documentation) in `grid().cells()`
    /// order.
    pub fn pressure(&self) -> &[f64] {
        &self.p
    }

    /// Pressure, mutable.
    pub fn pressure_mut(&mut self) -> &mut [f64] {
        &mut self.p
    }

    /// Independent model field `k` on `grid().cells()`.
    pub fn cell_field(&self, k: usize) -> Vec<f64> {
        cells_of(&self.grid, self.phase.forest(), self.phase.blocks(), k)
    }

    /// Density `ρ` on `grid().cells()` (the model's density reads field values only).
    pub fn density(&self) -> Vec<f64> {
        self.values_only()
            .coefficients(&self.phase.model, &self.grid)
            .0
    }

    /// Viscosity `μ` on `grid().cells()` (the model's viscosity reads field values
    /// only).
    pub fn viscosity(&self) -> Vec<f64> {
        self.values_only()
            .coefficients(&self.phase.model, &self.grid)
            .1
    }

    /// The cell values of the fields, gradients and potentials zero: enough for the
    /// density and viscosity, which the DSL forbids to read gradients.
    fn values_only(&self) -> Gathered {
        let n = self.phase.n_fields();
        let zero = || vec![0.0; self.grid.cell_count()];
        Gathered {
            value: (0..n).map(|k| self.cell_field(k)).collect(),
            grad: (0..n).map(|_| [zero(), zero()]).collect(),
            potential: (0..n).map(|_| zero()).collect(),
            grad_potential: (0..n).map(|_| [zero(), zero()]).collect(),
        }
    }

    /// The body force at every velocity unknown: the model's capillary force in the
    /// options' form plus `ρ_f g`.
    pub fn body_force(&mut self) -> Result<Vec<f64>, CoupledError> {
        Ok(self.forcing()?.force)
    }

    /// The capillary force alone, in `form`, at every velocity unknown.
    pub fn capillary_force(&mut self, form: ForcingForm) -> Vec<f64> {
        let g = Gathered::new(&mut self.phase, &self.grid);
        g.capillary_force(&self.phase.model, &self.grid, form)
    }

    /// The mechanical pressure `P` at every cell: `p − f` with `MuGradPhi`,
    /// `p − f + Σ ψ μ_ψ` with `PhiGradMu` (`f` the model's energy density at the cell,
    /// from central-difference gradients; see the module documentation).
    pub fn mechanical_pressure(&mut self) -> Vec<f64> {
        let g = Gathered::new(&mut self.phase, &self.grid);
        let n = g.n();
        let model = &self.phase.model;
        (0..self.grid.cell_count())
            .map(|c| {
                let mut value = [0.0; MAX_FIELDS];
                let mut grad = [[0.0; 2]; MAX_FIELDS];
                let mut potential = [0.0; MAX_FIELDS];
                let grad_potential = [[0.0; 2]; MAX_FIELDS];
                for k in 0..n {
                    value[k] = g.value[k][c];
                    potential[k] = g.potential[k][c];
                    grad[k] = [g.grad[k][0][c], g.grad[k][1][c]];
                }
                let p = Point {
                    value: &value[..n],
                    grad: &grad[..n],
                    potential: &potential[..n],
                    grad_potential: &grad_potential[..n],
                    coord: self.grid.cell_centre(c),
                };
                let f = model.energy_density(&p);
                let psi_mu: f64 = (0..n).map(|k| value[k] * potential[k]).sum();
                match self.settings.forcing {
                    ForcingForm::MuGradPhi => self.p[c] - f,
                    ForcingForm::PhiGradMu => self.p[c] - f + psi_mu,
                }
            })
            .collect()
    }

    /// Replace the velocity by its divergence-free part ([`project`]) with the
    /// current density (after setting an initial velocity by hand).
    pub fn project_velocity(&mut self) -> Result<(), CoupledError> {
        let rho = self.forcing()?.rho;
        let time = self.phase.time();
        project(&mut self.flow, &rho, &mut self.u, time)
    }

    /// `‖V ⊙ D u‖₂`, the volume-weighted divergence of the velocity.
    pub fn divergence_norm(&self) -> f64 {
        let div = self.grid.divergence(&self.u);
        (0..div.len())
            .map(|k| (self.grid.cell_volume(k) * div[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The cell-centred velocity `[u_0, u_1, 0]` of every leaf cell (VTU order), each
    /// component the mean of the cell's two faces normal to it (a coarse face on a
    /// coarse–fine interface holds the area-weighted mean of the fine ones; wall and
    /// axis faces hold zero).
    pub fn cell_velocity(&self) -> Vec<f64> {
        self.grid.cell_velocity(&self.u)
    }

    /// `Σ ½ ρ |u|² V` over the cells (per radian in axisymmetric geometry), `u` the
    /// cell-centred velocity ([`CoupledSimulation::cell_velocity`]).
    pub fn kinetic_energy(&self) -> f64 {
        let u = self.cell_velocity();
        let rho = self.density();
        (0..self.grid.cell_count())
            .map(|c| {
                let u2 = u[3 * c] * u[3 * c] + u[3 * c + 1] * u[3 * c + 1];
                0.5 * rho[c] * u2 * self.grid.cell_volume(c)
            })
            .sum()
    }

    /// `max_f |u_f|` over the velocity unknowns.
    pub fn max_velocity(&self) -> f64 {
        self.u.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// The first non-finite pressure, as an error naming the cell and the time.
    pub fn check_pressure(&self) -> Result<(), CoupledError> {
        match self.p.iter().position(|p| !p.is_finite()) {
            None => Ok(()),
            Some(cell) => Err(CoupledError::NonFinitePressure {
                value: self.p[cell],
                cell,
                centre: self.grid.cell_centre(cell),
                time: self.time(),
                step: self.phase.step_count(),
            }),
        }
    }

    /// Time.
    pub fn time(&self) -> f64 {
        self.phase.time()
    }

    /// Coupled steps taken.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    fn forcing(&mut self) -> Result<Forcing, CoupledError> {
        let g = Gathered::new(&mut self.phase, &self.grid);
        let model = &self.phase.model;
        let (rho, mu) = g.coefficients(model, &self.grid);
        if let Some(c) = rho.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(CoupledError::BadInput(format!(
                "density ρ = {} at cell {c} (centre {:?}) at t = {} is not positive and finite",
                rho[c],
                self.grid.cell_centre(c),
                self.phase.time()
            )));
        }
        if let Some(c) = mu.iter().position(|m| !(m.is_finite() && *m >= 0.0)) {
            return Err(CoupledError::BadInput(format!(
                "viscosity μ = {} at cell {c} (centre {:?}) at t = {} is not non-negative and \
                 finite",
                mu[c],
                self.grid.cell_centre(c),
                self.phase.time()
            )));
        }
        let mut force = g.capillary_force(model, &self.grid, self.settings.forcing);
        let gravity = self.settings.gravity;
        if gravity != [0.0; 2] {
            let rho_f = self.grid.face_mean(&rho);
            for ((f, face), r) in force.iter_mut().zip(self.grid.faces()).zip(&rho_f) {
                *f += r * gravity[face.axis];
            }
        }
        Ok(Forcing { rho, mu, force })
    }

    /// The stable step now: the flow limits of the options and, without model
    /// sub-steps, the model's own.
    pub fn stable_step(&mut self) -> Result<StableStep, CoupledError> {
        let velocity = self.gather.blocks(&self.advective_bound());
        Ok(self.stable_step_of(&velocity)?.0)
    }

    /// The velocity whose size bounds every velocity the next step advects by: `uⁿ`,
    /// or with [`Splitting::SecondOrder`] and a step before, facewise the larger of
    /// `|uⁿ|` and `|2uⁿ − uⁿ⁻¹|` (every `uⁿ + w(uⁿ − uⁿ⁻¹)` with `w ∈ [0, 1]` is a
    /// convex combination of `uⁿ` and `2uⁿ − uⁿ⁻¹`), so that the advective limit
    /// holds for every velocity that advects.
    fn advective_bound(&self) -> std::borrow::Cow<'_, [f64]> {
        match &self.previous {
            Some((previous, _)) => self
                .u
                .iter()
                .zip(previous)
                .map(|(un, uo)| un.abs().max((2.0 * un - uo).abs()))
                .collect::<Vec<f64>>()
                .into(),
            None => self.u.as_slice().into(),
        }
    }

    /// The limits of the step and the model's stable step.
    fn stable_step_of(
        &mut self,
        velocity: &[FaceData<2>],
    ) -> Result<(StableStep, f64), CoupledError> {
        let model_dt = self.phase.next_dt()?;
        let phase_field = match self.settings.model_substeps {
            None => Some(model_dt).filter(|dt| dt.is_finite()),
            Some(_) => None,
        };
        let options = self.settings.timestep_options(phase_field);
        Ok((
            stable_step(self.phase.forest(), velocity, &options)?,
            model_dt,
        ))
    }

    /// The number of equal model sub-steps of `dt`, each at most `model_dt`.
    fn substeps_of(&self, dt: f64, model_dt: f64) -> Result<u32, CoupledError> {
        let Some(max) = self.settings.model_substeps else {
            return Ok(1);
        };
        if !model_dt.is_finite() {
            return Ok(1);
        }
        let needed = (dt / model_dt).ceil().max(1.0);
        if needed > f64::from(max) {
            return Err(CoupledError::Substeps {
                needed,
                max,
                dt,
                model_dt,
            });
        }
        let mut n = needed as u32;
        // `dt/n` may round above `model_dt`.
        while dt / f64::from(n) > model_dt {
            if n == max {
                return Err(CoupledError::Substeps {
                    needed: f64::from(n) + 1.0,
                    max,
                    dt,
                    model_dt,
                });
            }
            n += 1;
        }
        Ok(n)
    }

    /// Advect every model field by the face velocity `velocity` over `dt`.
    fn advect(&mut self, velocity: &[FaceData<2>], dt: f64) -> Result<(), CoupledError> {
        let n = self.phase.n_fields();
        let parities = even_components(n);
        let integrator = self.phase.options.integrator;
        let time = self.phase.time();
        let forest = self.phase.forest().clone();
        let advection = &self.advection;
        let stages = &mut self.stages;
        let blocks = self.phase.blocks_mut();
        integrate_step(integrator, time, dt, blocks, stages, |t, y, k| {
            fill_ghosts(&forest, y, &parities);
            advection.rate(&forest, y, velocity, t, k)
        })
        .map_err(|error| CoupledError::Advection {
            field: self.phase.model.info().fields[error.component]
                .name
                .to_string(),
            error,
        })?;
        self.phase.check_finite()?;
        self.phase.check_domain()?;
        Ok(())
    }

    /// Advection and model over `[tⁿ, tⁿ + Δt]` by [`Splitting::SecondOrder`]'s `n`
    /// alternating sub-steps (`uⁿ` throughout without a step before): the advection
    /// sees the model's sub-steps as it would without sub-steps, with the velocity
    /// centred on each. The phase clock advances by one step of `Δt`, as
    /// [`Simulation::advance_by`] does.
    fn advance_interleaved(
        &mut self,
        dt: f64,
        substeps: u32,
        chunks: u32,
        seconds: &mut StepSeconds,
    ) -> Result<(), CoupledError> {
        let (time, step) = (self.phase.time(), self.phase.step_count());
        let tau = dt / f64::from(substeps);
        let chunks = chunks.clamp(1, substeps);
        // Chunk j holds the sub-steps ⌊j n/m⌋ .. ⌊(j + 1) n/m⌋.
        let bound = |j: u32| (u64::from(j) * u64::from(substeps) / u64::from(chunks)) as u32;
        for j in 0..chunks {
            let (first, last) = (bound(j), bound(j + 1));
            let count = last - first;
            let clock = Instant::now();
            let velocity = match &self.previous {
                Some((previous, dt_previous)) => {
                    let middle = 0.5 * f64::from(first + last) * tau;
                    let w = (middle / dt_previous).min(1.0);
                    let star: Vec<f64> = self
                        .u
                        .iter()
                        .zip(previous)
                        .map(|(un, uo)| un + w * (un - uo))
                        .collect();
                    self.gather.blocks(&star)
                }
                None => self.gather.blocks(&self.u),
            };
            self.advect(&velocity, f64::from(count) * tau)?;
            seconds.advection += clock.elapsed().as_secs_f64();
            let clock = Instant::now();
            for _ in 0..count {
                self.phase.advance_by(tau, 1)?;
            }
            seconds.model += clock.elapsed().as_secs_f64();
        }
        // `n · τ` summed may miss `tⁿ + Δt` by round-off.
        self.phase.set_clock(time + dt, step + 1, dt);
        Ok(())
    }

    /// Take one step (see the module documentation).
    pub fn step(&mut self) -> Result<CoupledStepReport, CoupledError> {
        self.step_limited(f64::INFINITY)
    }

    /// Take one step of at most `dt_limit` (which then binds as [`Limit::Ceiling`]).
    pub fn step_limited(&mut self, dt_limit: f64) -> Result<CoupledStepReport, CoupledError> {
        let mut seconds = StepSeconds::default();
        let clock = Instant::now();
        let bound = self.gather.blocks(&self.advective_bound());
        let (limits, model_dt) = self.stable_step_of(&bound)?;
        let (dt, binding) = if dt_limit < limits.dt {
            (dt_limit, Limit::Ceiling)
        } else {
            (limits.dt, limits.binding)
        };
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(CoupledError::Model(SolverError::BadTimeStep(dt)));
        }
        let substeps = self.substeps_of(dt, model_dt)?;
        let time = self.phase.time();
        seconds.timestep = clock.elapsed().as_secs_f64();

        let splitting = self.settings.splitting;
        match splitting {
            Splitting::Lie => {
                let clock = Instant::now();
                self.advect(&bound, dt)?;
                seconds.advection = clock.elapsed().as_secs_f64();
                let clock = Instant::now();
                self.phase.advance_by(dt, substeps)?;
                seconds.model = clock.elapsed().as_secs_f64();
            }
            Splitting::SecondOrder => {
                let chunks = interleave_chunks(
                    dt,
                    limits.limit(Limit::Advective),
                    self.settings.cfl,
                    substeps,
                );
                self.advance_interleaved(dt, substeps, chunks, &mut seconds)?
            }
        }

        let clock = Instant::now();
        let forcing = self.forcing()?;
        seconds.forcing = clock.elapsed().as_secs_f64();
        let start = splitting.keeps_previous().then(|| self.u.clone());
        let previous = self
            .previous
            .as_ref()
            .map(|(velocity, dt)| PreviousStep { velocity, dt: *dt });
        let flow = self.flow.step(
            &mut self.u,
            &mut self.p,
            ForestStepInput {
                rho: &forcing.rho,
                mu: &forcing.mu,
                body_force: &forcing.force,
                dt,
                time,
                previous,
            },
        )?;
        let solve = self.flow.last_seconds();
        seconds.viscous = solve.viscous;
        seconds.pressure = solve.pressure;
        self.previous = start.map(|u| (u, dt));
        self.steps += 1;

        let mut regridded = false;
        let every = self.settings.regrid_every;
        if every > 0 && self.steps.is_multiple_of(every) {
            let clock = Instant::now();
            regridded = self.regrid_now()?;
            seconds.regrid = clock.elapsed().as_secs_f64();
        }
        Ok(CoupledStepReport {
            dt,
            binding,
            limits,
            model_dt,
            model_substeps: substeps,
            flow,
            regridded,
            seconds,
        })
    }

    /// Step until `t_end` (the last step clipped to land on it) or `max_steps` more
    /// steps, calling `observe` after every step.
    pub fn run_until(
        &mut self,
        t_end: f64,
        max_steps: u64,
        mut observe: impl FnMut(&Self, &CoupledStepReport) -> Result<(), CoupledError>,
    ) -> Result<(), CoupledError> {
        let mut taken = 0;
        while self.time() < t_end && taken < max_steps {
            let report = self.step_limited(t_end - self.time())?;
            if (t_end - self.time()).abs() <= 1e-12 * t_end.abs() {
                let (step, dt) = (self.phase.step_count(), self.phase.last_dt());
                self.phase.set_clock(t_end, step, dt);
            }
            taken += 1;
            observe(self, &report)?;
        }
        Ok(())
    }

    /// Regrid now by the phase simulation's policy and move the flow onto the new
    /// grid (see the module documentation); whether the mesh changed.
    pub fn regrid_now(&mut self) -> Result<bool, CoupledError> {
        let old_forest = self.phase.forest().clone();
        self.phase.regrid_now()?;
        if *self.phase.forest() == old_forest {
            return Ok(false);
        }
        let grid = CompositeGrid::from_forest(self.phase.forest(), self.settings.boundary)?;
        let carry = |old: &CompositeGrid, values: &[f64]| -> Vec<f64> {
            grid.faces()
                .par_iter()
                .map(|f| old.velocity_form(f.axis, f.depth, f.index).eval(values))
                .collect()
        };
        let mut u = carry(&self.grid, &self.u);
        let mut previous = self
            .previous
            .take()
            .map(|(values, dt)| (carry(&self.grid, &values), dt));
        let p = carry_cells(&self.grid, &grid, &self.p);
        self.grid = grid;
        self.gather = FaceGather::new(&self.grid, self.phase.forest());
        let split = self.flow.take_split_solves();
        self.flow = ForestFlow::new(&self.grid, self.settings.flow_options());
        if let Some(solves) = split {
            // The options are the same, so the smoother still allows the split.
            let _ = self.flow.set_split_solves(solves);
        }
        self.advection = Advection::new(
            self.phase.forest(),
            self.settings.limiter,
            AdvectionForm::Conservative,
        );
        self.stages = Stages::like(self.phase.blocks());
        let forcing = self.forcing()?;
        project(&mut self.flow, &forcing.rho, &mut u, self.phase.time())?;
        // `uⁿ⁻¹` carried and projected as `uⁿ` is, so that `uⁿ − uⁿ⁻¹` is the change
        // of one velocity over a step on the new grid.
        if let Some((values, _)) = previous.as_mut() {
            project(&mut self.flow, &forcing.rho, values, self.phase.time())?;
        }
        self.u = u;
        self.p = p;
        self.previous = previous;
        Ok(true)
    }
}

/// The smallest and largest density `ρ(ψ)` of the model over the interior cells of
/// `phase` (the capillary limit's `ρ̄`, [`CoupledSettings::rho`]); density depends on
/// the field values only.
pub fn density_range<M: Model<2>>(phase: &Simulation<2, M>) -> [f64; 2] {
    cell_range(phase, |model, p| model.density(p))
}

/// The smallest and largest viscosity `μ(ψ)` of the model over the interior cells of
/// `phase` (the smallest is [`CoupledSettings::mu_min`] of the Galusinski–Vigneaux
/// capillary limit); viscosity depends on the field values only.
pub fn viscosity_range<M: Model<2>>(phase: &Simulation<2, M>) -> [f64; 2] {
    cell_range(phase, |model, p| model.viscosity(p))
}

/// The range of a material property of the field values over the interior cells.
fn cell_range<M: Model<2>>(
    phase: &Simulation<2, M>,
    property: impl Fn(&M, &Point<2>) -> f64,
) -> [f64; 2] {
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
            let q = property(&phase.model, &p);
            range = [range[0].min(q), range[1].max(q)];
        }
    }
    range
}

/// `u ← u − β G φ` with `D β G φ = D u` (`β = 1/ρ_f`): the divergence-free part of
/// `u` in the `ρ_f`-weighted inner product, via [`ForestFlow::balance_pressure`] of
/// the force `ρ_f u` (whose acceleration `β ρ_f u` is `u`).
pub fn project(
    flow: &mut ForestFlow,
    rho: &[f64],
    u: &mut [f64],
    time: f64,
) -> Result<(), CoupledError> {
    let rho_f = flow.grid().face_mean(rho);
    let force: Vec<f64> = u.iter().zip(&rho_f).map(|(u, r)| u * r).collect();
    let (phi, _) = flow.balance_pressure(rho, &force, time)?;
    let grad = flow.grid().gradient(&phi);
    for ((u, g), r) in u.iter_mut().zip(&grad).zip(&rho_f) {
        *u -= g / r;
    }
    Ok(())
}

/// Cell values carried from `old` to `new` (same domain): a new cell inside an old
/// cell takes its value, a new cell covering old cells their volume mean.
fn carry_cells(old: &CompositeGrid, new: &CompositeGrid, values: &[f64]) -> Vec<f64> {
    fn covered(old: &CompositeGrid, values: &[f64], d: u8, c: [i64; 2]) -> (f64, f64) {
        match old.slot(d, c) {
            Slot::Same(k) | Slot::Coarser(k) => {
                let (lo, hi) = old.cell_bounds(d, c);
                let v = old.geometry.cell_volume(lo, hi);
                (values[k] * v, v)
            }
            Slot::Finer => {
                let mut sum = (0.0, 0.0);
                for j in 0..2 {
                    for i in 0..2 {
                        let (a, b) = covered(old, values, d + 1, [2 * c[0] + i, 2 * c[1] + j]);
                        sum.0 += a;
                        sum.1 += b;
                    }
                }
                sum
            }
            Slot::Outside => (0.0, 0.0),
        }
    }
    new.cells()
        .iter()
        .map(|c| {
            let (sum, volume) = covered(old, values, c.depth, c.index);
            sum / volume
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Boundary, Domain, Geometry, Mark};

    /// `m = ⌈C Δt/(Δt_adv K)⌉` in `[1, n]`, by hand: a step at the advective limit
    /// (Courant number `C = 0.25`) moves the fields a quarter cell, 5 chunks of 0.05.
    #[test]
    fn interleave_chunks_keep_each_chunk_within_its_courant_number() {
        let k = INTERLEAVE_COURANT;
        assert_eq!(interleave_chunks(1.0, Some(1.0), 0.25, 400), 5);
        assert_eq!(interleave_chunks(0.5, Some(1.0), 0.25, 400), 3);
        assert_eq!(interleave_chunks(1.0, Some(1.0), 0.25, 3), 3);
        assert_eq!(interleave_chunks(1e-3, Some(1.0), 0.25, 400), 1);
        assert_eq!(interleave_chunks(1.0, None, 0.25, 400), 1);
        assert_eq!(interleave_chunks(1.0, Some(1.0), 0.25, 1), 1);
        for (dt, limit, substeps) in [(0.3, 0.7, 17u32), (1.0, 0.9, 1000), (2.2e-13, 5e-13, 60)] {
            let m = interleave_chunks(dt, Some(limit), 0.25, substeps);
            assert!((1..=substeps).contains(&m));
            // Each chunk's Courant number is within K unless every sub-step is one.
            let per_chunk = 0.25 * dt / limit / f64::from(m);
            assert!(
                per_chunk <= k * (1.0 + 1e-12) || m == substeps,
                "{dt} {limit} {m}"
            );
            // And one chunk fewer would exceed it.
            if m > 1 {
                assert!(0.25 * dt / limit / f64::from(m - 1) > k);
            }
        }
    }

    #[test]
    fn cached_face_gather_equals_faces_to_blocks_on_an_adapted_forest() {
        for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
            let domain = Domain {
                lo: [0.0, 0.0],
                hi: [1.0, 2.0],
                boundaries: [
                    match geometry {
                        Geometry::Cartesian => [Boundary::Periodic; 2],
                        Geometry::Axisymmetric => [Boundary::SymmetryAxis, Boundary::Wall],
                    },
                    [Boundary::Wall; 2],
                ],
                geometry,
            };
            let flow = [
                match geometry {
                    Geometry::Cartesian => [FlowBoundary::Periodic; 2],
                    Geometry::Axisymmetric => [FlowBoundary::SymmetryAxis, FlowBoundary::NoSlip],
                },
                [FlowBoundary::NoSlip, FlowBoundary::FreeSlip],
            ];
            let mut forest = Forest::uniform(domain, [2, 4], BlockLayout::new(4), 0).unwrap();
            for pick in [3usize, 5] {
                let marks: Vec<Mark> = (0..forest.len())
                    .map(|i| if i == pick { Mark::Refine } else { Mark::Keep })
                    .collect();
                forest = forest.adapt(&marks);
            }
            assert!(forest.max_level() == 2);
            let grid = CompositeGrid::from_forest(&forest, flow).unwrap();
            let u: Vec<f64> = (0..grid.velocity_len())
                .map(|k| ((k * 7919) % 1013) as f64 / 1013.0 - 0.5)
                .collect();
            let fast = FaceGather::new(&grid, &forest).blocks(&u);
            let slow = grid.faces_to_blocks(&u);
            assert_eq!(fast.len(), slow.len());
            for (f, s) in fast.iter().zip(&slow) {
                for a in 0..2 {
                    for i in f.interior_faces(a).iter() {
                        assert_eq!(f.get(0, a, i).to_bits(), s.get(0, a, i).to_bits());
                    }
                }
            }
        }
    }
}
