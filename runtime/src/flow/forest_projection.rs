//! One incremental pressure-correction (projection) step of variable-density,
//! variable-viscosity incompressible flow on the composite MAC grid of an adaptive
//! forest ([`super::forest_mac`]), in the order:
//! 1. explicit momentum advection `A(uⁿ) = ∇·(uⁿ uⁿ)`, upwind-biased and limited
//!    ([`super::momentum`]);
//! 2. implicit viscous step `(ρ_f/Δt)(u* − uⁿ) = ∇·[μ(∇u*+∇u*ᵀ)] − ρ_f A(uⁿ) − G pⁿ + f`
//!    ([`super::forest_viscous`], multigrid-preconditioned CG);
//! 3. pressure Poisson `∇·(ρ⁻¹∇φ) = ∇·u*/Δt` ([`super::forest_pressure`]);
//! 4. correction `u = u* − Δt ρ_f⁻¹ G φ`, `p = pⁿ + φ`.
//!
//! Choices and why:
//! - The face density `ρ_f` is the arithmetic mean over the face control volume
//!   (the two half cells along the normal, length-weighted, [`CompositeGrid::face_mean`]):
//!   it is the mass of the face's momentum, and the same `ρ_f` enters the mass term
//!   of step 2 and `β_f = 1/ρ_f` of steps 3–4, which is what makes a force balanced
//!   by a pressure gradient (`f = G p`) leave the fluid at rest exactly, whatever ρ.
//!   (The harmonic mean would weaken the heavy side's inertia across a jump and
//!   break that identity unless used in both places.)
//! - The pressure is incremental (`G pⁿ` in step 2, `φ` the increment): at a
//!   balanced state `G pⁿ = f` the viscous right-hand side vanishes, so rest stays
//!   rest to the solver tolerance. [`ForestFlow::balance_pressure`] gives the
//!   pressure that balances a force, `D β G p = D β f`, to start from.
//! - Because `D` and `G` are adjoint on the composite grid,
//!   `‖V ⊙ D u‖ = Δt ‖b − A φ‖ ≤ tol ‖V ⊙ D u*‖`: the corrected velocity is
//!   divergence-free to the pressure solver's tolerance, across coarse–fine faces too.
//! - The multigrid prolongations, the viscous operator's pattern and term lists
//!   ([`ViscousAssembly`]), the pressure operator's pattern ([`PressureAssembly`])
//!   and the Galerkin product patterns are built once per grid; new `ρ`, `μ`, `Δt`
//!   only refill the operators' values and the Galerkin products, and an operator
//!   whose coefficients did not change (byte for byte) is kept.
//!
//! Measured in `tests/flow_forest_projection.rs` (default options, tolerances 1e-10):
//! 8–14 viscous and 6–8 pressure iterations per step on random adapted forests with
//! ρ ratio 10 and μ ratio 1e5 (25–26 viscous iterations on the doubly periodic and
//! periodic-z ones), 2–4 and 6 on the Taylor–Green vortex, 14 then 0 and 8 on the
//! two-layer Couette start-up; the Taylor–Green energy decay is second order (1.86,
//! 1.94 from 16 to 64 cells per side at Reynolds number 0.56).
//!
//! Known weakness, inherited from the composite gradient: at a coarse–fine face the
//! pressure gradient is a two-point difference across a tangential offset, first
//! order where `p` varies along the interface (so a hydrostatic pressure is balanced
//! exactly only across interfaces normal to gravity); keep interfaces inside the
//! finest level.

use super::advection::Limiter;
use super::forest_mac::CompositeGrid;
use super::forest_multigrid::CompositeMultigrid;
use super::forest_pressure::PressureAssembly;
use super::forest_viscous::ViscousAssembly;
use super::momentum::MomentumAdvection;
use super::multigrid::{Multigrid, MultigridOptions, Smoother, SolveStats, Unknowns};
use super::sparse::CsrMatrix;

/// The projection step's Krylov solves done elsewhere than in this process's serial
/// `pcg`: split over MPI ranks ([`super::distributed::SplitSolves`], feature `mpi`).
/// An implementation must give the serial multicolour solve's iterate, iteration
/// count and residual bit for bit, so that a run does not depend on where its solves
/// ran; every process of the run calls it with the same arguments.
pub trait KrylovSolves {
    /// `A x = b` by conjugate gradients preconditioned by one V-cycle of `mg` (its
    /// finest operator is `A`), from the initial guess `x`, to `‖b − A x‖ ≤ tol ‖b‖`,
    /// `b` and `x` whole. `version` names `mg`'s operators: it changes whenever they
    /// do (a new fine operator, coarse levels or grid), so what was derived from an
    /// earlier version is stale.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        unknowns: Unknowns,
        version: u64,
        mg: &Multigrid,
        b: &[f64],
        x: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> SolveStats;

    /// Forget everything derived from earlier hierarchies (the grid changed, and a
    /// version number may repeat).
    fn reset(&mut self);
}

/// Tolerances and limits of the two Krylov solves, and the advection limiter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForestFlowOptions {
    /// Relative residual of the viscous solve.
    pub viscous_tolerance: f64,
    /// Relative residual of the pressure solve.
    pub pressure_tolerance: f64,
    /// Iteration cap of each solve.
    pub max_iterations: usize,
    /// Limiter of the carried momentum.
    pub limiter: Limiter,
    /// The coarse levels of a multigrid hierarchy (Galerkin products and coarsest
    /// factor) are recomputed for a new operator only when some stored entry of the
    /// fine operator has moved by more than this fraction of its value (entries zero
    /// before count as moved) since they last were; otherwise only the finest level
    /// takes the new operator ([`CompositeMultigrid::update_finest`]). Either way the
    /// solve converges to its tolerance on the new operator; 0 recomputes on every
    /// change (the twin).
    pub coarse_refresh_drift: f64,
    /// Start the pressure-increment solve from the previous step's increment on the
    /// same grid instead of zero (the tolerance is relative to the right-hand side,
    /// so the converged increment meets the same criterion).
    pub warm_start_pressure: bool,
    /// The Gauss–Seidel ordering of both V-cycles' smoothers.
    pub smoother: Smoother,
}

impl Default for ForestFlowOptions {
    fn default() -> Self {
        Self {
            viscous_tolerance: 1e-10,
            pressure_tolerance: 1e-10,
            max_iterations: 500,
            limiter: Limiter::MonotonizedCentral,
            // Off by default: neither the stale coarse levels nor the last increment
            // are in a checkpoint, so with them a resumed run would differ from the
            // uninterrupted one below the solver tolerance instead of not at all.
            coarse_refresh_drift: 0.0,
            warm_start_pressure: false,
            smoother: Smoother::default(),
        }
    }
}

/// Which linear solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solve {
    /// The implicit viscous step.
    Viscous,
    /// The pressure Poisson equation of the correction.
    Pressure,
    /// The pressure balancing a force ([`ForestFlow::balance_pressure`]).
    Balance,
}

impl Solve {
    fn name(self) -> &'static str {
        match self {
            Solve::Viscous => "viscous",
            Solve::Pressure => "pressure",
            Solve::Balance => "pressure balance",
        }
    }
}

/// Why a step failed (the velocity and pressure are then left as they were).
#[derive(Clone, Debug, PartialEq)]
pub enum ForestFlowError {
    /// A Krylov solve did not reach its tolerance.
    NotConverged {
        /// Which solve.
        solve: Solve,
        /// What it did.
        stats: SolveStats,
        /// Simulated time at the start of the step.
        time: f64,
    },
    /// A face quantity is not finite: the explicit momentum of step 2
    /// (`ρ_f uⁿ/Δt − ρ_f A(uⁿ) − G pⁿ + f`) or the corrected velocity.
    NonFinite {
        /// Which quantity.
        field: &'static str,
        /// Index of the velocity unknown.
        face: usize,
        /// Its normal axis.
        axis: usize,
        /// Its centre.
        centre: [f64; 2],
        /// The value.
        value: f64,
        /// Simulated time at the start of the step.
        time: f64,
    },
    /// An input has the wrong length or a non-positive time step.
    BadInput(String),
}

impl std::fmt::Display for ForestFlowError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ForestFlowError::NotConverged { solve, stats, time } => write!(
                f,
                "t = {time}: the {} solve did not converge ({} iterations, relative \
                 residual {:e})",
                solve.name(),
                stats.iterations,
                stats.relative_residual
            ),
            ForestFlowError::NonFinite {
                field,
                face,
                axis,
                centre,
                value,
                time,
            } => write!(
                f,
                "t = {time}: {field} = {value} of u_{axis} on face {face} at {centre:?} is \
                 not finite"
            ),
            ForestFlowError::BadInput(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for ForestFlowError {}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForestStepReport {
    /// The viscous solve.
    pub viscous: SolveStats,
    /// The pressure solve.
    pub pressure: SolveStats,
    /// `‖V ⊙ D u*‖₂` before the correction.
    pub divergence_before: f64,
    /// `‖V ⊙ D u‖₂` after it.
    pub divergence_after: f64,
    /// Advective CFL number `max_f |u_f| Δt / h_f` of the old velocity (`h_f` the
    /// cell size of the face's depth along its normal).
    pub cfl: f64,
}

/// The coefficient fields and forcing of one step.
#[derive(Clone, Copy, Debug)]
pub struct ForestStepInput<'a> {
    /// Cell densities.
    pub rho: &'a [f64],
    /// Cell viscosities.
    pub mu: &'a [f64],
    /// Body force per unit volume at every velocity unknown (capillary forcing,
    /// gravity `ρ_f g`, …).
    pub body_force: &'a [f64],
    /// Time step.
    pub dt: f64,
    /// Simulated time at the start of the step (for messages).
    pub time: f64,
    /// The step before (`uⁿ⁻¹`, `Δtⁿ⁻¹`): with it the step is the variable-step
    /// second-order backward difference (BDF2) with the momentum advection
    /// extrapolated to `tⁿ⁺¹`; without it, backward Euler (see [`ForestFlow::step`]).
    pub previous: Option<PreviousStep<'a>>,
}

/// The velocity and step of the step before, for the second-order step.
#[derive(Clone, Copy, Debug)]
pub struct PreviousStep<'a> {
    /// `uⁿ⁻¹` on the grid's velocity unknowns.
    pub velocity: &'a [f64],
    /// `Δtⁿ⁻¹ > 0`.
    pub dt: f64,
}

struct Cached<T> {
    key: Vec<u64>,
    value: T,
}

fn key(parts: &[&[f64]]) -> Vec<u64> {
    parts
        .iter()
        .flat_map(|p| p.iter().map(|x| x.to_bits()))
        .collect()
}

/// Reusable state of the projection method on one composite grid: the momentum
/// stencils, the operators of the last coefficients and the multigrid hierarchies.
pub struct ForestFlow {
    grid: CompositeGrid,
    options: ForestFlowOptions,
    momentum: MomentumAdvection,
    viscous: Option<Cached<ViscousAssembly>>,
    pressure: Option<Cached<PressureAssembly>>,
    viscous_mg: Option<CompositeMultigrid>,
    pressure_mg: Option<CompositeMultigrid>,
    /// The fine operators' values the coarse levels were last computed from.
    viscous_reference: Vec<f64>,
    pressure_reference: Vec<f64>,
    /// How many times the coarse levels were recomputed (viscous, pressure).
    refreshes: [u64; 2],
    /// The last pressure increment (the warm start).
    last_increment: Option<Vec<f64>>,
    /// Wall-clock seconds of the last step's viscous and pressure phases.
    seconds: SolveSeconds,
    /// The version of the (viscous, pressure) hierarchies' operators, advanced on
    /// every refill ([`KrylovSolves::solve`]).
    versions: [u64; 2],
    /// Where the solves run, if not here ([`ForestFlow::set_split_solves`]).
    split: Option<Box<dyn KrylovSolves>>,
}

/// Wall-clock seconds of the phases of the last [`ForestFlow::step`] (measured with
/// `std::time::Instant`; reported, never compared).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveSeconds {
    /// Momentum advection, assembly and solve of the implicit viscous step.
    pub viscous: f64,
    /// Assembly and solve of the pressure Poisson equation and the correction.
    pub pressure: f64,
}

fn pressure_multigrid_options(smoother: Smoother) -> MultigridOptions {
    MultigridOptions {
        constant_null_space: true,
        smoother,
        ..Default::default()
    }
}

fn viscous_multigrid_options(smoother: Smoother) -> MultigridOptions {
    MultigridOptions {
        smoother,
        ..Default::default()
    }
}

/// The largest relative move `|a_k − r_k| / |r_k|` of the stored values `a` from the
/// reference `r` (infinite where `r_k = 0 ≠ a_k`).
pub fn relative_drift(a: &[f64], reference: &[f64]) -> f64 {
    a.iter()
        .zip(reference)
        .map(|(a, r)| {
            if a == r {
                0.0
            } else if *r == 0.0 {
                f64::INFINITY
            } else {
                ((a - r) / r).abs()
            }
        })
        .fold(0.0, f64::max)
}

/// Refresh `mg` for the new fine operator `a`: the whole hierarchy if `a` has moved
/// by more than `drift` from `reference` (which is then reset), else its finest level.
fn refresh(
    mg: &mut Option<CompositeMultigrid>,
    reference: &mut Vec<f64>,
    refreshes: &mut u64,
    drift: f64,
    new: impl FnOnce() -> CompositeMultigrid,
    a: &CsrMatrix,
) {
    match mg {
        Some(mg) => {
            let same = reference.len() == a.nnz();
            if same && relative_drift(a.values(), reference) <= drift {
                mg.update_finest(a);
                return;
            }
            mg.update(a);
        }
        None => *mg = Some(new()),
    }
    *refreshes += 1;
    reference.clear();
    reference.extend_from_slice(a.values());
}

/// `A x = b` by the split solves if there are any, else by `mg`'s serial `pcg`.
#[allow(clippy::too_many_arguments)]
fn krylov(
    split: &mut Option<Box<dyn KrylovSolves>>,
    unknowns: Unknowns,
    version: u64,
    mg: &CompositeMultigrid,
    a: &CsrMatrix,
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
) -> SolveStats {
    match split {
        Some(s) => s.solve(
            unknowns,
            version,
            mg.preconditioner(),
            b,
            x,
            tolerance,
            max_iterations,
        ),
        None => mg.solve(a, b, x, tolerance, max_iterations),
    }
}

fn weighted_norm(d: &[f64], v: &[f64]) -> f64 {
    d.iter()
        .zip(v)
        .map(|(d, v)| (d * v).powi(2))
        .sum::<f64>()
        .sqrt()
}

impl ForestFlow {
    /// A projection solver for `grid` (its wall velocities included).
    pub fn new(grid: &CompositeGrid, options: ForestFlowOptions) -> Self {
        Self {
            grid: grid.clone(),
            options,
            momentum: MomentumAdvection::new(grid, options.limiter),
            viscous: None,
            pressure: None,
            viscous_mg: None,
            pressure_mg: None,
            viscous_reference: Vec::new(),
            pressure_reference: Vec::new(),
            refreshes: [0; 2],
            last_increment: None,
            seconds: SolveSeconds::default(),
            versions: [0; 2],
            split: None,
        }
    }

    /// Run the Krylov solves by `solves` from now on (reset first). They equal the
    /// serial multicolour solves only, so the smoother must be
    /// [`Smoother::Multicolour`]: with another the split is refused and `solves`
    /// handed back.
    pub fn set_split_solves(
        &mut self,
        mut solves: Box<dyn KrylovSolves>,
    ) -> Result<(), Box<dyn KrylovSolves>> {
        if self.options.smoother != Smoother::Multicolour {
            return Err(solves);
        }
        solves.reset();
        self.split = Some(solves);
        Ok(())
    }

    /// The split solves, taken out (the serial `pcg` solves from now on).
    pub fn take_split_solves(&mut self) -> Option<Box<dyn KrylovSolves>> {
        self.split.take()
    }

    /// Whether the Krylov solves run split ([`ForestFlow::set_split_solves`]).
    pub fn is_split(&self) -> bool {
        self.split.is_some()
    }

    /// Wall-clock seconds of the phases of the last [`ForestFlow::step`].
    pub fn last_seconds(&self) -> SolveSeconds {
        self.seconds
    }

    /// The grid.
    pub fn grid(&self) -> &CompositeGrid {
        &self.grid
    }

    /// The options.
    pub fn options(&self) -> ForestFlowOptions {
        self.options
    }

    /// How many times the coarse levels of the (viscous, pressure) hierarchies were
    /// computed, their first build included ([`ForestFlowOptions::coarse_refresh_drift`]).
    pub fn coarse_refreshes(&self) -> [u64; 2] {
        self.refreshes
    }

    /// The momentum advection of this grid.
    pub fn momentum(&self) -> &MomentumAdvection {
        &self.momentum
    }

    fn check_lengths(
        &self,
        rho: &[f64],
        mu: Option<&[f64]>,
        force: &[f64],
    ) -> Result<(), ForestFlowError> {
        let (nc, nu) = (self.grid.cell_count(), self.grid.velocity_len());
        let bad = |what: &str, got: usize, want: usize| {
            Err(ForestFlowError::BadInput(format!(
                "{what} has {got} values, the grid has {want}"
            )))
        };
        if rho.len() != nc {
            return bad("density ρ", rho.len(), nc);
        }
        if let Some(mu) = mu {
            if mu.len() != nc {
                return bad("viscosity μ", mu.len(), nc);
            }
        }
        if force.len() != nu {
            return bad("body force", force.len(), nu);
        }
        Ok(())
    }

    /// The pressure operator and hierarchy for `rho` (kept if `rho` is unchanged).
    fn prepare_pressure(&mut self, rho: &[f64]) {
        let k = key(&[rho]);
        if self.pressure.as_ref().is_some_and(|c| c.key == k) {
            return;
        }
        let grid = &self.grid;
        // The pattern once per grid, the values per density field.
        let cached = self.pressure.get_or_insert_with(|| Cached {
            key: Vec::new(),
            value: PressureAssembly::new(grid),
        });
        let op = cached.value.refill(grid, rho);
        refresh(
            &mut self.pressure_mg,
            &mut self.pressure_reference,
            &mut self.refreshes[1],
            self.options.coarse_refresh_drift,
            || {
                CompositeMultigrid::new(
                    grid,
                    &op.matrix,
                    Unknowns::Cells,
                    pressure_multigrid_options(self.options.smoother),
                )
            },
            &op.matrix,
        );
        self.versions[1] += 1;
        cached.key = k;
    }

    fn prepare_viscous(&mut self, rho: &[f64], mu: &[f64], dt: f64) {
        let k = key(&[rho, mu, &[dt]]);
        if self.viscous.as_ref().is_some_and(|c| c.key == k) {
            return;
        }
        let grid = &self.grid;
        // The symbolic operator once per grid, its numbers per coefficient field.
        let cached = self.viscous.get_or_insert_with(|| Cached {
            key: Vec::new(),
            value: ViscousAssembly::new(grid),
        });
        let op = cached.value.refill(grid, mu, Some((rho, dt)));
        refresh(
            &mut self.viscous_mg,
            &mut self.viscous_reference,
            &mut self.refreshes[0],
            self.options.coarse_refresh_drift,
            || {
                CompositeMultigrid::new(
                    grid,
                    &op.matrix,
                    Unknowns::FaceVelocity,
                    viscous_multigrid_options(self.options.smoother),
                )
            },
            &op.matrix,
        );
        self.versions[0] += 1;
        cached.key = k;
    }

    /// The pressure `p` (zero volume mean) that balances the face force `f` in the
    /// fluid of density `rho`: `D β (f − G p) = 0`, so `β (f − G p)` is the
    /// divergence-free part of the acceleration `β f`; when `f` is a discrete
    /// gradient `G q`, `p = q` up to a constant and the solver tolerance (`time` is
    /// for messages).
    pub fn balance_pressure(
        &mut self,
        rho: &[f64],
        force: &[f64],
        time: f64,
    ) -> Result<(Vec<f64>, SolveStats), ForestFlowError> {
        self.check_lengths(rho, None, force)?;
        self.prepare_pressure(rho);
        let op = &self.pressure.as_ref().expect("prepared").value.operator();
        let accel: Vec<f64> = force
            .iter()
            .zip(&op.face_beta)
            .map(|(f, b)| f * b)
            .collect();
        let b = op.rhs(&self.grid.divergence(&accel));
        let mut p = vec![0.0; self.grid.cell_count()];
        let o = self.options;
        let stats = krylov(
            &mut self.split,
            Unknowns::Cells,
            self.versions[1],
            self.pressure_mg.as_ref().expect("prepared"),
            &op.matrix,
            &b,
            &mut p,
            o.pressure_tolerance,
            o.max_iterations,
        );
        if !stats.converged {
            return Err(ForestFlowError::NotConverged {
                solve: Solve::Balance,
                stats,
                time,
            });
        }
        op.fix_mean(&mut p);
        Ok((p, stats))
    }

    fn check_finite(
        &self,
        field: &'static str,
        v: &[f64],
        time: f64,
    ) -> Result<(), ForestFlowError> {
        match v.iter().position(|x| !x.is_finite()) {
            None => Ok(()),
            Some(k) => {
                let f = self.grid.faces()[k];
                Err(ForestFlowError::NonFinite {
                    field,
                    face: k,
                    axis: f.axis,
                    centre: f.centre,
                    value: v[k],
                    time,
                })
            }
        }
    }

    /// Advance `(u, p)` by one step; on error both are left unchanged.
    pub fn step(
        &mut self,
        u: &mut [f64],
        p: &mut [f64],
        input: ForestStepInput<'_>,
    ) -> Result<ForestStepReport, ForestFlowError> {
        let nu = self.grid.velocity_len();
        self.check_lengths(input.rho, Some(input.mu), input.body_force)?;
        if u.len() != nu || p.len() != self.grid.cell_count() {
            return Err(ForestFlowError::BadInput(format!(
                "velocity/pressure have {}/{} values, the grid has {}/{}",
                u.len(),
                p.len(),
                nu,
                self.grid.cell_count()
            )));
        }
        let (dt, time) = (input.dt, input.time);
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ForestFlowError::BadInput(format!(
                "time step Δt = {dt} is not positive and finite"
            )));
        }
        let o = self.options;
        let cfl = self
            .grid
            .faces()
            .iter()
            .zip(u.iter())
            .map(|(f, v)| v.abs() * dt / self.grid.cell_size(f.depth)[f.axis])
            .fold(0.0f64, f64::max);

        // 1–2: advection and the implicit viscous step. Backward Euler,
        // `ρ(u* − uⁿ)/Δt = −ρN(uⁿ) − Gpⁿ + ∇·μ(∇u*+∇u*ᵀ) + F`; or, with the step
        // before (ω = Δt/Δtⁿ⁻¹), the variable-step BDF2
        // `ρ[(1+2ω)u* − (1+ω)²uⁿ + ω²uⁿ⁻¹]/((1+ω)Δt) = −ρN(u_e) − Gpⁿ + ∇·μ(…) + F`,
        // `u_e = (1+ω)uⁿ − ωuⁿ⁻¹`: the same system as backward Euler from
        // `û = [(1+ω)²uⁿ − ω²uⁿ⁻¹]/(1+2ω)` over `Δt_e = Δt(1+ω)/(1+2ω)` (2Δt/3 at
        // ω = 1), whose projection then uses `Δt_e` too (the incremental
        // pressure-correction of Guermond, Minev & Shen 2006, second order in the
        // velocity).
        let started = std::time::Instant::now();
        let (start, extrapolated, dt) = match input.previous {
            None => (None, None, dt),
            Some(previous) => {
                if previous.velocity.len() != nu || !(previous.dt.is_finite() && previous.dt > 0.0)
                {
                    return Err(ForestFlowError::BadInput(format!(
                        "the previous step has {} velocities (the grid {nu}) and Δt = {}",
                        previous.velocity.len(),
                        previous.dt
                    )));
                }
                let w = dt / previous.dt;
                let (now, before) = ((1.0 + w) * (1.0 + w), w * w);
                let start: Vec<f64> = u
                    .iter()
                    .zip(previous.velocity)
                    .map(|(un, uo)| (now * un - before * uo) / (1.0 + 2.0 * w))
                    .collect();
                let extrapolated: Vec<f64> = u
                    .iter()
                    .zip(previous.velocity)
                    .map(|(un, uo)| (1.0 + w) * un - w * uo)
                    .collect();
                (
                    Some(start),
                    Some(extrapolated),
                    dt * (1.0 + w) / (1.0 + 2.0 * w),
                )
            }
        };
        let advection = self.momentum.rate(extrapolated.as_deref().unwrap_or(u));
        let start = start.as_deref().unwrap_or(u);
        let grad_p = self.grid.gradient(p);
        self.prepare_viscous(input.rho, input.mu, dt);
        let vop = self.viscous.as_ref().expect("prepared").value.operator();
        // ρ_f/Δt is the operator's mass term.
        let source: Vec<f64> = (0..nu)
            .map(|k| {
                vop.face_mass[k] * (start[k] - dt * advection[k]) - grad_p[k] + input.body_force[k]
            })
            .collect();
        self.check_finite("explicit momentum", &source, time)?;
        let b = vop.rhs(&source);
        let mut u_star = extrapolated.unwrap_or_else(|| u.to_vec());
        let viscous = krylov(
            &mut self.split,
            Unknowns::FaceVelocity,
            self.versions[0],
            self.viscous_mg.as_ref().expect("prepared"),
            &vop.matrix,
            &b,
            &mut u_star,
            o.viscous_tolerance,
            o.max_iterations,
        );
        if !viscous.converged {
            return Err(ForestFlowError::NotConverged {
                solve: Solve::Viscous,
                stats: viscous,
                time,
            });
        }

        let viscous_seconds = started.elapsed().as_secs_f64();
        let started = std::time::Instant::now();

        // 3: the pressure increment.
        self.prepare_pressure(input.rho);
        let pop = &self.pressure.as_ref().expect("prepared").value.operator();
        let div_star = self.grid.divergence(&u_star);
        let divergence_before = weighted_norm(&div_star, &pop.cell_volumes);
        let s: Vec<f64> = div_star.iter().map(|d| d / dt).collect();
        let bp = pop.rhs(&s);
        let mut phi = match (&self.last_increment, o.warm_start_pressure) {
            (Some(last), true) => last.clone(),
            _ => vec![0.0; self.grid.cell_count()],
        };
        let pressure = krylov(
            &mut self.split,
            Unknowns::Cells,
            self.versions[1],
            self.pressure_mg.as_ref().expect("prepared"),
            &pop.matrix,
            &bp,
            &mut phi,
            o.pressure_tolerance,
            o.max_iterations,
        );
        if !pressure.converged {
            return Err(ForestFlowError::NotConverged {
                solve: Solve::Pressure,
                stats: pressure,
                time,
            });
        }
        pop.fix_mean(&mut phi);

        // 4: the correction.
        let grad_phi = self.grid.gradient(&phi);
        for (k, uk) in u_star.iter_mut().enumerate() {
            *uk -= dt * pop.face_beta[k] * grad_phi[k];
        }
        self.check_finite("velocity", &u_star, time)?;
        let divergence_after = weighted_norm(&self.grid.divergence(&u_star), &pop.cell_volumes);
        u.copy_from_slice(&u_star);
        p.iter_mut().zip(&phi).for_each(|(p, f)| *p += f);
        if o.warm_start_pressure {
            self.last_increment = Some(phi);
        }
        self.seconds = SolveSeconds {
            viscous: viscous_seconds,
            pressure: started.elapsed().as_secs_f64(),
        };
        Ok(ForestStepReport {
            viscous,
            pressure,
            divergence_before,
            divergence_after,
            cfl,
        })
    }
}
