//! Flow validation problems with analytic answers, solved as steady states of the
//! implicit viscous operator `−∇·[μ(∇u+∇uᵀ)] = f` on the composite MAC grid of an
//! adaptive forest by multigrid-preconditioned CG, and their error measures.
//!
//! - **Poiseuille flow** under a uniform body force `G` along the flow, periodic
//!   along it, of constant viscosity `μ`:
//!   - plane channel ([`Channel::Plane`], `(x, y) ∈ [0, 1]²`, periodic in `x`, no-slip
//!     walls at `y = 0, 1`): `u = G y(1 − y)/(2μ)`, `v = 0`;
//!   - pipe ([`Channel::Pipe`], `(r, z) ∈ [0, 1]²` axisymmetric, axis at `r = 0`,
//!     no-slip wall at `r = 1`, periodic in `z`): `u_z = G(1 − r²)/(4μ)`, `u_r = 0`.
//!
//!   Measures ([`poiseuille`]): the relative L2 error of the axial component in the
//!   face-volume norm, `(Σ V_f (u_f − u(x_f))² / Σ V_f u(x_f)²)^½`, and the largest
//!   `|transverse component|`.
//! - **Two-layer Couette flow** ([`couette`]) in the plane channel: viscosity `μ₁`
//!   below `y = a` ([`COUETTE_INTERFACE`]) and `μ₂` above, bottom wall at rest, top
//!   wall moving at `U`. The shear stress is uniform, `τ = U / (a/μ₁ + (1 − a)/μ₂)`
//!   (layers in series), so `u = τ y/μ₁` for `y < a` and `u = τ a/μ₁ + τ(y − a)/μ₂`
//!   above, `v = 0`. Measure: `max_f |u_f − u(x_f)| / U` (and `|v_f| / U`).
//! - **Adapted against uniform** ([`relative_l2_distance`], [`max_distance`]): the
//!   adapted answer against the uniform answer at the adapted forest's finest depth,
//!   read at each adapted face centre ([`uniform_at`]).
//!
//! The forests ([`forest`]) have 4 × 4 root blocks of `n × n` cells, either unrefined
//! ([`Layout::Uniform`]) or refined once per region of a [`Layout`] (block-centre
//! predicates): a half-domain strip (coarse–fine faces along `x = 1/2`, normal to
//! the walls), a band around `y = 1/2` (coarse–fine faces parallel to the walls) and
//! a two-level patch with corners. Every adapted layout crosses the Couette layer
//! interface `y = 1/2` with coarse–fine faces. The functions return figures (errors,
//! iteration counts); the criteria they are judged by belong to the callers.

use super::forest_mac::CompositeGrid;
use super::forest_multigrid::CompositeMultigrid;
use super::forest_viscous::CompositeViscous;
use super::mac::FlowBoundary;
use super::multigrid::{MultigridOptions, Unknowns};
use crate::mesh::{BlockLayout, Boundary, Domain, Forest, Geometry, IVec, Mark};

/// Relative residual `‖b − A u‖ / ‖b‖` of the steady solves: far below the
/// discretisation errors measured (≥ 1e-8 at the sizes used), so the figures measure
/// the discretisation alone.
pub const SOLVER_TOLERANCE: f64 = 1e-12;
/// Iteration cap of the steady solves (multigrid-PCG takes tens).
pub const MAX_ITERATIONS: usize = 400;
/// Root blocks of every validation forest.
pub const ROOTS: [usize; 2] = [4, 4];
/// Viscosity `μ` of the Poiseuille problems.
pub const POISEUILLE_VISCOSITY: f64 = 0.7;
/// Body force `G` of the Poiseuille problems.
pub const POISEUILLE_FORCE: f64 = 1.3;
/// Height `a` of the Couette layer interface.
pub const COUETTE_INTERFACE: f64 = 0.5;
/// Speed `U` of the moving Couette wall (`y = 1`).
pub const COUETTE_WALL_SPEED: f64 = 1.0;

/// The two-layer Couette criterion, `max |u − u_exact| / U`: the piecewise-linear
/// profile with the layer interface on a face lies in the discrete space (each
/// layer's linear profile is reproduced by the MAC stencil, the harmonic face
/// viscosity carries the stress across the interface exactly), so what remains is
/// the multigrid-PCG solve stopped at its relative residual, amplified by the 1e5
/// viscosity contrast. Measured on adapted and uniform forests, either way up:
/// ≤ 9.3e-10 (the adapted answer against the uniform one: ≤ 2.9e-10).
pub const COUETTE_TOLERANCE: f64 = 1e-8;

/// The geometry of a Poiseuille problem (the plane channel also hosts Couette flow).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Plane channel: periodic in `x`, no-slip walls at `y = 0, 1`.
    Plane,
    /// Pipe: axisymmetric, axis at `r = 0`, no-slip wall at `r = 1`, periodic in `z`.
    Pipe,
}

impl Channel {
    /// Both geometries, plane first.
    pub const ALL: [Channel; 2] = [Channel::Plane, Channel::Pipe];

    /// `plane` or `pipe`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Plane => "plane",
            Channel::Pipe => "pipe",
        }
    }

    /// The unit-square mesh domain with its boundaries.
    pub fn domain(self) -> Domain<2> {
        let (boundaries, geometry) = match self {
            Channel::Plane => (
                [
                    [Boundary::Periodic, Boundary::Periodic],
                    [Boundary::Wall, Boundary::Wall],
                ],
                Geometry::Cartesian,
            ),
            Channel::Pipe => (
                [
                    [Boundary::SymmetryAxis, Boundary::Wall],
                    [Boundary::Periodic, Boundary::Periodic],
                ],
                Geometry::Axisymmetric,
            ),
        };
        Domain {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0],
            boundaries,
            geometry,
        }
    }

    /// The flow boundaries, `[axis][side]`.
    pub fn flow(self) -> [[FlowBoundary; 2]; 2] {
        match self {
            Channel::Plane => [
                [FlowBoundary::Periodic, FlowBoundary::Periodic],
                [FlowBoundary::NoSlip, FlowBoundary::NoSlip],
            ],
            Channel::Pipe => [
                [FlowBoundary::SymmetryAxis, FlowBoundary::NoSlip],
                [FlowBoundary::Periodic, FlowBoundary::Periodic],
            ],
        }
    }

    /// The axis of the flow: `x` in the channel, `z` (axis 1) in the pipe.
    pub fn axial(self) -> usize {
        match self {
            Channel::Plane => 0,
            Channel::Pipe => 1,
        }
    }

    /// The analytic axial velocity of Poiseuille flow at `x`.
    pub fn poiseuille_velocity(self, x: [f64; 2]) -> f64 {
        let (mu, g) = (POISEUILLE_VISCOSITY, POISEUILLE_FORCE);
        match self {
            Channel::Plane => g * x[1] * (1.0 - x[1]) / (2.0 * mu),
            Channel::Pipe => g * (1.0 - x[0] * x[0]) / (4.0 * mu),
        }
    }
}

/// A refinement layout of the unit square.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// No refinement.
    Uniform,
    /// Level 1 on `x < 1/2`.
    Strip,
    /// Level 1 on `1/4 < y < 3/4`.
    Band,
    /// Level 1 on `x < 1/2`, level 2 on `x < 1/4, 1/4 < y < 3/4`.
    Patch,
}

/// A region of refinement: whether a block whose centre is the argument is refined.
type Region = fn([f64; 2]) -> bool;

impl Layout {
    /// The adapted layouts.
    pub const ADAPTED: [Layout; 3] = [Layout::Strip, Layout::Band, Layout::Patch];

    /// `uniform`, `strip`, `band` or `patch`.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Uniform => "uniform",
            Layout::Strip => "strip",
            Layout::Band => "band",
            Layout::Patch => "patch",
        }
    }

    /// The regions refined in turn, one level each.
    fn regions(self) -> &'static [Region] {
        match self {
            Layout::Uniform => &[],
            Layout::Strip => &[|x| x[0] < 0.5],
            Layout::Band => &[|x| x[1] > 0.25 && x[1] < 0.75],
            Layout::Patch => &[
                |x| x[0] < 0.5,
                |x| x[0] < 0.25 && x[1] > 0.25 && x[1] < 0.75,
            ],
        }
    }

    /// Refinement levels above the roots at the finest.
    pub fn levels(self) -> u8 {
        self.regions().len() as u8
    }
}

/// The forest refined once more wherever `refine(block centre)` holds, `times` times.
pub fn refine_where(
    mut forest: Forest<2>,
    times: usize,
    refine: impl Fn([f64; 2]) -> bool,
) -> Forest<2> {
    for _ in 0..times {
        let marks: Vec<Mark> = forest
            .ids()
            .map(|id| {
                let g = forest.geometry(id);
                let lo = g.cell_lo(IVec([0, 0]));
                let n = g.n as f64;
                let c = [lo[0] + 0.5 * n * g.dx[0], lo[1] + 0.5 * n * g.dx[1]];
                if refine(c) {
                    Mark::Refine
                } else {
                    Mark::Keep
                }
            })
            .collect();
        forest = forest.adapt(&marks);
    }
    forest
}

/// The [`ROOTS`] forest of `n × n`-cell blocks over `channel`'s domain with `layout`.
pub fn forest(channel: Channel, layout: Layout, n: usize) -> Result<Forest<2>, String> {
    layout_forest(channel.domain(), layout, n)
}

/// The [`ROOTS`] forest of `n × n`-cell blocks over `domain` (the unit square, for
/// the layouts' regions to mean what they say) with `layout`.
pub fn layout_forest(domain: Domain<2>, layout: Layout, n: usize) -> Result<Forest<2>, String> {
    let mut f =
        Forest::uniform(domain, ROOTS, BlockLayout::new(n), 0).map_err(|e| e.to_string())?;
    for &r in layout.regions() {
        f = refine_where(f, 1, r);
    }
    Ok(f)
}

/// The [`ROOTS`] forest of `n × n`-cell blocks refined uniformly to `level`.
pub fn uniform_forest(channel: Channel, n: usize, level: u8) -> Result<Forest<2>, String> {
    Forest::uniform(channel.domain(), ROOTS, BlockLayout::new(n), level).map_err(|e| e.to_string())
}

/// The composite grid of `forest` with `channel`'s flow boundaries.
pub fn grid(channel: Channel, forest: &Forest<2>) -> Result<CompositeGrid, String> {
    CompositeGrid::from_forest(forest, channel.flow()).map_err(|e| e.to_string())
}

/// A converged steady velocity.
#[derive(Clone, Debug, PartialEq)]
pub struct SteadySolve {
    /// Face velocities.
    pub velocity: Vec<f64>,
    /// Multigrid-PCG iterations taken.
    pub iterations: usize,
}

/// The steady velocity of `−∇·[μ(∇u+∇uᵀ)] = f` for cell viscosities `mu` and the face
/// force `force` (per unit volume), by multigrid-PCG over the forest hierarchy to
/// [`SOLVER_TOLERANCE`]; an error if it does not get there in [`MAX_ITERATIONS`].
pub fn steady_velocity(
    grid: &CompositeGrid,
    mu: &[f64],
    force: &[f64],
) -> Result<SteadySolve, String> {
    let op = CompositeViscous::new(grid, mu, None);
    let b = op.rhs(force);
    let mg = CompositeMultigrid::new(
        grid,
        &op.matrix,
        Unknowns::FaceVelocity,
        MultigridOptions::default(),
    );
    let mut velocity = vec![0.0; grid.velocity_len()];
    let stats = mg.solve(
        &op.matrix,
        &b,
        &mut velocity,
        SOLVER_TOLERANCE,
        MAX_ITERATIONS,
    );
    if !stats.converged {
        return Err(format!(
            "the viscous solve on {} cells stopped at relative residual {:.2e} after {} \
             iterations (tolerance {SOLVER_TOLERANCE:e})",
            grid.cell_count(),
            stats.relative_residual,
            stats.iterations
        ));
    }
    Ok(SteadySolve {
        velocity,
        iterations: stats.iterations,
    })
}

/// What a Poiseuille solve measured.
#[derive(Clone, Debug, PartialEq)]
pub struct PoiseuilleResult {
    /// Relative L2 error of the axial component (face-volume norm).
    pub l2_error: f64,
    /// `max |transverse component|`.
    pub max_transverse: f64,
    /// Multigrid-PCG iterations of the solve.
    pub iterations: usize,
    /// Face velocities.
    pub velocity: Vec<f64>,
}

/// Poiseuille flow of `channel` on `grid` (whose boundaries must be `channel`'s).
pub fn poiseuille(channel: Channel, grid: &CompositeGrid) -> Result<PoiseuilleResult, String> {
    if grid.boundaries != channel.flow() {
        return Err(format!(
            "the grid's boundaries {:?} are not the {} channel's",
            grid.boundaries,
            channel.name()
        ));
    }
    let axial = channel.axial();
    let force: Vec<f64> = grid
        .faces()
        .iter()
        .map(|f| {
            if f.axis == axial {
                POISEUILLE_FORCE
            } else {
                0.0
            }
        })
        .collect();
    let solve = steady_velocity(grid, &vec![POISEUILLE_VISCOSITY; grid.cell_count()], &force)?;
    let w = grid.face_volumes();
    let (mut num, mut den, mut transverse) = (0.0, 0.0, 0.0f64);
    for (k, f) in grid.faces().iter().enumerate() {
        if f.axis == axial {
            let e = channel.poiseuille_velocity(f.centre);
            num += w[k] * (solve.velocity[k] - e).powi(2);
            den += w[k] * e * e;
        } else {
            transverse = transverse.max(solve.velocity[k].abs());
        }
    }
    Ok(PoiseuilleResult {
        l2_error: (num / den).sqrt(),
        max_transverse: transverse,
        iterations: solve.iterations,
        velocity: solve.velocity,
    })
}

/// What a two-layer Couette solve measured.
#[derive(Clone, Debug, PartialEq)]
pub struct CouetteResult {
    /// `max |u − u_exact| / U` over the faces (`|v| / U` on the transverse ones).
    pub max_error: f64,
    /// Multigrid-PCG iterations of the solve.
    pub iterations: usize,
    /// Face velocities.
    pub velocity: Vec<f64>,
}

/// The analytic two-layer Couette velocity at height `y`.
pub fn couette_velocity(y: f64, mu_low: f64, mu_high: f64) -> f64 {
    let (a, wall_u) = (COUETTE_INTERFACE, COUETTE_WALL_SPEED);
    let tau = wall_u / (a / mu_low + (1.0 - a) / mu_high);
    if y < a {
        tau * y / mu_low
    } else {
        tau * a / mu_low + tau * (y - a) / mu_high
    }
}

/// Two-layer Couette flow on `grid` (a plane-channel grid): viscosity `mu_low` in the
/// cells whose centre is below [`COUETTE_INTERFACE`], `mu_high` above; sets the top
/// wall's velocity to [`COUETTE_WALL_SPEED`].
pub fn couette(
    grid: &mut CompositeGrid,
    mu_low: f64,
    mu_high: f64,
) -> Result<CouetteResult, String> {
    if grid.boundaries != Channel::Plane.flow() {
        return Err(format!(
            "Couette flow needs the plane channel's boundaries, not {:?}",
            grid.boundaries
        ));
    }
    grid.wall_velocity[1][1] = COUETTE_WALL_SPEED;
    let mu: Vec<f64> = (0..grid.cell_count())
        .map(|k| {
            if grid.cell_centre(k)[1] < COUETTE_INTERFACE {
                mu_low
            } else {
                mu_high
            }
        })
        .collect();
    let solve = steady_velocity(grid, &mu, &vec![0.0; grid.velocity_len()])?;
    let max_error = grid
        .faces()
        .iter()
        .zip(&solve.velocity)
        .map(|(f, &v)| {
            let e = if f.axis == 0 {
                (v - couette_velocity(f.centre[1], mu_low, mu_high)).abs()
            } else {
                v.abs()
            };
            e / COUETTE_WALL_SPEED
        })
        .fold(0.0, f64::max);
    Ok(CouetteResult {
        max_error,
        iterations: solve.iterations,
        velocity: solve.velocity,
    })
}

/// The velocity `v` of the uniform grid (every cell at depth `uniform.max_depth()`,
/// at least the depth `d`) at the centre of the face `(a, d, f)` normal to `a`: the
/// uniform face through it if the depths agree, else the mean of the two uniform faces
/// on either side of the centre point along the face (a missing one, on a wall
/// normal to `a`, counts as 0). `None` if the grid has no face where one must be.
pub fn uniform_at(uniform: &CompositeGrid, v: &[f64], a: usize, d: u8, f: [i64; 2]) -> Option<f64> {
    let depth = uniform.max_depth();
    let levels = depth.checked_sub(d)?;
    if levels == 0 {
        return uniform.find_face(a, d, f).map(|i| v[i]);
    }
    let k = 1i64 << levels;
    let o = 1 - a;
    let mut lo = [0; 2];
    lo[a] = f[a] * k;
    lo[o] = f[o] * k + k / 2 - 1;
    let mut hi = lo;
    hi[o] += 1;
    let at = |p: [i64; 2]| uniform.find_face(a, depth, p).map_or(0.0, |i| v[i]);
    Some(0.5 * (at(lo) + at(hi)))
}

/// The uniform answer `v` at every face centre of `adapted`; an error if `uniform`
/// is not uniform or coarser than `adapted`.
fn uniform_at_faces(
    adapted: &CompositeGrid,
    uniform: &CompositeGrid,
    v: &[f64],
) -> Result<Vec<f64>, String> {
    let depth = uniform.max_depth();
    if uniform.cells().iter().any(|c| c.depth != depth) {
        return Err("the reference grid is not uniform".to_string());
    }
    adapted
        .faces()
        .iter()
        .map(|f| {
            uniform_at(uniform, v, f.axis, f.depth, f.index).ok_or_else(|| {
                format!(
                    "the uniform grid (depth {depth}) has no face at the adapted face of \
                     axis {}, depth {}, index {:?}",
                    f.axis, f.depth, f.index
                )
            })
        })
        .collect()
}

/// `‖u − v‖ / ‖v‖` in the face-volume norm of `adapted`, `u` the adapted answer and
/// `v` the uniform answer read at the adapted face centres by [`uniform_at`].
pub fn relative_l2_distance(
    adapted: &CompositeGrid,
    u: &[f64],
    uniform: &CompositeGrid,
    v: &[f64],
) -> Result<f64, String> {
    let v = uniform_at_faces(adapted, uniform, v)?;
    let w = adapted.face_volumes();
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..u.len() {
        num += w[k] * (u[k] - v[k]).powi(2);
        den += w[k] * v[k] * v[k];
    }
    Ok((num / den).sqrt())
}

/// `max_f |u_f − v(x_f)|` over the faces of `adapted`, `v` read by [`uniform_at`].
pub fn max_distance(
    adapted: &CompositeGrid,
    u: &[f64],
    uniform: &CompositeGrid,
    v: &[f64],
) -> Result<f64, String> {
    let v = uniform_at_faces(adapted, uniform, v)?;
    Ok(u.iter()
        .zip(&v)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max))
}

/// Observed orders `log₂(e_k / e_{k+1})` of errors at successive doublings.
pub fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}
