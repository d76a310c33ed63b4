//! Finite-volume throughput: a STREAM triad `a = b + s c` against (1) a hand-written
//! 5-point diffusion update on a flat array, (2) the runtime's structured per-block
//! diffusion kernel (`solver::bandwidth::diffusion_block`) over every ghosted block of
//! a uniform forest, for several block sizes, (3) the ghost fill alone and (4) the
//! generic model-driven right-hand side (`solver::operators::rates`, ghost fills
//! included) with a linear-diffusion model; and cell updates per second of the FV
//! right-hand side for Allen–Cahn on uniform and adapted forests.
//!
//! Bytes are counted in two traffic models, the same for the triad and the stencils:
//! *minimal* (every array element read or written once: triad 24 B per element, a
//! stencil 16 B per interior cell — read ψ, write ∂ψ/∂t) and *write-allocate* (each
//! store also reads its line first: triad 32 B, stencil 24 B). Ghost cells are not
//! counted (a block kernel reads its ghost ring and its blocks' padded rows at its own
//! cost). All single-threaded for a like-for-like ratio. After the criterion groups,
//! each kernel is timed alternately with the triad, piece by piece, and the ratio
//! printed is the median over those pairs, so both sides of a ratio see nearly the
//! same machine load.

#[path = "../tests/solver_models/mod.rs"]
mod solver_models;

use criterion::{black_box, BenchmarkId, Criterion, Throughput};
use onsager_runtime::mesh::{
    fill_ghosts, BlockData, BlockLayout, Boundary, Domain, Forest, Geometry, Mark,
};
use onsager_runtime::solver::bandwidth::{
    alternate, diffusion_block, diffusion_blocks, median, piece, triad, triad_piece, STENCIL_BYTES,
    TRIAD_BYTES,
};
use onsager_runtime::solver::operators::{even_components, rates, Workspace};
use solver_models::{AllenCahn, Diffusion};

/// Triad length: 3 × 512 MiB, well beyond the 480 MiB L3 this machine reports, so the
/// triad measures memory, not cache, bandwidth.
const STREAM_N: usize = 1 << 26;
/// Side of the bandwidth grids: 512 MiB per array (ψ and ∂ψ/∂t), also beyond L3.
const GRID: usize = 8192;
/// Side of the grid of the generic path and the ghost fill (too slow at [`GRID`]); its
/// ratio is against the same triad, so it mixes regimes — the generic path is far from
/// bandwidth-bound either way.
const GENERIC_GRID: usize = 1024;
/// Cells per block side of the generic path's forest.
const BLOCK_GENERIC: usize = 32;

/// `r = D ∇²u` with the 5-point stencil and mirror (zero-flux) walls, summed as
/// `D (u_W + u_E + u_S + u_N − 4 u_C)`: branch-free rows of zipped slices, the two wall
/// columns of each row outside the loop.
fn diffusion_5pt(u: &[f64], r: &mut [f64], n: usize, d_over_h2: f64) {
    diffusion_5pt_rows(u, r, n, d_over_h2, 0..n);
}

/// [`diffusion_5pt`] on the rows `rows` only.
fn diffusion_5pt_rows(
    u: &[f64],
    r: &mut [f64],
    n: usize,
    d_over_h2: f64,
    rows: std::ops::Range<usize>,
) {
    assert!(n >= 2 && u.len() == n * n && r.len() == n * n);
    for j in rows {
        let (jm, jp) = (j.saturating_sub(1), (j + 1).min(n - 1));
        let c = &u[j * n..(j + 1) * n];
        let (south, north) = (&u[jm * n..(jm + 1) * n], &u[jp * n..(jp + 1) * n]);
        let out = &mut r[j * n..(j + 1) * n];
        let cell = |w: f64, e: f64, s: f64, nn: f64, c: f64| d_over_h2 * (w + e + s + nn - 4.0 * c);
        out[0] = cell(c[0], c[1], south[0], north[0], c[0]);
        out[n - 1] = cell(c[n - 2], c[n - 1], south[n - 1], north[n - 1], c[n - 1]);
        for ((x, (w, e)), ((s, nn), c)) in out[1..n - 1]
            .iter_mut()
            .zip(c[..n - 2].iter().zip(&c[2..]))
            .zip(
                south[1..n - 1]
                    .iter()
                    .zip(&north[1..n - 1])
                    .zip(&c[1..n - 1]),
            )
        {
            *x = cell(*w, *e, *s, *nn, *c);
        }
    }
}

/// Cells per block side of the bandwidth forests: the default block, the 32² blocks
/// of earlier runs and a large block (`mesh.block_cells` is a config key) whose ghost
/// ring and padded rows cost little.
const BLOCKS: [usize; 3] = [16, 32, 128];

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

/// The structured kernel over every block (ghosts already filled), as the runtime
/// sweeps a slice of blocks: the next block's lines requested ahead.
fn block_sweep(f: &Forest<2>, u: &[BlockData<2>], r: &mut [BlockData<2>]) {
    diffusion_blocks(f.layout(), f.cell_size(0), 1.0, u, r, 0);
}

/// The same kernel called block by block, with no request ahead.
fn block_sweep_cold(f: &Forest<2>, u: &[BlockData<2>], r: &mut [BlockData<2>]) {
    let dx = f.cell_size(0);
    for (ub, rb) in u.iter().zip(r.iter_mut()) {
        diffusion_block(f.layout(), dx, 1.0, ub.component(0), rb.component_mut(0));
    }
}

/// A kernel timed alternately with the triad: median seconds of each and the median
/// over pairs of `(t_triad / t_kernel)`, the bandwidth ratio up to the bytes factors.
struct Paired {
    triad: f64,
    kernel: f64,
    speed: f64,
}

/// Pieces a sweep is cut into for [`paired`]: each piece still far beyond the caches
/// (the sweep cycles through every piece before it comes back), and a pair of pieces
/// is timed within a few tens of milliseconds, so load from other processes, which
/// changes over seconds, is nearly the same on both sides of a ratio.
const PIECES: usize = 8;

/// Times `triad(p)` and `kernel(p)` alternately for every piece `p < pieces`, `reps`
/// times round ([`alternate`]); piece `p` of each is the fraction `1/pieces` of its
/// whole sweep. The medians are scaled back to whole sweeps.
fn paired(
    triad: impl FnMut(usize),
    kernel: impl FnMut(usize),
    pieces: usize,
    reps: usize,
) -> Paired {
    let t = alternate(triad, kernel, pieces, reps);
    Paired {
        triad: pieces as f64 * median(t.iter().map(|p| p.0).collect()),
        kernel: pieces as f64 * median(t.iter().map(|p| p.1).collect()),
        speed: median(t.iter().map(|p| p.0 / p.1).collect()),
    }
}

impl Paired {
    /// `name: X GB/s, R % of the triad (minimal traffic); X' GB/s, R' % (write-allocate)`
    /// for a kernel over `cells` interior cells.
    fn line(&self, name: &str, cells: usize) -> String {
        let models = ["minimal", "write-allocate"];
        let parts: Vec<String> = (0..2)
            .map(|m| {
                let bw = STENCIL_BYTES[m] * cells as f64 / self.kernel;
                let pct = 100.0 * self.speed * (STENCIL_BYTES[m] * cells as f64)
                    / (TRIAD_BYTES[m] * STREAM_N as f64);
                format!("{:.2} GB/s, {pct:.0}% of triad ({})", bw / 1e9, models[m])
            })
            .collect();
        format!(
            "{name}: {}; {:.3e} cells/s; triad alongside {:.2} GB/s (minimal)",
            parts.join("; "),
            cells as f64 / self.kernel,
            TRIAD_BYTES[0] * STREAM_N as f64 / self.triad / 1e9
        )
    }
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        let mut c = Criterion::default().configure_from_args();
        let mut report = Vec::new();
        let b: Vec<f64> = (0..STREAM_N).map(|i| i as f64).collect();
        let cc: Vec<f64> = (0..STREAM_N).map(|i| 1.0 / (1.0 + i as f64)).collect();
        let mut a = vec![0.0; STREAM_N];
        let mut g = c.benchmark_group("bandwidth");
        g.throughput(Throughput::Bytes(24 * STREAM_N as u64));
        g.bench_function("stream_triad", |bch| {
            bch.iter(|| triad(&mut a, &b, &cc, black_box(3.0)))
        });
        {
            let u: Vec<f64> = (0..GRID * GRID).map(|i| (i as f64 * 1e-3).sin()).collect();
            let mut r = vec![0.0; GRID * GRID];
            g.throughput(Throughput::Bytes(16 * (GRID * GRID) as u64));
            g.bench_function("diffusion_5pt_hand", |bch| {
                bch.iter(|| diffusion_5pt(&u, &mut r, GRID, black_box(1.0)))
            });
            let p = paired(
                |p| triad_piece(&mut a, &b, &cc, p, PIECES),
                |p| diffusion_5pt_rows(&u, &mut r, GRID, black_box(1.0), piece(GRID, p, PIECES)),
                PIECES,
                5,
            );
            report.push(p.line(
                &format!("hand 5-point diffusion, {GRID}² flat array"),
                GRID * GRID,
            ));
        }
        g.finish();
        let profile = |x: [f64; 2]| (10.0 * x[0]).sin() * (7.0 * x[1]).cos();
        let comps = even_components(1);
        let mut g = c.benchmark_group("bandwidth_blocks");
        g.sample_size(10);
        for block in BLOCKS {
            let forest = uniform(GRID, block);
            let mut ub = sample(&forest, profile);
            let mut rb = zeros(&forest);
            fill_ghosts(&forest, &mut ub, &comps);
            g.throughput(Throughput::Bytes(16 * (GRID * GRID) as u64));
            g.bench_with_input(
                BenchmarkId::new("diffusion_block_kernel", block),
                &block,
                |bch, _| bch.iter(|| block_sweep(&forest, &ub, &mut rb)),
            );
            let p = paired(
                |p| triad_piece(&mut a, &b, &cc, p, PIECES),
                |p| {
                    let q = piece(ub.len(), p, PIECES);
                    block_sweep(&forest, &ub[q.clone()], &mut rb[q])
                },
                PIECES,
                5,
            );
            report.push(p.line(
                &format!("structured block kernel, {block}² blocks, {GRID}² cells"),
                cells(&forest),
            ));
            if block == 32 {
                let p = paired(
                    |p| triad_piece(&mut a, &b, &cc, p, PIECES),
                    |p| {
                        let q = piece(ub.len(), p, PIECES);
                        block_sweep_cold(&forest, &ub[q.clone()], &mut rb[q])
                    },
                    PIECES,
                    5,
                );
                report.push(p.line(
                    &format!(
                        "structured block kernel without the request ahead, {block}² blocks, \
                         {GRID}² cells"
                    ),
                    cells(&forest),
                ));
            }
        }
        let small = uniform(GENERIC_GRID, BLOCK_GENERIC);
        let mut us = sample(&small, profile);
        let mut rs = zeros(&small);
        let model = Diffusion { d: 1.0 };
        let mut ws = Workspace::new(&small, 1);
        g.throughput(Throughput::Bytes(16 * (GENERIC_GRID * GENERIC_GRID) as u64));
        g.bench_function("ghost_fill_mesh", |bch| {
            bch.iter(|| fill_ghosts(&small, &mut us, &comps))
        });
        g.bench_function("ghost_fill_plan", |bch| {
            bch.iter(|| ws.ghosts.fill(&mut us, &comps, &mut ws.ghost_scratch))
        });
        g.bench_function("diffusion_fv_generic", |bch| {
            bch.iter(|| rates(&model, &small, &mut us, 0.0, None, &mut ws, &mut rs))
        });
        g.finish();
        let generic_cells = cells(&small);
        let p = paired(
            |_| triad(&mut a, &b, &cc, black_box(3.0)),
            |_| fill_ghosts(&small, &mut us, &comps),
            1,
            7,
        );
        report.push(p.line(
            &format!(
                "ghost fill (mesh::fill_ghosts), {GENERIC_GRID}² cells in {BLOCK_GENERIC}² blocks"
            ),
            generic_cells,
        ));
        let p = paired(
            |_| triad(&mut a, &b, &cc, black_box(3.0)),
            |_| ws.ghosts.fill(&mut us, &comps, &mut ws.ghost_scratch),
            1,
            7,
        );
        report.push(p.line(
            &format!(
                "ghost fill (compiled plan), {GENERIC_GRID}² cells in {BLOCK_GENERIC}² blocks"
            ),
            generic_cells,
        ));
        let p = paired(
            |_| triad(&mut a, &b, &cc, black_box(3.0)),
            |_| rates(&model, &small, &mut us, 0.0, None, &mut ws, &mut rs),
            1,
            7,
        );
        report.push(p.line(
            &format!(
                "generic FV diffusion (rates, ghost fills included), {GENERIC_GRID}² cells in \
                 {BLOCK_GENERIC}² blocks"
            ),
            generic_cells,
        ));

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

        println!(
            "Bandwidth, one thread, each kernel timed alternately with a STREAM triad over \
             3 × {STREAM_N} f64, in {PIECES} pieces for the {GRID}² sweeps (medians; ratio = \
             median over pairs). Traffic models: minimal \
             (triad 24 B/element, stencil 16 B/cell) and write-allocate (triad 32 B, stencil \
             24 B); ghost cells not counted."
        );
        for line in report {
            println!("  {line}");
        }
    });
}
