//! The projection step: the corrected velocity is divergence-free to the pressure
//! solver's tolerance (variable density 10×, viscosity 1e5, Cartesian and
//! axisymmetric), and the Taylor–Green vortex decays as `exp(−2νk²t)` with the error
//! falling under refinement.

use onsager_runtime::flow::mac::{FlowBoundary, MacGrid};
use onsager_runtime::flow::projection::{Projection, ProjectionOptions, StepInput};
use onsager_runtime::mesh::geometry::Geometry;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

use FlowBoundary::{FreeSlip, NoSlip, Periodic, SymmetryAxis};

#[test]
fn corrected_velocity_divergence_free_to_tolerance() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let tol = 1e-10;
    let cases = [
        (Geometry::Cartesian, [[NoSlip, FreeSlip], [NoSlip, NoSlip]]),
        (
            Geometry::Axisymmetric,
            [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]],
        ),
    ];
    for (geometry, bc) in cases {
        let mut g = MacGrid::new([32, 32], [0.0, 0.0], [1.0, 1.0], geometry, bc).unwrap();
        g.wall_velocity[1][0] = 0.3;
        let centres: Vec<[f64; 2]> = (0..32)
            .flat_map(|j| (0..32).map(move |i| (i, j)))
            .map(|(i, j)| g.cell_centre(i, j))
            .collect();
        let inside = |x: [f64; 2]| (x[0] - 0.3).powi(2) + (x[1] - 0.4).powi(2) < 0.09;
        let rho: Vec<f64> = centres
            .iter()
            .map(|&x| if inside(x) { 1.0 } else { 0.1 })
            .collect();
        let mu: Vec<f64> = centres
            .iter()
            .map(|&x| {
                if x[1] < 0.2 {
                    1e3
                } else if inside(x) {
                    1e-2
                } else {
                    1e-3
                }
            })
            .collect();
        let mut u: Vec<f64> = (0..g.velocity_len())
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let mut p = vec![0.0; g.cell_count()];
        let force: Vec<f64> = g
            .face_centres()
            .iter()
            .map(|&(c, _)| if c == 1 { -9.8 } else { 0.0 })
            .collect();
        let options = ProjectionOptions {
            pressure_tolerance: tol,
            ..Default::default()
        };
        let mut projection = Projection::new(&g, options);
        for step in 0..3 {
            let input = StepInput {
                rho: &rho,
                mu: &mu,
                body_force: &force,
                dt: 1e-3,
            };
            let report = projection.step(&mut u, &mut p, input);
            println!("{geometry:?} step {step}: {report:?}");
            assert!(report.viscous.converged && report.pressure.converged);
            assert!(report.divergence_before > 0.0);
            assert!(
                report.divergence_after <= 2.0 * tol * report.divergence_before,
                "{} vs {}",
                report.divergence_after,
                report.divergence_before
            );
            assert!(u.iter().chain(&p).all(|v| v.is_finite()));
        }
    }
}

/// Relative L2 error of the Taylor–Green vortex `u = (sin x cos y, −cos x sin y)
/// e^{−2νt}` on the periodic square `[0, 2π]²` at `t = 0.5`, Δt ∝ h.
fn taylor_green_error(n: usize) -> f64 {
    let nu = 0.1;
    let g = MacGrid::new(
        [n, n],
        [0.0, 0.0],
        [2.0 * PI, 2.0 * PI],
        Geometry::Cartesian,
        [[Periodic, Periodic], [Periodic, Periodic]],
    )
    .unwrap();
    let exact = |c: usize, x: [f64; 2], t: f64| {
        let decay = (-2.0 * nu * t).exp();
        if c == 0 {
            x[0].sin() * x[1].cos() * decay
        } else {
            -x[0].cos() * x[1].sin() * decay
        }
    };
    let faces = g.face_centres();
    let mut u: Vec<f64> = faces.iter().map(|&(c, x)| exact(c, x, 0.0)).collect();
    let mut p = vec![0.0; g.cell_count()];
    let rho = vec![1.0; g.cell_count()];
    let mu = vec![nu; g.cell_count()];
    let force = vec![0.0; g.velocity_len()];
    let steps = n / 2;
    let dt = 0.5 / steps as f64;
    let mut projection = Projection::new(&g, ProjectionOptions::default());
    for _ in 0..steps {
        let report = projection.step(
            &mut u,
            &mut p,
            StepInput {
                rho: &rho,
                mu: &mu,
                body_force: &force,
                dt,
            },
        );
        assert!(report.viscous.converged && report.pressure.converged);
    }
    let num: f64 = faces
        .iter()
        .zip(&u)
        .map(|(&(c, x), v)| (v - exact(c, x, 0.5)).powi(2))
        .sum();
    let den: f64 = faces.iter().map(|&(c, x)| exact(c, x, 0.5).powi(2)).sum();
    (num / den).sqrt()
}

#[test]
fn taylor_green_decay() {
    let errors: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| taylor_green_error(n))
        .collect();
    println!("Taylor–Green errors at t = 0.5: {errors:?}");
    // Backward Euler in time with Δt ∝ h: at least first order, and small.
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 1.8, "{errors:?}");
    }
    assert!(errors[2] < 1e-2, "{errors:?}");
}
