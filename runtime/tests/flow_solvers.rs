//! Multigrid-preconditioned CG against faer's sparse direct solve of the same
//! assembled matrices (pressure with a 10× density ratio, viscous with a 1e5 viscosity
//! jump), Cartesian and axisymmetric; iteration counts against refinement.

use onsager_runtime::flow::direct;
use onsager_runtime::flow::mac::{FlowBoundary, MacGrid};
use onsager_runtime::flow::multigrid::{pcg, Identity, Multigrid, MultigridOptions, Unknowns};
use onsager_runtime::flow::poisson::PressureOperator;
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::geometry::Geometry;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use FlowBoundary::{FreeSlip, NoSlip, Periodic, SymmetryAxis};

const TOL: f64 = 1e-10;
/// Plain CG is stopped here; reaching the cap reads as "more than".
const PLAIN_CG_CAP: usize = 5000;

fn grid(n: usize, geometry: Geometry, bc: [[FlowBoundary; 2]; 2]) -> MacGrid {
    MacGrid::new([n, n], [0.0, 0.0], [1.0, 1.0], geometry, bc).unwrap()
}

fn setups() -> Vec<(&'static str, Geometry, [[FlowBoundary; 2]; 2])> {
    vec![
        (
            "cartesian walls",
            Geometry::Cartesian,
            [[NoSlip, FreeSlip], [NoSlip, NoSlip]],
        ),
        (
            "cartesian periodic x",
            Geometry::Cartesian,
            [[Periodic, Periodic], [NoSlip, FreeSlip]],
        ),
        (
            "axisymmetric",
            Geometry::Axisymmetric,
            [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]],
        ),
    ]
}

/// A drop-like two-phase coefficient: `inside` in a disc off the centre, `outside`
/// elsewhere, with a seeded 1 % perturbation so no symmetry hides an error.
fn two_phase(g: &MacGrid, inside: f64, outside: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut v = vec![0.0; g.cell_count()];
    for j in 0..g.n[1] {
        for i in 0..g.n[0] {
            let x = g.cell_centre(i, j);
            let d2 = (x[0] - 0.3).powi(2) + (x[1] - 0.4).powi(2);
            let base = if d2 < 0.3 * 0.3 { inside } else { outside };
            v[g.cell(i, j)] = base * (1.0 + 0.01 * rng.gen_range(-1.0..1.0));
        }
    }
    v
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(a, b)| (a - b).powi(2)).sum();
    let den: f64 = b.iter().map(|b| b * b).sum();
    (num / den).sqrt()
}

#[test]
fn pressure_multigrid_matches_sparse_cholesky() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (name, geom, bc) in setups() {
        let g = grid(32, geom, bc);
        let rho = two_phase(&g, 1.0, 0.1, &mut rng);
        let op = PressureOperator::new(&g, &rho);
        let source: Vec<f64> = (0..g.cell_count())
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let b = op.rhs(&source);
        let options = MultigridOptions {
            constant_null_space: true,
            ..Default::default()
        };
        let mg = Multigrid::new(&g, &op.matrix, Unknowns::Cells, options);
        let mut p = vec![0.0; g.cell_count()];
        let stats = pcg(&op.matrix, &b, &mut p, &mg, TOL, 200, true);
        op.fix_mean(&mut p);
        let mut reference = direct::solve_constant_null_space(&op.matrix, &b).unwrap();
        op.fix_mean(&mut reference);
        let err = rel_diff(&p, &reference);
        println!(
            "pressure {name}: {} iterations, residual {:.1e}, vs direct {err:.1e}",
            stats.iterations, stats.relative_residual
        );
        assert!(stats.converged, "{name}: {stats:?}");
        assert!(err < 1e3 * TOL, "{name}: {err:e}");
    }
}

#[test]
fn viscous_multigrid_matches_sparse_cholesky() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for (name, geom, bc) in setups() {
        let g = grid(32, geom, bc);
        let mu = two_phase(&g, 1e5, 1.0, &mut rng);
        let rho = two_phase(&g, 1.0, 0.1, &mut rng);
        for mass in [None, Some((rho.as_slice(), 1e-2))] {
            let op = ViscousOperator::new(&g, &mu, mass);
            let force: Vec<f64> = (0..g.velocity_len())
                .map(|_| rng.gen_range(-1.0..1.0))
                .collect();
            let b = op.rhs(&force);
            let mg = Multigrid::new(
                &g,
                &op.matrix,
                Unknowns::FaceVelocity,
                MultigridOptions::default(),
            );
            let mut u = vec![0.0; g.velocity_len()];
            let stats = pcg(&op.matrix, &b, &mut u, &mg, TOL, 300, false);
            let reference = direct::solve_spd(&op.matrix, &b).unwrap();
            let err = rel_diff(&u, &reference);
            println!(
                "viscous {name} (mass {}): {} iterations, residual {:.1e}, vs direct {err:.1e}",
                mass.is_some(),
                stats.iterations,
                stats.relative_residual
            );
            assert!(stats.converged, "{name}: {stats:?}");
            // The 1e5 jump makes κ large: the error may exceed the residual by 1e3.
            assert!(err < 1e3 * TOL, "{name}: {err:e}");
        }
    }
}

/// Iterations of MG-PCG against those of plain CG as the grid is refined.
#[test]
fn iteration_counts_bounded_under_refinement() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let bc = [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]];
    let mut table = Vec::new();
    for n in [16usize, 32, 64] {
        let g = grid(n, Geometry::Axisymmetric, bc);
        let rho = two_phase(&g, 1.0, 0.1, &mut rng);
        let mu = two_phase(&g, 1e5, 1.0, &mut rng);
        let pop = PressureOperator::new(&g, &rho);
        let source: Vec<f64> = (0..g.cell_count())
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let bp = pop.rhs(&source);
        let options = MultigridOptions {
            constant_null_space: true,
            ..Default::default()
        };
        let mgp = Multigrid::new(&g, &pop.matrix, Unknowns::Cells, options);
        let mut p = vec![0.0; g.cell_count()];
        let sp = pcg(&pop.matrix, &bp, &mut p, &mgp, 1e-8, 500, true);
        let mut p = vec![0.0; g.cell_count()];
        let sp_plain = pcg(
            &pop.matrix,
            &bp,
            &mut p,
            &Identity,
            1e-8,
            PLAIN_CG_CAP,
            true,
        );

        let vop = ViscousOperator::new(&g, &mu, Some((&rho, 1e-2)));
        let force: Vec<f64> = (0..g.velocity_len())
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let bv = vop.rhs(&force);
        let mgv = Multigrid::new(
            &g,
            &vop.matrix,
            Unknowns::FaceVelocity,
            MultigridOptions::default(),
        );
        let mut u = vec![0.0; g.velocity_len()];
        let sv = pcg(&vop.matrix, &bv, &mut u, &mgv, 1e-8, 500, false);
        let mut u = vec![0.0; g.velocity_len()];
        let sv_plain = pcg(
            &vop.matrix,
            &bv,
            &mut u,
            &Identity,
            1e-8,
            PLAIN_CG_CAP,
            false,
        );
        println!(
            "n = {n:3}: levels {}, pressure MG-PCG {:3} (plain CG {:5}), viscous MG-PCG {:3} (plain CG {:5})",
            mgp.levels(),
            sp.iterations,
            sp_plain.iterations,
            sv.iterations,
            sv_plain.iterations
        );
        assert!(sp.converged && sv.converged);
        table.push((
            sp.iterations,
            sp_plain.iterations,
            sv.iterations,
            sv_plain.iterations,
        ));
    }
    for &(p, p_plain, v, v_plain) in &table {
        assert!(p <= 40 && v <= 80, "MG-PCG iteration counts {p}, {v}");
        assert!(p * 3 < p_plain && v * 3 < v_plain);
    }
}

/// Reusing a hierarchy for new coefficients (only the Galerkin products recomputed)
/// gives the same preconditioner, bit for bit, as building it afresh.
#[test]
fn hierarchy_update_equals_fresh_setup() {
    use onsager_runtime::flow::multigrid::Preconditioner;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let g = grid(
        32,
        Geometry::Axisymmetric,
        [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]],
    );
    let mu1 = two_phase(&g, 1e5, 1.0, &mut rng);
    let mu2 = two_phase(&g, 1.0, 1e5, &mut rng);
    let rho = two_phase(&g, 1.0, 0.1, &mut rng);
    let op1 = ViscousOperator::new(&g, &mu1, Some((&rho, 1e-2)));
    let op2 = ViscousOperator::new(&g, &mu2, Some((&rho, 1e-3)));
    let mut reused = Multigrid::new(
        &g,
        &op1.matrix,
        Unknowns::FaceVelocity,
        MultigridOptions::default(),
    );
    reused.update(&op2.matrix);
    let fresh = Multigrid::new(
        &g,
        &op2.matrix,
        Unknowns::FaceVelocity,
        MultigridOptions::default(),
    );
    let r: Vec<f64> = (0..g.velocity_len())
        .map(|_| rng.gen_range(-1.0..1.0))
        .collect();
    let (mut z1, mut z2) = (vec![0.0; r.len()], vec![0.0; r.len()]);
    reused.apply(&r, &mut z1);
    fresh.apply(&r, &mut z2);
    assert_eq!(z1, z2);
    assert_eq!(reused.level_sizes(), fresh.level_sizes());
}
