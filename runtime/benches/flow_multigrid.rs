//! Multigrid-preconditioned CG for the flow operators on an axisymmetric block with a
//! drop-like density (ratio 10) and viscosity (ratio 1e5) field: time of the hierarchy
//! setup, of a Galerkin update and of one solve to 1e-8, against faer's sparse
//! Cholesky of the same matrix; after the criterion groups, the iteration counts
//! against refinement and smoothing sweeps, measured in this run.

use criterion::{BenchmarkId, Criterion};
use onsager_runtime::flow::direct;
use onsager_runtime::flow::mac::{FlowBoundary, MacGrid};
use onsager_runtime::flow::multigrid::{pcg, Multigrid, MultigridOptions, Unknowns};
use onsager_runtime::flow::poisson::PressureOperator;
use onsager_runtime::flow::sparse::CsrMatrix;
use onsager_runtime::flow::viscous::ViscousOperator;
use onsager_runtime::mesh::geometry::Geometry;
use std::time::Duration;

use FlowBoundary::{FreeSlip, NoSlip, SymmetryAxis};

struct Problem {
    grid: MacGrid,
    matrix: CsrMatrix,
    rhs: Vec<f64>,
    unknowns: Unknowns,
    null_space: bool,
}

fn coefficients(g: &MacGrid) -> (Vec<f64>, Vec<f64>) {
    let mut rho = Vec::new();
    let mut mu = Vec::new();
    for j in 0..g.n[1] {
        for i in 0..g.n[0] {
            let x = g.cell_centre(i, j);
            let solid = x[1] < 0.2;
            let drop = x[0] * x[0] + (x[1] - 0.2).powi(2) < 0.3 * 0.3;
            rho.push(if solid || drop { 1.0 } else { 0.1 });
            mu.push(if solid {
                1e5
            } else if drop {
                1.0
            } else {
                0.1
            });
        }
    }
    (rho, mu)
}

fn problems(n: usize) -> [Problem; 2] {
    let bc = [[SymmetryAxis, FreeSlip], [NoSlip, FreeSlip]];
    let g = MacGrid::new([n, n], [0.0, 0.0], [1.0, 1.0], Geometry::Axisymmetric, bc).unwrap();
    let (rho, mu) = coefficients(&g);
    let pop = PressureOperator::new(&g, &rho);
    let source: Vec<f64> = (0..g.cell_count())
        .map(|k| ((k * 7919) % 1000) as f64 / 500.0 - 1.0)
        .collect();
    let vop = ViscousOperator::new(&g, &mu, Some((&rho, 1e-2)));
    let force: Vec<f64> = (0..g.velocity_len())
        .map(|k| ((k * 104_729) % 1000) as f64 / 500.0 - 1.0)
        .collect();
    [
        Problem {
            grid: g.clone(),
            rhs: pop.rhs(&source),
            matrix: pop.matrix,
            unknowns: Unknowns::Cells,
            null_space: true,
        },
        Problem {
            grid: g,
            rhs: vop.rhs(&force),
            matrix: vop.matrix,
            unknowns: Unknowns::FaceVelocity,
            null_space: false,
        },
    ]
}

fn options(p: &Problem, sweeps: usize) -> MultigridOptions {
    MultigridOptions {
        sweeps,
        constant_null_space: p.null_space,
        ..Default::default()
    }
}

fn solve(p: &Problem, mg: &Multigrid) -> usize {
    let mut x = vec![0.0; p.rhs.len()];
    let stats = pcg(&p.matrix, &p.rhs, &mut x, mg, 1e-8, 500, p.null_space);
    assert!(stats.converged);
    stats.iterations
}

/// Mean of each 2×2 block of cells: arithmetic (`harmonic = false`) or harmonic.
fn coarsen_cells(fine: &MacGrid, v: &[f64], harmonic: bool) -> Vec<f64> {
    let (nx, ny) = (fine.n[0] / 2, fine.n[1] / 2);
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let cells = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(di, dj)| v[fine.cell(2 * i + di, 2 * j + dj)]);
            out.push(if harmonic {
                4.0 / cells.iter().map(|c| 1.0 / c).sum::<f64>()
            } else {
                cells.iter().sum::<f64>() / 4.0
            });
        }
    }
    out
}

/// Iterations with rediscretised coarse operators (ρ coarsened arithmetically, μ
/// harmonically) for the two problems of `n`.
fn rediscretised_iterations(n: usize, sweeps: usize) -> (String, String) {
    let [pp, vp] = problems(n);
    let (rho, mu) = coefficients(&pp.grid);
    let mut out = [String::new(), String::new()];
    for (slot, p) in [&pp, &vp].into_iter().enumerate() {
        let opts = options(p, sweeps);
        let grids = Multigrid::level_grids(&p.grid, p.rhs.len(), opts, p.unknowns);
        let (mut r, mut m) = (rho.clone(), mu.clone());
        let mut ops = Vec::new();
        for (l, g) in grids.iter().enumerate() {
            if l > 0 {
                r = coarsen_cells(&grids[l - 1], &r, false);
                m = coarsen_cells(&grids[l - 1], &m, true);
            }
            ops.push(match p.unknowns {
                Unknowns::Cells => PressureOperator::new(g, &r).matrix,
                Unknowns::FaceVelocity => ViscousOperator::new(g, &m, Some((&r, 1e-2))).matrix,
            });
        }
        let mg = Multigrid::with_operators(&p.grid, ops, p.unknowns, opts);
        let mut x = vec![0.0; p.rhs.len()];
        let stats = pcg(&p.matrix, &p.rhs, &mut x, &mg, 1e-8, 500, p.null_space);
        out[slot] = if stats.converged {
            stats.iterations.to_string()
        } else {
            ">500".into()
        };
    }
    let [a, b] = out;
    (a, b)
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .configure_from_args();
    for n in [64usize, 128] {
        for (name, p) in ["pressure", "viscous"].into_iter().zip(problems(n)) {
            let mut group = c.benchmark_group(format!("flow_{name}"));
            let mg = Multigrid::new(&p.grid, &p.matrix, p.unknowns, options(&p, 2));
            group.bench_function(BenchmarkId::new("setup", n), |b| {
                b.iter(|| Multigrid::new(&p.grid, &p.matrix, p.unknowns, options(&p, 2)))
            });
            let mut updated = mg.clone();
            group.bench_function(BenchmarkId::new("galerkin_update", n), |b| {
                b.iter(|| updated.update(&p.matrix))
            });
            group.bench_function(BenchmarkId::new("mg_pcg_solve", n), |b| {
                b.iter(|| solve(&p, &mg))
            });
            group.bench_function(BenchmarkId::new("faer_cholesky_solve", n), |b| {
                b.iter(|| {
                    if p.null_space {
                        direct::solve_constant_null_space(&p.matrix, &p.rhs).unwrap()
                    } else {
                        direct::solve_spd(&p.matrix, &p.rhs).unwrap()
                    }
                })
            });
            group.finish();
        }
    }
    c.final_summary();
    println!("MG-PCG iterations to 1e-8 (axisymmetric, ρ ratio 10, μ ratio 1e5):");
    println!("   n  levels  sweeps  pressure  viscous  (rediscretised: pressure  viscous)");
    for n in [32usize, 64, 128, 256] {
        let [pp, vp] = problems(n);
        for sweeps in [1usize, 2, 3] {
            let mgp = Multigrid::new(&pp.grid, &pp.matrix, pp.unknowns, options(&pp, sweeps));
            let mgv = Multigrid::new(&vp.grid, &vp.matrix, vp.unknowns, options(&vp, sweeps));
            let (rp, rv) = rediscretised_iterations(n, sweeps);
            println!(
                "{n:4}  {:6}  {sweeps:6}  {:8}  {:7}  ({rp:8}  {rv:7})",
                mgp.levels(),
                solve(&pp, &mgp),
                solve(&vp, &mgv)
            );
        }
    }
}
