//! Multigrid-preconditioned CG over the forest hierarchy against faer's sparse direct
//! solver on small random adapted forests (1e-8 relative): the pressure operator
//! with a density ratio of 10 and the viscous operator with a viscosity ratio of 1e5,
//! with and without the mass term; the projection leaves a velocity divergence-free
//! to the solver's tolerance; reusing the hierarchy for new coefficients gives the
//! same answer, bit for bit, as a fresh one.

mod flow_forest_common;

use flow_forest_common::{cases, dot, grid, random_forest, random_vec};
use onsager_runtime::flow::direct;
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_multigrid::CompositeMultigrid;
use onsager_runtime::flow::forest_pressure::CompositePressure;
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::multigrid::{MultigridOptions, Unknowns};

fn norm(v: &[f64]) -> f64 {
    dot(v, v).sqrt()
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(a, b)| a - b).collect();
    norm(&d) / norm(b)
}

/// A drop-like two-phase field over a solid layer: `(ρ, μ)` with ratios 10 and 1e5.
fn coefficients(g: &CompositeGrid) -> (Vec<f64>, Vec<f64>) {
    (0..g.cell_count())
        .map(|k| {
            let x = g.cell_centre(k);
            let solid = x[1] < 0.3;
            let drop = x[0] * x[0] + (x[1] - 0.3).powi(2) < 0.4 * 0.4;
            let rho = if solid || drop { 1.0 } else { 0.1 };
            let mu = if solid {
                1e5
            } else if drop {
                1.0
            } else {
                0.1
            };
            (rho, mu)
        })
        .unzip()
}

fn pressure_options() -> MultigridOptions {
    MultigridOptions {
        constant_null_space: true,
        ..Default::default()
    }
}

#[test]
fn pressure_multigrid_matches_direct() {
    for case in cases() {
        for seed in 0..2u64 {
            let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 100 + seed);
            let g = grid(&case, &forest);
            let (rho, _) = coefficients(&g);
            let op = CompositePressure::new(&g, &rho);
            let b = op.rhs(&random_vec(g.cell_count(), seed));
            let mg = CompositeMultigrid::new(&g, &op.matrix, Unknowns::Cells, pressure_options());
            let mut x = vec![0.0; b.len()];
            let stats = mg.solve(&op.matrix, &b, &mut x, 1e-12, 200);
            assert!(stats.converged, "{}: {stats:?}", case.name);
            let mut xd = direct::solve_constant_null_space(&op.matrix, &b).unwrap();
            op.fix_mean(&mut x);
            op.fix_mean(&mut xd);
            let err = rel_diff(&x, &xd);
            println!(
                "{} seed {seed}: {} cells, levels {:?}, {} iterations, MG vs direct {err:.1e}",
                case.name,
                g.cell_count(),
                mg.level_sizes(),
                stats.iterations
            );
            assert!(err <= 1e-8, "{}: {err:e}", case.name);
        }
    }
}

#[test]
fn viscous_multigrid_matches_direct() {
    for case in cases() {
        let steady_ok = !case
            .flow
            .iter()
            .all(|s| s.iter().all(|&b| b == FlowBoundary::Periodic));
        for seed in 0..2u64 {
            let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 200 + seed);
            let mut g = grid(&case, &forest);
            g.wall_velocity[1][1] = 0.7;
            let (rho, mu) = coefficients(&g);
            for mass in [Some((rho.as_slice(), 1e-3)), None] {
                if mass.is_none() && !steady_ok {
                    continue;
                }
                let op = CompositeViscous::new(&g, &mu, mass);
                assert!(op.matrix.asymmetry() < 1e-14, "{}", case.name);
                let b = op.rhs(&random_vec(g.velocity_len(), seed));
                let mg = CompositeMultigrid::new(
                    &g,
                    &op.matrix,
                    Unknowns::FaceVelocity,
                    MultigridOptions::default(),
                );
                let mut x = vec![0.0; b.len()];
                let stats = mg.solve(&op.matrix, &b, &mut x, 1e-12, 500);
                assert!(stats.converged, "{}: {stats:?}", case.name);
                let xd = direct::solve_spd(&op.matrix, &b).unwrap();
                let err = rel_diff(&x, &xd);
                println!(
                    "{} seed {seed} mass {}: {} unknowns, {} iterations, MG vs direct {err:.1e}",
                    case.name,
                    mass.is_some(),
                    g.velocity_len(),
                    stats.iterations
                );
                assert!(err <= 1e-8, "{}: {err:e}", case.name);
            }
        }
    }
}

#[test]
fn projection_is_divergence_free_to_the_solver_tolerance() {
    let tol = 1e-10;
    for case in cases() {
        let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 300);
        let g = grid(&case, &forest);
        let (rho, _) = coefficients(&g);
        let dt = 0.01;
        let op = CompositePressure::new(&g, &rho);
        let mg = CompositeMultigrid::new(&g, &op.matrix, Unknowns::Cells, pressure_options());
        let mut u = random_vec(g.velocity_len(), 301);
        let v = &op.cell_volumes;
        let weighted = |d: &[f64]| norm(&d.iter().zip(v).map(|(d, v)| d * v).collect::<Vec<_>>());
        let div_star = g.divergence(&u);
        let before = weighted(&div_star);
        let s: Vec<f64> = div_star.iter().map(|d| d / dt).collect();
        let b = op.rhs(&s);
        let mut phi = vec![0.0; g.cell_count()];
        let stats = mg.solve(&op.matrix, &b, &mut phi, tol, 200);
        assert!(stats.converged);
        let grad = g.gradient(&phi);
        for k in 0..u.len() {
            u[k] -= dt * op.face_beta[k] * grad[k];
        }
        let after = weighted(&g.divergence(&u));
        println!(
            "{}: ‖V D u*‖ = {before:.2e}, ‖V D u‖ = {after:.2e} ({} iterations)",
            case.name, stats.iterations
        );
        assert!(
            after <= 1.01 * tol * before,
            "{}: {after:e} vs {before:e}",
            case.name
        );
    }
}

#[test]
fn reused_hierarchy_equals_fresh_one() {
    let case = cases()[3];
    let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 400);
    let g = grid(&case, &forest);
    let (rho, mu) = coefficients(&g);
    let op1 = CompositeViscous::new(&g, &mu, Some((&rho, 1e-2)));
    let mu2: Vec<f64> = mu.iter().map(|m| m * 3.0).collect();
    let op2 = CompositeViscous::new(&g, &mu2, Some((&rho, 1e-3)));
    let mut reused =
        CompositeMultigrid::new(&g, &op1.matrix, Unknowns::FaceVelocity, Default::default());
    reused.update(&op2.matrix);
    let fresh =
        CompositeMultigrid::new(&g, &op2.matrix, Unknowns::FaceVelocity, Default::default());
    let b = op2.rhs(&random_vec(g.velocity_len(), 401));
    let mut x1 = vec![0.0; b.len()];
    let mut x2 = vec![0.0; b.len()];
    let s1 = reused.solve(&op2.matrix, &b, &mut x1, 1e-10, 200);
    let s2 = fresh.solve(&op2.matrix, &b, &mut x2, 1e-10, 200);
    assert!(s1.converged && s1.iterations > 0);
    assert_eq!(s1, s2);
    assert_eq!(x1, x2);
}
