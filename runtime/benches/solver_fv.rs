//! Finite-volume throughput: a STREAM triad `a = b + s c` against (1) a hand-written
//! 5-point diffusion update on a flat array and (2) the generic model-driven
//! right-hand side (`solver::operators::rates`) with a linear-diffusion model, in
//! bytes per second of minimal traffic (read ψ, write ∂ψ/∂t: 16 B per cell; the triad
//! moves 24 B per element); and cell updates per second of the FV right-hand side for
//! Allen–Cahn on uniform and adapted meshes. All single-threaded for a like-for-like
//! ratio, which is printed after the criterion groups from medians measured in this run.

#[path = "../tests/solver_models/mod.rs"]
mod solver_models;

use criterion::{black_box, BenchmarkId, Criterion, Throughput};
use onsager_runtime::solver::operators::{rates, Workspace};
use onsager_runtime::solver::{BoundaryKind, CellMesh, Domain, Geometry};
use solver_models::{AllenCahn, Diffusion};
use std::time::Instant;

const STREAM_N: usize = 1 << 22;
const GRID: usize = 1024;

fn triad(a: &mut [f64], b: &[f64], c: &[f64], s: f64) {
    for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
        *a = b + s * c;
    }
}

/// `r = D ∇²u` with the 5-point stencil and mirror (zero-flux) walls.
fn diffusion_5pt(u: &[f64], r: &mut [f64], n: usize, d_over_h2: f64) {
    for j in 0..n {
        let jm = if j == 0 { 0 } else { j - 1 };
        let jp = if j == n - 1 { n - 1 } else { j + 1 };
        for i in 0..n {
            let im = if i == 0 { 0 } else { i - 1 };
            let ip = if i == n - 1 { n - 1 } else { i + 1 };
            let c = u[j * n + i];
            r[j * n + i] = d_over_h2
                * (u[j * n + im] + u[j * n + ip] + u[jm * n + i] + u[jp * n + i] - 4.0 * c);
        }
    }
}

fn uniform(n: usize) -> CellMesh<2> {
    let d = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        base_cells: [n, n],
        geometry: Geometry::Cartesian,
        boundary: [[BoundaryKind::Wall; 2]; 2],
    };
    CellMesh::new(d, d.base_leaves()).unwrap()
}

fn adapted(n: usize) -> CellMesh<2> {
    let d = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        base_cells: [n, n],
        geometry: Geometry::Axisymmetric,
        boundary: [
            [BoundaryKind::Symmetry, BoundaryKind::Wall],
            [BoundaryKind::Wall; 2],
        ],
    };
    let leaves = d
        .base_leaves()
        .into_iter()
        .flat_map(|k| {
            let x = d.centre(&k);
            let r = (x[0] * x[0] + (x[1] - 0.5).powi(2)).sqrt();
            if (r - 0.3).abs() < 0.1 {
                k.children().collect::<Vec<_>>()
            } else {
                vec![k]
            }
        })
        .collect();
    CellMesh::new(d, leaves).unwrap()
}

fn median_secs(mut f: impl FnMut(), reps: usize) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        let mut c = Criterion::default().configure_from_args();
        let b: Vec<f64> = (0..STREAM_N).map(|i| i as f64).collect();
        let cc: Vec<f64> = (0..STREAM_N).map(|i| 1.0 / (1.0 + i as f64)).collect();
        let mut a = vec![0.0; STREAM_N];
        let mut g = c.benchmark_group("bandwidth");
        g.throughput(Throughput::Bytes(24 * STREAM_N as u64));
        g.bench_function("stream_triad", |bch| {
            bch.iter(|| triad(&mut a, &b, &cc, black_box(3.0)))
        });
        let u: Vec<f64> = (0..GRID * GRID).map(|i| (i as f64 * 1e-3).sin()).collect();
        let mut r = vec![0.0; GRID * GRID];
        g.throughput(Throughput::Bytes(16 * (GRID * GRID) as u64));
        g.bench_function("diffusion_5pt_hand", |bch| {
            bch.iter(|| diffusion_5pt(&u, &mut r, GRID, black_box(1.0)))
        });
        g.finish();
        let mesh = uniform(GRID);
        let model = Diffusion { d: 1.0 };
        let mut ws = Workspace::new(&mesh, 1);
        let mut g = c.benchmark_group("bandwidth_generic");
        g.sample_size(10);
        g.throughput(Throughput::Bytes(16 * (GRID * GRID) as u64));
        g.bench_function("diffusion_fv_generic", |bch| {
            bch.iter(|| rates(&model, &mesh, &u, 0.0, None, &mut ws, &mut r))
        });
        g.finish();

        let mut g = c.benchmark_group("fv_rhs_cell_updates");
        let ac = AllenCahn {
            w: 1.0,
            kappa: 1e-3,
            m: 1.0,
        };
        for (name, m) in [
            ("uniform_256", uniform(256)),
            ("adapted_axisym_128", adapted(128)),
        ] {
            let u: Vec<f64> = m
                .centres
                .iter()
                .map(|x| 0.5 + 0.3 * (7.0 * x[0]).sin())
                .collect();
            let mut out = vec![0.0; m.len()];
            let mut ws = Workspace::new(&m, 1);
            g.throughput(Throughput::Elements(m.len() as u64));
            g.bench_with_input(BenchmarkId::new("allen_cahn", name), &m, |bch, m| {
                bch.iter(|| rates(&ac, m, &u, 0.0, None, &mut ws, &mut out))
            });
        }
        g.finish();
        c.final_summary();

        // Ratios from medians measured here, in the same process.
        let t_triad = median_secs(|| triad(&mut a, &b, &cc, black_box(3.0)), 15);
        let t_hand = median_secs(|| diffusion_5pt(&u, &mut r, GRID, black_box(1.0)), 15);
        let t_fv = median_secs(|| rates(&model, &mesh, &u, 0.0, None, &mut ws, &mut r), 7);
        let bw_triad = 24.0 * STREAM_N as f64 / t_triad;
        let bw_hand = 16.0 * (GRID * GRID) as f64 / t_hand;
        let bw_fv = 16.0 * (GRID * GRID) as f64 / t_fv;
        println!(
            "STREAM triad {:.2} GB/s; hand 5-point diffusion {:.2} GB/s ({:.0}% of triad); \
             generic FV diffusion {:.2} GB/s ({:.0}% of triad), {:.3e} cells/s",
            bw_triad / 1e9,
            bw_hand / 1e9,
            100.0 * bw_hand / bw_triad,
            bw_fv / 1e9,
            100.0 * bw_fv / bw_triad,
            (GRID * GRID) as f64 / t_fv
        );
    });
}
