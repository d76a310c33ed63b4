//! The per-step numeric refills against their slow twins: the viscous operator's
//! symbolic assembly refilled for new μ, ρ, Δt ([`ViscousAssembly`]) against
//! [`CompositeViscous::new`] entry by entry, the pressure operator refilled for a new
//! ρ against [`CompositePressure::new`], and the Galerkin hierarchy refilled for
//! a new fine operator against one built from scratch, on uniform and adapted
//! composite grids, Cartesian and axisymmetric, with a 1e5 viscosity contrast; and a
//! projection step on a grid large enough for the row-parallel products, byte for
//! byte with one and two threads.

mod flow_forest_common;

use flow_forest_common::{bits, cases, grid, in_pools, random_forest, random_vec};
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_multigrid::CompositeMultigrid;
use onsager_runtime::flow::forest_pressure::{CompositePressure, PressureAssembly};
use onsager_runtime::flow::forest_projection::{ForestFlow, ForestFlowOptions, ForestStepInput};
use onsager_runtime::flow::forest_viscous::{CompositeViscous, ViscousAssembly};
use onsager_runtime::flow::mac::FlowBoundary;
use onsager_runtime::flow::multigrid::{MultigridOptions, Unknowns};
use onsager_runtime::flow::sparse::CsrMatrix;
use onsager_runtime::mesh::{BlockLayout, Forest};

/// Seeded cell viscosities spanning `[1, 1e5]` (log-uniform) and densities in
/// `[1, 10]`.
fn coefficients(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mu = random_vec(n, seed)
        .iter()
        .map(|x| 10f64.powf(2.5 * (x + 1.0)))
        .collect();
    let rho = random_vec(n, seed + 1)
        .iter()
        .map(|x| 1.0 + 4.5 * (x + 1.0))
        .collect();
    (mu, rho)
}

/// Same pattern and every entry within `1e-14` of the twin's, relative to it.
fn assert_same_matrix(got: &CsrMatrix, want: &CsrMatrix, what: &str) {
    assert!(got.same_pattern(want), "{what}: patterns differ");
    for (k, (g, w)) in got.values().iter().zip(want.values()).enumerate() {
        assert!(
            (g - w).abs() <= 1e-14 * w.abs(),
            "{what}: value slot {k}: {g:e} vs {w:e}"
        );
    }
}

fn assert_same_vec(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-14 * w.abs(),
            "{what}[{k}]: {g:e} vs {w:e}"
        );
    }
}

fn assert_same_operator(got: &CompositeViscous, want: &CompositeViscous, what: &str) {
    assert_same_matrix(&got.matrix, &want.matrix, what);
    assert_same_vec(&got.boundary_rhs, &want.boundary_rhs, what);
    assert_same_vec(&got.face_volumes, &want.face_volumes, what);
    assert_same_vec(&got.face_mass, &want.face_mass, what);
}

/// The uniform and two adapted grids of every case, the bottom wall moving.
fn grids() -> Vec<(String, CompositeGrid)> {
    let mut out = Vec::new();
    for case in cases() {
        let uniform =
            Forest::uniform(case.domain, [2, 3], BlockLayout::new(4), 1).expect("valid domain");
        let mut forests = vec![("uniform".to_string(), uniform)];
        for seed in 0..2 {
            forests.push((
                format!("adapted {seed}"),
                random_forest(case.domain, [2, 3], 4, 3, 4, 900 + seed),
            ));
        }
        for (kind, forest) in forests {
            let mut g = grid(&case, &forest);
            g.wall_velocity[1][0] = 0.7;
            out.push((format!("{} {kind}", case.name), g));
        }
    }
    out
}

#[test]
fn viscous_refill_matches_the_assembly_from_scratch() {
    for (name, g) in grids() {
        let nc = g.cell_count();
        let mut assembly = ViscousAssembly::new(&g);
        assert_same_operator(
            assembly.operator(),
            &CompositeViscous::new(&g, &vec![1.0; nc], None),
            &format!("{name}: unit steady"),
        );
        let mut nonzero_rhs = false;
        for (round, dt) in [1e-3, 1e-3, 2.5e-4].into_iter().enumerate() {
            let (mu, rho) = coefficients(nc, 40 + 2 * round as u64);
            for mass in [Some((rho.as_slice(), dt)), None] {
                let want = CompositeViscous::new(&g, &mu, mass);
                let got = assembly.refill(&g, &mu, mass);
                let what = format!("{name}: round {round}, mass {}", mass.is_some());
                assert_same_operator(got, &want, &what);
                nonzero_rhs |= want.boundary_rhs.iter().any(|b| *b != 0.0);
            }
        }
        if g.boundaries[1][0] == FlowBoundary::NoSlip {
            assert!(
                nonzero_rhs,
                "{name}: the moving wall enters the right-hand side"
            );
        }
    }
}

#[test]
fn pressure_refill_matches_the_assembly_from_scratch() {
    for (name, g) in grids() {
        let mut assembly = PressureAssembly::new(&g);
        for round in 0..3 {
            let (_, rho) = coefficients(g.cell_count(), 80 + round);
            let want = CompositePressure::new(&g, &rho);
            let got = assembly.refill(&g, &rho);
            let what = format!("{name}: round {round}");
            assert_same_matrix(&got.matrix, &want.matrix, &what);
            assert_same_vec(&got.face_beta, &want.face_beta, &what);
            assert_same_vec(&got.cell_volumes, &want.cell_volumes, &what);
        }
    }
}

#[test]
fn galerkin_refill_matches_the_hierarchy_from_scratch() {
    for (name, g) in grids() {
        let nc = g.cell_count();
        let (mu0, rho0) = coefficients(nc, 60);
        let (mu1, rho1) = coefficients(nc, 62);
        let viscous = |mu: &[f64], rho: &[f64], dt: f64| {
            CompositeViscous::new(&g, mu, Some((rho, dt))).matrix
        };
        let pressure = |rho: &[f64]| CompositePressure::new(&g, rho).matrix;
        let pressure_options = MultigridOptions {
            constant_null_space: true,
            ..Default::default()
        };
        let cases = [
            (
                "viscous",
                viscous(&mu0, &rho0, 1e-3),
                viscous(&mu1, &rho1, 3e-4),
                Unknowns::FaceVelocity,
                MultigridOptions::default(),
            ),
            (
                "pressure",
                pressure(&rho0),
                pressure(&rho1),
                Unknowns::Cells,
                pressure_options,
            ),
        ];
        for (kind, first, second, unknowns, options) in cases {
            let mut refilled = CompositeMultigrid::new(&g, &first, unknowns, options);
            refilled.update(&second);
            let fresh = CompositeMultigrid::new(&g, &second, unknowns, options);
            let (got, want) = (
                refilled.preconditioner().operators(),
                fresh.preconditioner().operators(),
            );
            assert_eq!(got.len(), want.len(), "{name} {kind}: levels");
            assert!(got.len() >= 2, "{name} {kind}: a coarse level");
            for (l, (a, b)) in got.iter().zip(want).enumerate() {
                assert_same_matrix(a, b, &format!("{name} {kind}: level {l}"));
            }
        }
    }
}

#[test]
fn steps_on_a_large_grid_are_byte_identical_for_one_and_two_threads() {
    let case = cases()[3];
    // Over 4 096 rows on the finest level, so the products run row-parallel.
    let forest = random_forest(case.domain, [2, 3], 16, 2, 3, 950);
    let g = grid(&case, &forest);
    assert!(g.velocity_len() > 8192, "{} unknowns", g.velocity_len());
    let (mu, rho) = coefficients(g.cell_count(), 951);
    let force = random_vec(g.velocity_len(), 952);
    let run = || {
        let mut u = random_vec(g.velocity_len(), 953);
        let mut p = vec![0.0; g.cell_count()];
        let mut flow = ForestFlow::new(&g, ForestFlowOptions::default());
        let mut iterations = Vec::new();
        for step in 0..2 {
            // A new μ, ρ and Δt each step: the refills, not the cached operators.
            let scale = 1.0 + step as f64;
            let mu_s: Vec<f64> = mu.iter().map(|m| m * scale).collect();
            let rho_s: Vec<f64> = rho.iter().map(|r| r * scale).collect();
            let input = ForestStepInput {
                rho: &rho_s,
                mu: &mu_s,
                body_force: &force,
                dt: 1e-3 / scale,
                time: step as f64 * 1e-3,
                previous: None,
            };
            let r = flow.step(&mut u, &mut p, input).expect("step");
            iterations.push((r.viscous.iterations, r.pressure.iterations));
        }
        (bits(&u), bits(&p), iterations)
    };
    let results = in_pools(&[1, 2], run);
    assert_eq!(results[0], results[1]);
}
