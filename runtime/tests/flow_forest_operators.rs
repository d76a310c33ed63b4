//! The composite MAC operators on random adapted forests: the adjointness
//! `Σ V p (D u) = −Σ W (G p) u` to round-off, the conservative coarse–fine flux of the
//! block face storage against the mesh's own list of coarse–fine faces and its metric,
//! the storage round trip, the symmetry of the pressure matrix and its agreement with
//! the matrix-free `D β G`, and the uniform forest against the uniform MAC grid.

mod flow_forest_common;

use flow_forest_common::{cases, dot, grid, random_forest, random_vec};
use onsager_runtime::flow::forest_mac::CompositeGrid;
use onsager_runtime::flow::forest_multigrid::is_balanced;
use onsager_runtime::flow::forest_pressure::CompositePressure;
use onsager_runtime::flow::forest_viscous::CompositeViscous;
use onsager_runtime::flow::mac::MacGrid;
use onsager_runtime::flow::poisson::PressureOperator;
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::{BlockLayout, Forest};

#[test]
fn divergence_and_gradient_are_adjoint_on_random_forests() {
    for case in cases() {
        for seed in 0..4u64 {
            let forest = random_forest(case.domain, [2, 3], 4, 3, 4, seed);
            assert!(forest.max_level() >= 2, "{}: forest not adapted", case.name);
            let g = grid(&case, &forest);
            assert!(is_balanced(&g));
            let p = random_vec(g.cell_count(), 10 + seed);
            let u = random_vec(g.velocity_len(), 20 + seed);
            let v = g.cell_volumes();
            let w = g.face_volumes();
            let div = g.divergence(&u);
            let grad = g.gradient(&p);
            let lhs: f64 = (0..p.len()).map(|k| v[k] * p[k] * div[k]).sum();
            let rhs: f64 = -(0..u.len()).map(|k| w[k] * grad[k] * u[k]).sum::<f64>();
            let scale: f64 = (0..u.len()).map(|k| (w[k] * grad[k] * u[k]).abs()).sum();
            assert!(
                (lhs - rhs).abs() <= 1e-13 * scale,
                "{} seed {seed}: {lhs} vs {rhs} (scale {scale})",
                case.name
            );
            // Walls, axis and periodic sides: the net flux out of the domain is zero.
            let net: f64 = (0..p.len()).map(|k| v[k] * div[k]).sum();
            assert!(
                net.abs() <= 1e-13 * scale,
                "{}: net flux {net:e}",
                case.name
            );
        }
    }
}

#[test]
fn face_storage_is_conservative_and_round_trips() {
    for case in cases() {
        for seed in 0..3u64 {
            let forest = random_forest(case.domain, [2, 2], 4, 3, 4, 30 + seed);
            let g = grid(&case, &forest);
            let u = random_vec(g.velocity_len(), 40 + seed);
            let blocks = g.faces_to_blocks(&u);
            assert_eq!(g.faces_from_blocks(&blocks), u, "{}", case.name);
            let cf = forest.coarse_fine_faces();
            assert!(!cf.is_empty());
            for face in cf {
                let a = face.face.axis;
                let cg = forest.geometry(face.coarse);
                let mut ci = face.coarse_cell;
                if face.face.side == onsager_runtime::mesh::Side::Hi {
                    ci.0[a] += 1;
                }
                let coarse_flux = cg.face_area(ci, a) * blocks[face.coarse.0].get(0, a, ci);
                let mut fine_flux = 0.0;
                for &(fid, fc) in &face.fine {
                    let fgeom = forest.geometry(fid);
                    let mut fi = fc;
                    if face.face.side == onsager_runtime::mesh::Side::Lo {
                        fi.0[a] += 1;
                    }
                    fine_flux += fgeom.face_area(fi, a) * blocks[fid.0].get(0, a, fi);
                }
                assert!(
                    (coarse_flux - fine_flux).abs() <= 1e-14 * (1.0 + fine_flux.abs()),
                    "{}: coarse flux {coarse_flux} vs fine {fine_flux}",
                    case.name
                );
            }
            let p = random_vec(g.cell_count(), 50 + seed);
            assert_eq!(g.cells_from_blocks(&g.cells_to_blocks(&p)), p);
        }
    }
}

#[test]
fn pressure_matrix_is_symmetric_and_matches_d_beta_g() {
    for case in cases() {
        let forest = random_forest(case.domain, [2, 3], 4, 3, 4, 7);
        let g = grid(&case, &forest);
        let rho: Vec<f64> = (0..g.cell_count())
            .map(|k| if g.cell_centre(k)[1] < 0.6 { 1.0 } else { 0.1 })
            .collect();
        let op = CompositePressure::new(&g, &rho);
        assert!(op.matrix.asymmetry() < 1e-15, "{}", case.name);
        let p = random_vec(g.cell_count(), 3);
        let mut ap = vec![0.0; p.len()];
        op.matrix.mul_vec(&p, &mut ap);
        let lp = op.apply_unassembled(&g, &p);
        let scale = ap.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..p.len() {
            let twin = -op.cell_volumes[k] * lp[k];
            assert!(
                (ap[k] - twin).abs() <= 1e-12 * scale,
                "{}: cell {k}",
                case.name
            );
        }
        // Positive semi-definite with the constants in the null space.
        let ones = vec![1.0; p.len()];
        let mut a1 = vec![0.0; p.len()];
        op.matrix.mul_vec(&ones, &mut a1);
        assert!(a1.iter().all(|v| v.abs() <= 1e-12 * scale));
        assert!(dot(&p, &ap) > 0.0);
    }
}

/// On a forest with one level everywhere the composite operator is the uniform MAC
/// grid's, cell by cell (matched through the cell centres).
#[test]
fn uniform_forest_matches_uniform_mac_grid() {
    for case in cases() {
        let forest = Forest::uniform(case.domain, [2, 3], BlockLayout::new(4), 1).unwrap();
        let g = grid(&case, &forest);
        let n = [16, 24];
        let mac = MacGrid::new(
            n,
            case.domain.lo,
            case.domain.hi,
            case.domain.geometry,
            case.flow,
        )
        .unwrap();
        assert_eq!(g.velocity_len(), mac.velocity_len(), "{}", case.name);
        let rho: Vec<f64> = (0..mac.cell_count())
            .map(|k| 1.0 + (k % 7) as f64 * 0.3)
            .collect();
        let to_mac: Vec<usize> = (0..g.cell_count())
            .map(|k| {
                let x = g.cell_centre(k);
                let i = ((x[0] - mac.lo[0]) / mac.h[0]).floor() as usize;
                let j = ((x[1] - mac.lo[1]) / mac.h[1]).floor() as usize;
                mac.cell(i, j)
            })
            .collect();
        let rho_c: Vec<f64> = to_mac.iter().map(|&m| rho[m]).collect();
        let a = CompositePressure::new(&g, &rho_c).matrix;
        let b = PressureOperator::new(&mac, &rho).matrix;
        for (i, j, v) in a.triplets() {
            let w = b.get(to_mac[i], to_mac[j]);
            assert!(
                (v - w).abs() <= 1e-13 * v.abs().max(1.0),
                "{}: {v} vs {w}",
                case.name
            );
        }
        assert_eq!(a.nnz(), b.nnz());
        // The viscous operator, matched through the face centres.
        let mu: Vec<f64> = (0..mac.cell_count())
            .map(|k| {
                if k % 5 == 0 {
                    1e5
                } else {
                    1.0 + (k % 3) as f64
                }
            })
            .collect();
        let mu_c: Vec<f64> = to_mac.iter().map(|&m| mu[m]).collect();
        let mut g = g;
        g.wall_velocity[1][1] = 0.3;
        let mut mac = mac;
        mac.wall_velocity[1][1] = 0.3;
        let va = CompositeViscous::new(&g, &mu_c, Some((&rho_c, 0.1)));
        let vb = ViscousOperator::new(&mac, &mu, Some((&rho, 0.1)));
        let centres = mac.face_centres();
        let face_to_mac: Vec<usize> = g
            .faces()
            .iter()
            .map(|f| {
                centres
                    .iter()
                    .position(|&(c, x)| {
                        c == f.axis
                            && (x[0] - f.centre[0]).abs() < 1e-12
                            && (x[1] - f.centre[1]).abs() < 1e-12
                    })
                    .expect("the same face")
            })
            .collect();
        let scale = vb
            .matrix
            .diagonal()
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, j, v) in va.matrix.triplets() {
            let w = vb.matrix.get(face_to_mac[i], face_to_mac[j]);
            assert!(
                (v - w).abs() <= 1e-12 * scale,
                "{}: viscous ({i}, {j}) {v} vs {w}",
                case.name
            );
        }
        for (i, &m) in face_to_mac.iter().enumerate() {
            let (x, y) = (va.boundary_rhs[i], vb.boundary_rhs[m]);
            assert!(
                (x - y).abs() <= 1e-12 * scale,
                "{}: wall term {x} vs {y}",
                case.name
            );
        }
        assert_eq!(va.matrix.nnz(), vb.matrix.nnz(), "{}", case.name);
    }
}

/// The coarsened grids of a forest nest: every coarser grid is balanced and covers
/// the same volume, down to a uniform grid.
#[test]
fn hierarchy_coarsens_to_uniform_grids() {
    for case in cases() {
        let forest = random_forest(case.domain, [2, 3], 8, 3, 4, 11);
        let mut g: CompositeGrid = grid(&case, &forest);
        let total: f64 = g.cell_volumes().iter().sum();
        let mut levels = 0;
        while let Some(c) = g.coarsen() {
            assert!(is_balanced(&c), "{}", case.name);
            let vol: f64 = c.cell_volumes().iter().sum();
            assert!((vol - total).abs() <= 1e-12 * total);
            assert!(c.cell_count() < g.cell_count());
            g = c;
            levels += 1;
        }
        let d0 = g.cells()[0].depth;
        assert!(g.cells().iter().all(|c| c.depth == d0));
        assert!(levels >= 4, "{}: {levels} levels", case.name);
    }
}

/// A non-finite coefficient stops the assembly with a message naming the field and
/// the cell.
#[test]
#[should_panic(expected = "viscosity μ = NaN at cell 5")]
fn non_finite_viscosity_names_the_cell() {
    let case = cases()[0];
    let forest = random_forest(case.domain, [2, 2], 4, 2, 2, 1);
    let g = grid(&case, &forest);
    let mut mu = vec![1.0; g.cell_count()];
    mu[5] = f64::NAN;
    let _ = CompositeViscous::new(&g, &mu, None);
}

#[test]
#[should_panic(expected = "density ρ = -1 at cell 3")]
fn negative_density_names_the_cell() {
    let case = cases()[3];
    let forest = random_forest(case.domain, [2, 2], 4, 2, 2, 2);
    let g = grid(&case, &forest);
    let mut rho = vec![1.0; g.cell_count()];
    rho[3] = -1.0;
    let _ = CompositePressure::new(&g, &rho);
}
