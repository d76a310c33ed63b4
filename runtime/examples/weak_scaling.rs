//! A weak-scaling model of the phase-field step split over ranks: a uniform 3D
//! forest of `blocks` leaf blocks of `n³` cells per rank, split into contiguous
//! Morton ranges (`Partition::by_cells`), and per rank the exact ghost traffic of
//! the split run — the interior cells of other ranks' leaves its ghost plan reads
//! (`GhostPlan::for_leaves`, what `DistributedGhosts` receives) and the ranks they
//! come from. From these, with the measured cost of a cell's right-hand side and an
//! assumed network (latency α, bandwidth β per rank), the time of a step
//!
//! ```text
//! t_step = s (W n³ t_cell + Σ_fills (m α + 8 c F_fill / β))            (per stage)
//!        + 2 α log₂P (Δt maximum) + α log₂P (stop broadcast)
//!        + 2 (α log₂P + 8 r P / β) (non-finite and domain checks: all-gathers)
//! ```
//!
//! (`s` stages, `m` peers and `c` received cells of the busiest rank, `F_fill`
//! components per fill, `r` words per rank of a check's record; no overlap of
//! communication with computation, as in the implementation) and the efficiency
//! `E(P) = t_step(1) / t_step(P)`. The traffic is counted on the real partitions;
//! the times are a model, labelled so in the output.
//!
//! ```sh
//! cargo run --release -p onsager-runtime --example weak_scaling -- \
//!     [--cell-seconds T] [--latency A] [--bandwidth B] [--blocks W] [--n N]
//! ```

use onsager_runtime::mesh::{
    BlockLayout, Boundary, Domain, Forest, Geometry, GhostPlan, Partition,
};
use std::collections::BTreeSet;

/// Reads `--name value` from the arguments, else `default`.
fn arg(args: &[String], name: &str, default: f64) -> f64 {
    match args.iter().position(|a| a == name) {
        None => default,
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .filter(|v: &f64| v.is_finite() && *v > 0.0)
            .unwrap_or_else(|| {
                eprintln!("error: {name} takes a positive number");
                std::process::exit(2)
            }),
    }
}

/// The busiest rank's `(peers, cells received per component and fill)` over the
/// ranks of the partition of `forest` into `parts`.
fn traffic(forest: &Forest<3>, parts: usize) -> (usize, usize) {
    let partition = Partition::by_cells(forest, parts);
    let mut worst = (0, 0);
    for r in 0..parts {
        let plan = GhostPlan::for_leaves(forest, partition.range(r));
        let peers: BTreeSet<usize> = plan.halo.iter().map(|(l, _)| partition.owner(*l)).collect();
        let cells: usize = plan.halo.iter().map(|(_, c)| c.len()).sum();
        worst = (worst.0.max(peers.len()), worst.1.max(cells));
    }
    worst
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // Defaults: the reference model (4 fields; the species' potentials a second
    // fill of 2 components), SSP-RK2, blocks of 16³, 64 blocks per rank.
    let t_cell = arg(&args, "--cell-seconds", 1.0e-7);
    let alpha = arg(&args, "--latency", 2.0e-6);
    let beta = arg(&args, "--bandwidth", 5.0e9);
    let w = arg(&args, "--blocks", 64.0) as usize;
    let n = arg(&args, "--n", 16.0) as usize;
    let (stages, fills) = (2.0, [4.0, 2.0]);
    // Words per rank of the two checks' all-gathers (non-finite: 4 + D; domain:
    // 2 + D + fields).
    let check_words = [7.0, 9.0];
    println!(
        "weak scaling (model): {w} blocks of {n}³ cells per rank, t_cell = {t_cell:e} s \
         (measured input), α = {alpha:e} s, β = {beta:e} B/s (assumed)"
    );
    println!("ranks  peers  ghost cells/fill  t_comp (s)  t_comm (s)  E");
    let mut t1 = None;
    for ranks in [1usize, 8, 64, 512, 1024] {
        let total = ranks * w;
        // A cube of 8^L blocks (times 2 along x when the count is not a power of 8).
        let level = (total as f64).log(8.0).floor() as u8;
        let roots = total / 8usize.pow(level as u32);
        let domain = Domain {
            lo: [0.0; 3],
            hi: [roots as f64, 1.0, 1.0],
            boundaries: [[Boundary::Periodic; 2]; 3],
            geometry: Geometry::Cartesian,
        };
        let forest = Forest::uniform(domain, [roots, 1, 1], BlockLayout::new(n), level)
            .expect("a uniform forest");
        assert_eq!(forest.len(), total);
        let (peers, cells) = if ranks == 1 {
            (0, 0)
        } else {
            traffic(&forest, ranks)
        };
        let logp = (ranks as f64).log2();
        let t_comp = stages * (w * n.pow(3)) as f64 * t_cell;
        let exchange: f64 = fills
            .iter()
            .map(|f| {
                if peers == 0 {
                    0.0
                } else {
                    peers as f64 * alpha + 8.0 * cells as f64 * f / beta
                }
            })
            .sum();
        let reductions = 3.0 * alpha * logp
            + check_words
                .iter()
                .map(|r| alpha * logp + 8.0 * r * ranks as f64 / beta)
                .sum::<f64>();
        let t_comm = stages * exchange + if ranks > 1 { reductions } else { 0.0 };
        let t_step = t_comp + t_comm;
        let base = *t1.get_or_insert(t_step);
        println!(
            "{ranks:5}  {peers:5}  {cells:16}  {t_comp:10.3e}  {t_comm:10.3e}  {:.3}",
            base / t_step
        );
    }
}
