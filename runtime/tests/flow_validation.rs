//! Flow validation cases at test size: Poiseuille flow in a plane channel and a pipe
//! (steady state of the viscous step under a body force against the analytic
//! parabola; L2 error ≤ 1e-3 relative and observed order 2 ± 0.2), and two-layer
//! Couette flow with a 1e5 viscosity ratio against the piecewise-linear profile. All
//! solves are multigrid-PCG.

use onsager_runtime::flow::mac::{FlowBoundary, MacGrid};
use onsager_runtime::flow::multigrid::{pcg, Multigrid, MultigridOptions, Unknowns};
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::geometry::Geometry;

use FlowBoundary::{NoSlip, Periodic, SymmetryAxis};

const TOL: f64 = 1e-12;

/// The steady viscous solve `−∇·[μ(∇u+∇uᵀ)] = f` by MG-PCG.
fn steady(g: &MacGrid, mu: &[f64], force: &[f64]) -> Vec<f64> {
    let op = ViscousOperator::new(g, mu, None);
    let b = op.rhs(force);
    let mg = Multigrid::new(
        g,
        &op.matrix,
        Unknowns::FaceVelocity,
        MultigridOptions::default(),
    );
    let mut u = vec![0.0; g.velocity_len()];
    let stats = pcg(&op.matrix, &b, &mut u, &mg, TOL, 200, false);
    assert!(stats.converged, "{stats:?}");
    u
}

/// `(relative L2 error of the axial component, max |transverse component|)`.
fn poiseuille_error(n: usize, geometry: Geometry) -> (f64, f64) {
    let (mu, gforce) = (0.7, 1.3);
    // Plane: periodic in x, walls at y = 0, 1, u = G y(1 − y)/(2μ).
    // Pipe: axis at r = 0, wall at r = 1, periodic in z, u_z = G (1 − r²)/(4μ).
    let (g, axial) = match geometry {
        Geometry::Cartesian => (
            MacGrid::new(
                [4, n],
                [0.0, 0.0],
                [0.25, 1.0],
                geometry,
                [[Periodic, Periodic], [NoSlip, NoSlip]],
            ),
            0,
        ),
        Geometry::Axisymmetric => (
            MacGrid::new(
                [n, 4],
                [0.0, 0.0],
                [1.0, 0.25],
                geometry,
                [[SymmetryAxis, NoSlip], [Periodic, Periodic]],
            ),
            1,
        ),
    };
    let g = g.unwrap();
    let exact = |x: [f64; 2]| match geometry {
        Geometry::Cartesian => gforce * x[1] * (1.0 - x[1]) / (2.0 * mu),
        Geometry::Axisymmetric => gforce * (1.0 - x[0] * x[0]) / (4.0 * mu),
    };
    let faces = g.face_centres();
    let force: Vec<f64> = faces
        .iter()
        .map(|&(c, _)| if c == axial { gforce } else { 0.0 })
        .collect();
    let u = steady(&g, &vec![mu; g.cell_count()], &force);
    let w = g.face_volumes();
    let (mut num, mut den, mut transverse) = (0.0, 0.0, 0.0f64);
    for (k, &(c, x)) in faces.iter().enumerate() {
        if c == axial {
            num += w[k] * (u[k] - exact(x)).powi(2);
            den += w[k] * exact(x).powi(2);
        } else {
            transverse = transverse.max(u[k].abs());
        }
    }
    ((num / den).sqrt(), transverse)
}

#[test]
fn poiseuille_plane_and_pipe() {
    for geometry in [Geometry::Cartesian, Geometry::Axisymmetric] {
        let results: Vec<(f64, f64)> = [16, 32, 64]
            .iter()
            .map(|&n| poiseuille_error(n, geometry))
            .collect();
        let errors: Vec<f64> = results.iter().map(|r| r.0).collect();
        let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!("poiseuille {geometry:?}: errors {errors:?}, observed orders {orders:?}");
        for &(_, transverse) in &results {
            assert!(transverse < 1e-10, "transverse velocity {transverse:e}");
        }
        assert!(*errors.last().unwrap() <= 1e-3, "{errors:?}");
        for o in orders {
            assert!((o - 2.0).abs() <= 0.2, "observed order {o}");
        }
    }
}

/// Max |u − u_exact| / U for two layers of viscosity `mu_low` (y < a) and `mu_high`,
/// bottom wall at rest, top wall moving at `U`.
fn couette_error(n: usize, mu_low: f64, mu_high: f64) -> f64 {
    let (a, wall_u) = (0.5, 1.0);
    let mut g = MacGrid::new(
        [4, n],
        [0.0, 0.0],
        [0.25, 1.0],
        Geometry::Cartesian,
        [[Periodic, Periodic], [NoSlip, NoSlip]],
    )
    .unwrap();
    g.wall_velocity[1][1] = wall_u;
    let mu: Vec<f64> = (0..g.n[1])
        .flat_map(|j| (0..g.n[0]).map(move |i| (i, j)))
        .map(|(i, j)| {
            if g.cell_centre(i, j)[1] < a {
                mu_low
            } else {
                mu_high
            }
        })
        .collect();
    let u = steady(&g, &mu, &vec![0.0; g.velocity_len()]);
    // Uniform shear stress τ through layers in series.
    let tau = wall_u / (a / mu_low + (1.0 - a) / mu_high);
    let exact = |y: f64| {
        if y < a {
            tau * y / mu_low
        } else {
            tau * a / mu_low + tau * (y - a) / mu_high
        }
    };
    g.face_centres()
        .iter()
        .zip(&u)
        .map(|(&(c, x), &v)| if c == 0 { (v - exact(x[1])).abs() } else { v.abs() } / wall_u)
        .fold(0.0, f64::max)
}

#[test]
fn two_layer_couette_viscosity_ratio_1e5() {
    for n in [16, 32] {
        for (lo, hi) in [(1.0, 1e5), (1e5, 1.0)] {
            let err = couette_error(n, lo, hi);
            println!("couette n = {n}, μ = ({lo:e}, {hi:e}): max error {err:.2e} of U");
            assert!(err <= 1e-3, "{err:e}");
        }
    }
}
