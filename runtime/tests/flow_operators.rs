//! Structure of the MAC operators: `D` and `−G` adjoint under the cell and face
//! volumes; the assembled pressure matrix against the matrix-free `D β G`; the viscous
//! matrix symmetric positive definite; prolongation exact on constants, and the
//! Galerkin pressure hierarchy keeping the constants as its null space; bad grids
//! refused.

use onsager_runtime::flow::direct;
use onsager_runtime::flow::mac::{FlowBoundary, MacError, MacGrid};
use onsager_runtime::flow::multigrid::{prolongation, Unknowns};
use onsager_runtime::flow::poisson::PressureOperator;
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::geometry::Geometry;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use FlowBoundary::{FreeSlip, NoSlip, Periodic, SymmetryAxis};

fn grids() -> Vec<MacGrid> {
    let mk = |n: [usize; 2], geometry, bc| {
        MacGrid::new(n, [0.0, 0.0], [1.0, 2.0], geometry, bc).unwrap()
    };
    vec![
        mk(
            [8, 12],
            Geometry::Cartesian,
            [[NoSlip, FreeSlip], [NoSlip, NoSlip]],
        ),
        mk(
            [8, 12],
            Geometry::Cartesian,
            [[Periodic, Periodic], [NoSlip, FreeSlip]],
        ),
        mk(
            [8, 12],
            Geometry::Cartesian,
            [[Periodic, Periodic], [Periodic, Periodic]],
        ),
        mk(
            [8, 12],
            Geometry::Axisymmetric,
            [[SymmetryAxis, NoSlip], [NoSlip, FreeSlip]],
        ),
        mk(
            [8, 12],
            Geometry::Axisymmetric,
            [[SymmetryAxis, FreeSlip], [Periodic, Periodic]],
        ),
    ]
}

fn random(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect()
}

#[test]
fn divergence_and_gradient_are_adjoint() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for g in grids() {
        let (u, p) = (
            random(g.velocity_len(), &mut rng),
            random(g.cell_count(), &mut rng),
        );
        let lhs: f64 = g
            .divergence(&u)
            .iter()
            .zip(&p)
            .zip(g.cell_volumes())
            .map(|((d, p), v)| v * p * d)
            .sum();
        let rhs: f64 = -g
            .gradient(&p)
            .iter()
            .zip(&u)
            .zip(g.face_volumes())
            .map(|((gp, u), w)| w * gp * u)
            .sum::<f64>();
        assert!(
            (lhs - rhs).abs() <= 1e-13 * lhs.abs().max(1.0),
            "{lhs} vs {rhs}"
        );
    }
}

#[test]
fn assembled_pressure_matches_matrix_free() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for g in grids() {
        let rho: Vec<f64> = (0..g.cell_count())
            .map(|_| rng.gen_range(0.1..1.0))
            .collect();
        let op = PressureOperator::new(&g, &rho);
        let p = random(g.cell_count(), &mut rng);
        let mut ap = vec![0.0; p.len()];
        op.matrix.mul_vec(&p, &mut ap);
        let free = op.apply_unassembled(&p);
        for ((a, f), v) in ap.iter().zip(&free).zip(&op.cell_volumes) {
            assert!(
                (-a / v - f).abs() <= 1e-11 * f.abs().max(1.0),
                "{} vs {f}",
                -a / v
            );
        }
        assert!(op.matrix.asymmetry() < 1e-15);
        // Constants are in the null space.
        let mut a1 = vec![0.0; p.len()];
        op.matrix.mul_vec(&vec![1.0; p.len()], &mut a1);
        assert!(a1.iter().all(|v| v.abs() < 1e-12));
    }
}

#[test]
fn viscous_matrix_symmetric_positive_definite() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for g in grids() {
        let mu: Vec<f64> = (0..g.cell_count())
            .map(|_| 10f64.powf(rng.gen_range(0.0..5.0)))
            .collect();
        let rho: Vec<f64> = (0..g.cell_count())
            .map(|_| rng.gen_range(0.1..1.0))
            .collect();
        // A translation along a periodic axis that no no-slip wall holds is a rigid
        // motion: zero dissipation, so the steady operator has it as its null space.
        let free_translations: Vec<usize> = (0..2)
            .filter(|&c| g.periodic(c) && !g.boundaries[1 - c].contains(&NoSlip))
            .collect();
        for mass in [None, Some((rho.as_slice(), 1e-2))] {
            if mass.is_none() && !free_translations.is_empty() {
                let op = ViscousOperator::new(&g, &mu, None);
                let scale = op.matrix.diagonal().iter().fold(0.0f64, |m, d| m.max(*d));
                for &c in &free_translations {
                    let translation: Vec<f64> = g
                        .face_centres()
                        .iter()
                        .map(|&(k, _)| if k == c { 1.0 } else { 0.0 })
                        .collect();
                    let mut out = vec![0.0; g.velocity_len()];
                    op.matrix.mul_vec(&translation, &mut out);
                    assert!(out.iter().all(|v| v.abs() < 1e-12 * scale));
                }
                continue;
            }
            let op = ViscousOperator::new(&g, &mu, mass);
            assert!(op.matrix.asymmetry() < 1e-15, "{}", op.matrix.asymmetry());
            // Cholesky succeeds only on an SPD matrix.
            let b = random(g.velocity_len(), &mut rng);
            let x = direct::solve_spd(&op.matrix, &b).unwrap();
            let mut ax = vec![0.0; x.len()];
            op.matrix.mul_vec(&x, &mut ax);
            let res: f64 = ax
                .iter()
                .zip(&b)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            let nb: f64 = b.iter().map(|b| b * b).sum::<f64>().sqrt();
            assert!(res < 1e-8 * nb, "{res}");
            let energy: f64 = x.iter().zip(&ax).map(|(x, a)| x * a).sum();
            assert!(energy > 0.0);
        }
    }
}

#[test]
fn prolongation_exact_on_constants_and_galerkin_keeps_null_space() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for g in grids() {
        let c = g.coarsen().unwrap();
        let p = prolongation(&g, &c, Unknowns::Cells);
        let mut fine = vec![0.0; g.cell_count()];
        p.mul_vec(&vec![1.0; c.cell_count()], &mut fine);
        assert!(fine.iter().all(|v| (v - 1.0).abs() < 1e-15));
        let rho: Vec<f64> = (0..g.cell_count())
            .map(|_| rng.gen_range(0.1..1.0))
            .collect();
        let op = PressureOperator::new(&g, &rho);
        let ac = op.matrix.galerkin(&p);
        let mut a1 = vec![0.0; c.cell_count()];
        ac.mul_vec(&vec![1.0; c.cell_count()], &mut a1);
        assert!(a1.iter().all(|v| v.abs() < 1e-12));
        assert!(ac.asymmetry() < 1e-14);
        // Face prolongation: a coarse uniform field along a periodic axis stays uniform.
        let pf = prolongation(&g, &c, Unknowns::FaceVelocity);
        assert_eq!(
            (pf.nrows(), pf.ncols()),
            (g.velocity_len(), c.velocity_len())
        );
        if g.periodic(0) && g.periodic(1) {
            let mut uf = vec![0.0; g.velocity_len()];
            pf.mul_vec(&vec![1.0; c.velocity_len()], &mut uf);
            assert!(uf.iter().all(|v| (v - 1.0).abs() < 1e-15));
        }
    }
}

#[test]
fn bad_grids_refused() {
    let cart = Geometry::Cartesian;
    let new = |n, geometry, bc| MacGrid::new(n, [0.0, 0.0], [1.0, 1.0], geometry, bc);
    assert_eq!(
        new([8, 8], cart, [[Periodic, NoSlip], [NoSlip, NoSlip]]),
        Err(MacError::HalfPeriodic { axis: 0 })
    );
    assert_eq!(
        new([8, 8], cart, [[SymmetryAxis, NoSlip], [NoSlip, NoSlip]]),
        Err(MacError::MisplacedAxis { axis: 0, side: 0 })
    );
    assert_eq!(
        new(
            [8, 8],
            Geometry::Axisymmetric,
            [[NoSlip, NoSlip], [SymmetryAxis, NoSlip]]
        ),
        Err(MacError::MisplacedAxis { axis: 1, side: 0 })
    );
    assert_eq!(
        new([1, 8], cart, [[NoSlip, NoSlip], [NoSlip, NoSlip]]),
        Err(MacError::BadExtent { axis: 0 })
    );
}
