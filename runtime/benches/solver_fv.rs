//! Finite-volume throughput: a STREAM triad `a = b + s c` against (1) a hand-written
//! 5-point diffusion update on a flat array, (2) the runtime's structured per-block
//! diffusion kernel (`solver::operators::diffusion_block`) over every ghosted block of
//! a uniform forest, (3) the ghost fill alone and (4) the generic model-driven
//! right-hand side (`solver::operators::rates`, ghost fills included) with a
//! linear-diffusion model, in bytes per second of minimal traffic (read ψ, write
//! ∂ψ/∂t: 16 B per cell; the triad moves 24 B per element); and cell updates per
//! second of the FV right-hand side for Allen–Cahn on uniform and adapted forests.
//! All single-threaded for a like-for-like ratio, which is printed after the
//! criterion groups from medians measured in this run.

#[path = "../tests/solver_models/mod.rs"]
mod solver_models;

use criterion::{black_box, BenchmarkId, Criterion, Throughput};
use onsager_runtime::mesh::{
    fill_ghosts, BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, Mark,
};
use onsager_runtime::solver::operators::{diffusion_block, even_components, rates, Workspace};
use solver_models::{AllenCahn, Diffusion};
use std::time::Instant;

/// Triad length: 3 × 512 MiB, well beyond the 480 MiB L3 this machine reports, so the
/// triad measures memory, not cache, bandwidth.
const STREAM_N: usize = 1 << 26;
/// Side of the bandwidth grids: 512 MiB per array (ψ and ∂ψ/∂t), also beyond L3.
const GRID: usize = 8192;
/// Side of the grid of the generic path and the ghost fill (too slow at [`GRID`]); its
/// ratio is against the same triad, so it mixes regimes — the generic path is far from
/// bandwidth-bound either way.
const GENERIC_GRID: usize = 1024;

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

/// Cells per block side of the bandwidth forest.
const BLOCK: usize = 32;

fn uniform(n: usize, block: usize) -> Forest<2> {
    let d = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [[Boundary::Wall; 2]; 2],
        geometry: Geometry::Cartesian,
    };
    Forest::uniform(d, [n / block, n / block], BlockLayout::new(block), 0).unwrap()
}

/// Base blocks of 16 cells, those near the circle r = 0.3 around (0, 0.5) refined once.
fn adapted(n: usize) -> Forest<2> {
    let d = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries: [
            [Boundary::SymmetryAxis, Boundary::Wall],
            [Boundary::Wall; 2],
        ],
        geometry: Geometry::Axisymmetric,
    };
    let f = Forest::uniform(d, [n / 16, n / 16], BlockLayout::new(16), 0).unwrap();
    let marks: Vec<Mark> = f
        .ids()
        .map(|id| {
            let g = f.geometry(id);
            let x = g.cell_hi(onsager_runtime::mesh::IVec([7, 7]));
            let r = (x[0] * x[0] + (x[1] - 0.5).powi(2)).sqrt();
            if (r - 0.3).abs() < 0.1 {
                Mark::Refine
            } else {
                Mark::Keep
            }
        })
        .collect();
    f.adapt(&marks)
}

fn sample(f: &Forest<2>, u: impl Fn([f64; 2]) -> f64) -> Vec<BlockData<2>> {
    f.ids()
        .map(|id| {
            let g = f.geometry(id);
            let mut b = BlockData::zeros(f.layout(), 1);
            for c in f.layout().interior().iter() {
                b.set(0, c, u(g.cell_centroid(c)));
            }
            b
        })
        .collect()
}

fn zeros(f: &Forest<2>) -> Vec<BlockData<2>> {
    vec![BlockData::zeros(f.layout(), 1); f.len()]
}

fn cells(f: &Forest<2>) -> usize {
    f.len() * f.layout().interior_cells()
}

/// The structured kernel over every block (ghosts already filled).
fn block_sweep(f: &Forest<2>, u: &[BlockData<2>], r: &mut [BlockData<2>]) {
    let dx = f.cell_size(0);
    for (ub, rb) in u.iter().zip(r.iter_mut()) {
        diffusion_block(f.layout(), dx, 1.0, ub.component(0), rb.component_mut(0));
    }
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
        let forest = uniform(GRID, BLOCK);
        let profile = |x: [f64; 2]| (10.0 * x[0]).sin() * (7.0 * x[1]).cos();
        let mut ub = sample(&forest, profile);
        let mut rb = zeros(&forest);
        let comps = even_components(1);
        fill_ghosts(&forest, &mut ub, &comps);
        let small = uniform(GENERIC_GRID, BLOCK);
        let mut us = sample(&small, profile);
        let mut rs = zeros(&small);
        let model = Diffusion { d: 1.0 };
        let mut ws = Workspace::new(&small, 1);
        let mut g = c.benchmark_group("bandwidth_blocks");
        g.sample_size(10);
        g.throughput(Throughput::Bytes(16 * (GRID * GRID) as u64));
        g.bench_function("diffusion_block_kernel", |bch| {
            bch.iter(|| block_sweep(&forest, &ub, &mut rb))
        });
        g.throughput(Throughput::Bytes(16 * (GENERIC_GRID * GENERIC_GRID) as u64));
        g.bench_function("ghost_fill", |bch| {
            bch.iter(|| fill_ghosts(&small, &mut us, &comps))
        });
        g.bench_function("diffusion_fv_generic", |bch| {
            bch.iter(|| rates(&model, &small, &mut us, 0.0, None, &mut ws, &mut rs))
        });
        g.finish();

        let mut g = c.benchmark_group("fv_rhs_cell_updates");
        let ac = AllenCahn {
            w: 1.0,
            kappa: 1e-3,
            m: 1.0,
        };
        for (name, f) in [
            ("uniform_256", uniform(256, 16)),
            ("adapted_axisym_128", adapted(128)),
        ] {
            let mut u = sample(&f, |x| 0.5 + 0.3 * (7.0 * x[0]).sin());
            let mut out = zeros(&f);
            let mut ws = Workspace::new(&f, 1);
            g.throughput(Throughput::Elements(cells(&f) as u64));
            g.bench_with_input(BenchmarkId::new("allen_cahn", name), &f, |bch, f| {
                bch.iter(|| rates(&ac, f, &mut u, 0.0, None, &mut ws, &mut out))
            });
        }
        g.finish();
        c.final_summary();

        // Ratios from medians measured here, in the same process.
        let t_triad = median_secs(|| triad(&mut a, &b, &cc, black_box(3.0)), 15);
        let t_hand = median_secs(|| diffusion_5pt(&u, &mut r, GRID, black_box(1.0)), 15);
        let t_block = median_secs(|| block_sweep(&forest, &ub, &mut rb), 15);
        let t_ghost = median_secs(|| fill_ghosts(&small, &mut us, &comps), 7);
        let t_fv = median_secs(
            || rates(&model, &small, &mut us, 0.0, None, &mut ws, &mut rs),
            7,
        );
        let bw_triad = 24.0 * STREAM_N as f64 / t_triad;
        let bw_of = |cells: usize, t: f64| 16.0 * (cells * cells) as f64 / t;
        let pct_of = |cells: usize, t: f64| 100.0 * bw_of(cells, t) / bw_triad;
        let (bw, pct) = (|t| bw_of(GRID, t), |t| pct_of(GRID, t));
        let (bw_small, pct_small) = (|t| bw_of(GENERIC_GRID, t), |t| pct_of(GENERIC_GRID, t));
        println!(
            "STREAM triad {:.2} GB/s; hand 5-point diffusion {:.2} GB/s ({:.0}% of triad); \
             structured block kernel ({BLOCK}² blocks) {:.2} GB/s ({:.0}% of triad); \
             ({GRID}² cells); ghost fill {:.3e} s ({:.2} GB/s-equivalent, {:.0}%); \
             generic FV diffusion {:.2} GB/s ({:.0}% of triad), {:.3e} cells/s ({GENERIC_GRID}² cells)",
            bw_triad / 1e9,
            bw(t_hand) / 1e9,
            pct(t_hand),
            bw(t_block) / 1e9,
            pct(t_block),
            t_ghost,
            bw_small(t_ghost) / 1e9,
            pct_small(t_ghost),
            bw_small(t_fv) / 1e9,
            pct_small(t_fv),
            (GENERIC_GRID * GENERIC_GRID) as f64 / t_fv
        );
    });
}
