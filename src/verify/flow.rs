//! Flow validation: steady states of the implicit viscous operator
//! `−∇·[μ(∇u+∇uᵀ)] = f` on the MAC grid, solved by multigrid-preconditioned CG,
//! against analytic profiles.
//!
//! - `poiseuille`: a body force `G` along the axis of a plane channel (walls at
//!   `y = 0, 1`, `u = G y(1 − y)/(2μ)`) and of a pipe (axis `r = 0`, wall at `r = 1`,
//!   `u_z = G(1 − r²)/(4μ)`), periodic along the flow. Four checks: for each geometry
//!   the relative L2 error (face-volume weighted) at the finest resolution, ≤ 1e-3
//!   (`poiseuille_plane_l2`, `poiseuille_pipe_l2`), and the observed order between
//!   successive doublings farthest from 2, within 2 ± 0.2 (`poiseuille_plane_order`,
//!   `poiseuille_pipe_order`).
//! - `couette`: two layers of viscosities 1 and 1e5 (each one below in turn) between a
//!   wall at rest and one moving at `U`; the shear stress `τ = U / Σ hᵢ/μᵢ` is uniform,
//!   so the profile is piecewise linear. One check (`couette`): the largest
//!   `|u − u_exact| / U` over both layer orders and every resolution, ≤ 1e-3.

use onsager_runtime::flow::mac::{FlowBoundary, MacGrid};
use onsager_runtime::flow::multigrid::{pcg, Multigrid, MultigridOptions, Unknowns};
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::geometry::Geometry;

use super::{Case, CaseReport, Check, Size};
use FlowBoundary::{NoSlip, Periodic, SymmetryAxis};

/// The registered flow cases, in the order they run.
pub const CASES: &[Case] = &[
    Case {
        name: "poiseuille",
        summary: "body-force-driven plane channel and pipe against the parabola: \
                  L2 error ≤ 1e-3 and observed order 2 ± 0.2",
        run: poiseuille,
    },
    Case {
        name: "couette",
        summary: "two-layer shear flow, viscosity ratio 1e5, against the piecewise-linear \
                  profile: max error ≤ 1e-3 of the wall speed",
        run: couette,
    },
];

/// Relative residual of the steady solves: far below the discretisation errors
/// checked (≥ 1e-7 at the finest size), so they measure the discretisation alone.
const SOLVER_TOLERANCE: f64 = 1e-12;
/// Iteration cap of the steady solves (multigrid-PCG takes tens).
const MAX_ITERATIONS: usize = 200;

/// The steady velocity `u` of `−∇·[μ(∇u+∇uᵀ)] = f` for cell viscosities `mu` and the
/// face force `force` (per unit volume), by multigrid-preconditioned CG to
/// [`SOLVER_TOLERANCE`]; an error if it does not get there.
pub fn steady_velocity(grid: &MacGrid, mu: &[f64], force: &[f64]) -> Result<Vec<f64>, String> {
    let op = ViscousOperator::new(grid, mu, None);
    let b = op.rhs(force);
    let mg = Multigrid::new(
        grid,
        &op.matrix,
        Unknowns::FaceVelocity,
        MultigridOptions::default(),
    );
    let mut u = vec![0.0; grid.velocity_len()];
    let stats = pcg(
        &op.matrix,
        &b,
        &mut u,
        &mg,
        SOLVER_TOLERANCE,
        MAX_ITERATIONS,
        false,
    );
    if !stats.converged {
        return Err(format!(
            "the viscous solve on {}×{} cells stopped at relative residual {:.2e} after {} \
             iterations (tolerance {SOLVER_TOLERANCE:e})",
            grid.n[0], grid.n[1], stats.relative_residual, stats.iterations
        ));
    }
    Ok(u)
}

/// Resolutions across the profile and cells along the (periodic) flow direction.
fn resolutions(size: Size, small: &[usize]) -> Vec<[usize; 2]> {
    match size {
        // The tests' sizes: 4 cells along the flow, whose profile does not vary there.
        Size::Small => small.iter().map(|&n| [n, 4]).collect(),
        // Square cells on the 1 × 1/4 domain.
        Size::Full => [32, 64, 128, 256, 512, 1024]
            .iter()
            .map(|&n| [n, n / 4])
            .collect(),
    }
}

/// The relative L2 error of the axial velocity of Poiseuille flow with `n_across`
/// cells across the channel (or pipe radius) and `n_along` along it.
pub fn poiseuille_error(
    n_across: usize,
    n_along: usize,
    geometry: Geometry,
) -> Result<f64, String> {
    let (mu, gforce) = (0.7, 1.3);
    let (grid, axial) = match geometry {
        Geometry::Cartesian => (
            MacGrid::new(
                [n_along, n_across],
                [0.0, 0.0],
                [0.25, 1.0],
                geometry,
                [[Periodic, Periodic], [NoSlip, NoSlip]],
            ),
            0,
        ),
        Geometry::Axisymmetric => (
            MacGrid::new(
                [n_across, n_along],
                [0.0, 0.0],
                [1.0, 0.25],
                geometry,
                [[SymmetryAxis, NoSlip], [Periodic, Periodic]],
            ),
            1,
        ),
    };
    let grid = grid.map_err(|e| e.to_string())?;
    let exact = |x: [f64; 2]| match geometry {
        Geometry::Cartesian => gforce * x[1] * (1.0 - x[1]) / (2.0 * mu),
        Geometry::Axisymmetric => gforce * (1.0 - x[0] * x[0]) / (4.0 * mu),
    };
    let faces = grid.face_centres();
    let force: Vec<f64> = faces
        .iter()
        .map(|&(c, _)| if c == axial { gforce } else { 0.0 })
        .collect();
    let u = steady_velocity(&grid, &vec![mu; grid.cell_count()], &force)?;
    let w = grid.face_volumes();
    let (mut num, mut den) = (0.0, 0.0);
    for (k, &(c, x)) in faces.iter().enumerate() {
        if c == axial {
            num += w[k] * (u[k] - exact(x)).powi(2);
            den += w[k] * exact(x).powi(2);
        }
    }
    Ok((num / den).sqrt())
}

fn poiseuille(size: Size) -> Result<CaseReport, String> {
    let mut report = CaseReport::default();
    for (label, geometry) in [
        ("plane", Geometry::Cartesian),
        ("pipe", Geometry::Axisymmetric),
    ] {
        let sizes = resolutions(size, &[16, 32, 64]);
        let mut errors = Vec::with_capacity(sizes.len());
        for &[across, along] in &sizes {
            let e = poiseuille_error(across, along, geometry)?;
            report.details.push(format!(
                "{label} {across}×{along}: relative L2 error {e:.3e}"
            ));
            errors.push(e);
        }
        let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        report.details.push(format!(
            "{label} observed orders: {}",
            orders
                .iter()
                .map(|o| format!("{o:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        let finest = *errors.last().expect("at least two resolutions");
        let n_finest = sizes.last().expect("at least two resolutions")[0];
        report.checks.push(Check {
            name: format!("poiseuille_{label}_l2"),
            figure: finest,
            criterion: format!("relative L2 error at n = {n_finest} ≤ 1e-3"),
            pass: finest <= 1e-3,
        });
        let worst = orders.iter().copied().fold(2.0f64, |w, o| {
            if (o - 2.0).abs() > (w - 2.0).abs() {
                o
            } else {
                w
            }
        });
        let across: Vec<String> = sizes.iter().map(|s| s[0].to_string()).collect();
        report.checks.push(Check {
            name: format!("poiseuille_{label}_order"),
            figure: worst,
            criterion: format!(
                "observed order between successive n = {} within 2 ± 0.2 (figure: the farthest \
                 from 2)",
                across.join(", ")
            ),
            pass: orders.iter().all(|o| (o - 2.0).abs() <= 0.2),
        });
    }
    Ok(report)
}

/// Max `|u − u_exact| / U` (and `|v| / U` for the transverse component) of two-layer
/// Couette flow: viscosity `mu_low` below `y = 1/2` and `mu_high` above, bottom wall at
/// rest, top wall moving at `U`, on `n_across` × `n_along` cells.
pub fn couette_error(
    n_across: usize,
    n_along: usize,
    mu_low: f64,
    mu_high: f64,
) -> Result<f64, String> {
    let (a, wall_u) = (0.5, 1.0);
    let mut grid = MacGrid::new(
        [n_along, n_across],
        [0.0, 0.0],
        [0.25, 1.0],
        Geometry::Cartesian,
        [[Periodic, Periodic], [NoSlip, NoSlip]],
    )
    .map_err(|e| e.to_string())?;
    grid.wall_velocity[1][1] = wall_u;
    let mu: Vec<f64> = (0..grid.n[1])
        .flat_map(|j| (0..grid.n[0]).map(move |i| (i, j)))
        .map(|(i, j)| {
            if grid.cell_centre(i, j)[1] < a {
                mu_low
            } else {
                mu_high
            }
        })
        .collect();
    let u = steady_velocity(&grid, &mu, &vec![0.0; grid.velocity_len()])?;
    let tau = wall_u / (a / mu_low + (1.0 - a) / mu_high);
    let exact = |y: f64| {
        if y < a {
            tau * y / mu_low
        } else {
            tau * a / mu_low + tau * (y - a) / mu_high
        }
    };
    Ok(grid
        .face_centres()
        .iter()
        .zip(&u)
        .map(|(&(c, x), &v)| if c == 0 { (v - exact(x[1])).abs() } else { v.abs() } / wall_u)
        .fold(0.0, f64::max))
}

fn couette(size: Size) -> Result<CaseReport, String> {
    let mut report = CaseReport::default();
    let sizes = resolutions(size, &[16, 32]);
    let mut worst = 0.0f64;
    for &[across, along] in &sizes {
        for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
            let e = couette_error(across, along, lo, hi)?;
            report.details.push(format!(
                "{across}×{along}, μ below {lo:e}, above {hi:e}: max error {e:.3e} of U"
            ));
            worst = worst.max(e);
        }
    }
    let across: Vec<String> = sizes.iter().map(|s| s[0].to_string()).collect();
    report.checks.push(Check {
        name: "couette".to_string(),
        figure: worst,
        criterion: format!(
            "max |u − u_exact| / U ≤ 1e-3, viscosity ratio 1e5 either way up, n = {}",
            across.join(", ")
        ),
        pass: worst <= 1e-3,
    });
    Ok(report)
}
