//! `onsager bench rhs <model> [--cells N] [--block B] [--geometry G] [--repeat R]
//! [--path sweep|point|both] [--threads T] [--param NAME=VALUE] [--dump FILE] [--no-avx2]
//! [--json]`: the throughput of a model's
//! full right-hand side `∂ψ/∂t` (`solver::operators::rates`, ghost fills included)
//! on a uniform forest of `N²` cells in blocks of `B²`, timed alternately with a
//! STREAM triad `a = b + s c` in the same run (`solver::bandwidth::alternate`):
//! each right-hand-side evaluation is paired with one piece of the triad, and the
//! figures are medians over the pairs.
//!
//! Traffic is counted in the minimal model: every field read once and its rate
//! written once, 16 B per field per cell, against the triad's 24 B per element
//! (ghost cells and row buffers not counted), so `fraction_of_triad` is
//! `(bytes_per_cell · cells / t_rhs) / (24 · triad length / t_triad)`, the median
//! over pairs. The state is smooth, inside each built-in model's domain:
//! `ψ_k = 0.25 + 0.1 sin(2π(x + k/7)) cos(2π y)`.
//!
//! `--dump FILE` writes that state and the rates of the first path timed, for a
//! second implementation to be checked against (`benches/peers/`): `2 n N²`
//! little-endian f64, first the state then the rates, each field after field (the
//! model's field order), each field in rows of constant `y` from the bottom, `x`
//! fastest within a row (global cell `(i, j)` at `k N² + j N + i`).

use clap::{Args, Subcommand, ValueEnum};

use std::io::Write;
use std::path::{Path, PathBuf};

use super::eval::parse_assignment;
use super::{cli_error, find_model, CliError};
use crate::runtime::mesh::{BlockData, BlockLayout, Boundary, Domain, Forest, Geometry};
use crate::runtime::model::{set_wide_simd, wide_simd, Model};
use crate::runtime::registry::ModelEntry;
use crate::runtime::solver::bandwidth::{alternate, median, triad_piece, TRIAD_BYTES};
use crate::runtime::solver::operators::{rates, RhsPath, Workspace};

/// Elements per triad array: 2²⁵ f64 (256 MiB each, 768 MiB for the three), beyond
/// the last-level cache of the machines this was measured on.
pub const TRIAD_LEN: usize = 1 << 25;

/// Triad pieces, one timed before each right-hand-side evaluation.
const PIECES: usize = 8;

/// Arguments of `onsager bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchKind,
}

#[derive(Subcommand, Debug)]
enum BenchKind {
    /// Cells per second of a model's right-hand side against a STREAM triad.
    Rhs(RhsArgs),
}

/// Which right-hand-side implementation to time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PathChoice {
    /// The generated block sweeps.
    Sweep,
    /// The point kernels (the sweeps' slow twin).
    Point,
    /// Both, one after the other (each paired with its own triad pieces).
    Both,
}

/// Which coordinate metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GeometryChoice {
    /// Cartesian, periodic on every side.
    Cartesian,
    /// Axisymmetric about `r = 0`, walls elsewhere.
    Axisymmetric,
}

/// Arguments of `onsager bench rhs`.
#[derive(Args, Debug)]
pub struct RhsArgs {
    /// The model (`onsager models` lists them).
    pub model: String,
    /// Cells per side of the uniform forest (`N²` cells on the unit square).
    #[arg(long, default_value_t = 1024)]
    pub cells: usize,
    /// Cells per block side (even, at least 4, dividing `--cells`).
    #[arg(long, default_value_t = 32)]
    pub block: usize,
    /// The coordinate metric.
    #[arg(long, value_enum, default_value_t = GeometryChoice::Cartesian)]
    pub geometry: GeometryChoice,
    /// Rounds of the triad's pieces; each round times `8` right-hand sides.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Which implementation to time.
    #[arg(long, value_enum, default_value_t = PathChoice::Both)]
    pub path: PathChoice,
    /// Worker threads of the right-hand side.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Override a model parameter (repeatable): `--param NAME=VALUE`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Write the state and the rates of the first path timed to this file (raw
    /// little-endian f64, the layout of the module documentation).
    #[arg(long, value_name = "FILE")]
    pub dump: Option<PathBuf>,
    /// Run the sweeps' baseline compilation (SSE2 on x86-64) even where the
    /// processor has AVX2 (the same bits, fewer lanes).
    #[arg(long)]
    pub no_avx2: bool,
    /// One JSON object per line per path (`{"model", "cells", "cells_per_second",
    /// "bytes_per_cell", "triad_gbs", "fraction_of_triad", …}`).
    #[arg(long)]
    pub json: bool,
}

/// One measured path.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RhsFigure {
    /// Model name on the command line.
    pub model: String,
    /// Interior cells of the forest.
    pub cells: usize,
    /// Median right-hand-side evaluations per second times `cells`.
    pub cells_per_second: f64,
    /// Minimal traffic per cell: 16 B per field.
    pub bytes_per_cell: f64,
    /// Median triad bandwidth in the same run, minimal traffic (24 B/element), GB/s.
    pub triad_gbs: f64,
    /// Median over pairs of the right-hand side's minimal-traffic bandwidth over
    /// the triad's.
    pub fraction_of_triad: f64,
    /// `sweep` or `point`.
    pub path: &'static str,
    /// `cartesian` or `axisymmetric`.
    pub geometry: &'static str,
    /// Cells per block side.
    pub block: usize,
    /// Worker threads.
    pub threads: usize,
    /// Whether the model has generated sweeps (on `sweep` without them, the point
    /// kernels ran).
    pub model_has_sweeps: bool,
    /// Whether the sweeps ran, in their AVX2 compilation.
    pub avx2: bool,
}

/// Runs `onsager bench ...`.
pub fn run(models: &[ModelEntry], args: &BenchArgs) -> Result<String, CliError> {
    match &args.what {
        BenchKind::Rhs(a) => rhs(models, a),
    }
}

/// The checked arguments: the model, then the forest it runs on.
fn setup(models: &[ModelEntry], a: &RhsArgs) -> Result<(Box<dyn Model<2>>, Forest<2>), CliError> {
    let entry = find_model(models, Some(&a.model))?;
    if a.block < 4 || !a.block.is_multiple_of(2) {
        return Err(cli_error!(
            "--block must be even and at least 4, got {}",
            a.block
        ));
    }
    if a.cells == 0 || !a.cells.is_multiple_of(a.block) {
        return Err(cli_error!(
            "--cells must be a positive multiple of --block ({}), got {}",
            a.block,
            a.cells
        ));
    }
    if a.cells > 1 << 14 {
        return Err(cli_error!("--cells must be at most 16384, got {}", a.cells));
    }
    if a.repeat == 0 {
        return Err(cli_error!("--repeat must be at least 1"));
    }
    if a.threads == 0 {
        return Err(cli_error!("--threads must be at least 1"));
    }
    let (geometry, boundaries) = match a.geometry {
        GeometryChoice::Cartesian => (Geometry::Cartesian, [[Boundary::Periodic; 2]; 2]),
        GeometryChoice::Axisymmetric => (
            Geometry::Axisymmetric,
            [
                [Boundary::SymmetryAxis, Boundary::Wall],
                [Boundary::Wall; 2],
            ],
        ),
    };
    let domain = Domain {
        lo: [0.0, 0.0],
        hi: [1.0, 1.0],
        boundaries,
        geometry,
    };
    let roots = a.cells / a.block;
    let forest = Forest::uniform(domain, [roots, roots], BlockLayout::new(a.block), 0)
        .map_err(|e| cli_error!("the forest: {e}"))?;
    let mut model = (entry.new_2d)();
    for p in &a.params {
        let (name, v) = parse_assignment(p, "--param")?;
        model
            .set_param(&name, v)
            .map_err(|e| cli_error!("--param {name}: {e}"))?;
    }
    Ok((model, forest))
}

/// The smooth initial state of the module documentation.
fn state(model: &dyn Model<2>, forest: &Forest<2>) -> Vec<BlockData<2>> {
    let n = model.info().fields.len();
    forest
        .ids()
        .map(|id| {
            let g = forest.geometry(id);
            let mut b = BlockData::zeros(forest.layout(), n);
            for c in forest.layout().interior().iter() {
                let x = g.cell_centre(c);
                for k in 0..n {
                    let v = 0.25
                        + 0.1
                            * (std::f64::consts::TAU * (x[0] + k as f64 / 7.0)).sin()
                            * (std::f64::consts::TAU * x[1]).cos();
                    b.set(k, c, v);
                }
            }
            b
        })
        .collect()
}

/// `state` then `rate` in the `--dump` layout: per array, field after field, global
/// cell `(i, j)` at `k N² + j N + i`.
fn dump_bytes(
    forest: &Forest<2>,
    side: usize,
    n: usize,
    state: &[BlockData<2>],
    rate: &[BlockData<2>],
) -> Vec<u8> {
    let cells = side * side;
    let mut values = vec![0.0f64; 2 * n * cells];
    for (id, (s, r)) in forest.ids().zip(state.iter().zip(rate)) {
        let first = forest.geometry(id).first;
        for c in forest.layout().interior().iter() {
            let at = (first.0[1] + c.0[1]) as usize * side + (first.0[0] + c.0[0]) as usize;
            for k in 0..n {
                values[k * cells + at] = s.get(k, c);
                values[(n + k) * cells + at] = r.get(k, c);
            }
        }
    }
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn file_write(path: &Path, mut file: std::fs::File, bytes: &[u8]) -> Result<(), CliError> {
    file.write_all(bytes)
        .and_then(|()| file.sync_all())
        .map_err(|e| cli_error!("--dump {}: {e}", path.display()))
}

fn rhs(models: &[ModelEntry], a: &RhsArgs) -> Result<String, CliError> {
    let (model, forest) = setup(models, a)?;
    // Opened before the timing, so a bad path is refused at once; written whole
    // at the end, removed if the run fails.
    let mut dump = match &a.dump {
        Some(path) => Some((
            path,
            std::fs::File::create(path)
                .map_err(|e| cli_error!("--dump {}: {e}", path.display()))?,
        )),
        None => None,
    };
    let result = timed(&model, &forest, a, &mut dump);
    if result.is_err() {
        if let Some(path) = &a.dump {
            let _ = std::fs::remove_file(path);
        }
    }
    result
}

fn timed<M: Model<2> + 'static>(
    model: &M,
    forest: &Forest<2>,
    a: &RhsArgs,
    dump: &mut Option<(&PathBuf, std::fs::File)>,
) -> Result<String, CliError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .map_err(|e| cli_error!("a pool of {} threads: {e}", a.threads))?;
    if a.no_avx2 {
        set_wide_simd(false);
    }
    let n = model.info().fields.len();
    let cells = a.cells * a.cells;
    let bytes_per_cell = 16.0 * n as f64;
    let paths: &[(RhsPath, &'static str)] = match a.path {
        PathChoice::Sweep => &[(RhsPath::Sweep, "sweep")],
        PathChoice::Point => &[(RhsPath::Point, "point")],
        PathChoice::Both => &[(RhsPath::Sweep, "sweep"), (RhsPath::Point, "point")],
    };
    let geometry = match a.geometry {
        GeometryChoice::Cartesian => "cartesian",
        GeometryChoice::Axisymmetric => "axisymmetric",
    };
    let (mut ta, tb, tc) = (
        vec![0.0f64; TRIAD_LEN],
        vec![1.0f64; TRIAD_LEN],
        vec![2.0f64; TRIAD_LEN],
    );
    let mut figures = Vec::new();
    for &(path, path_name) in paths {
        let mut u = state(model, forest);
        let mut ws = Workspace::new(forest, n);
        ws.path = path;
        let mut rate = vec![BlockData::zeros(forest.layout(), n); forest.len()];
        let t = pool.install(|| {
            alternate(
                |p| triad_piece(&mut ta, &tb, &tc, p, PIECES),
                |_| rates(model, forest, &mut u, 0.0, None, &mut ws, &mut rate),
                PIECES,
                a.repeat,
            )
        });
        // The rates are finite (a benchmark of NaNs would measure nothing).
        if let Some(bad) = rate
            .iter()
            .flat_map(|b| b.as_slice())
            .find(|v| !v.is_finite())
        {
            return Err(cli_error!(
                "{}: non-finite rate {bad} on the benchmark state",
                a.model
            ));
        }
        if let Some((path, file)) = dump.take() {
            file_write(path, file, &dump_bytes(forest, a.cells, n, &u, &rate))?;
        }
        let triad_bytes = TRIAD_BYTES[0] * TRIAD_LEN as f64 / PIECES as f64;
        let rhs_bytes = bytes_per_cell * cells as f64;
        let t_rhs = median(t.iter().map(|p| p.1).collect());
        let t_triad = median(t.iter().map(|p| p.0).collect());
        figures.push(RhsFigure {
            model: a.model.clone(),
            cells,
            cells_per_second: cells as f64 / t_rhs,
            bytes_per_cell,
            triad_gbs: triad_bytes / t_triad / 1e9,
            fraction_of_triad: median(
                t.iter()
                    .map(|&(tt, tr)| (rhs_bytes / tr) / (triad_bytes / tt))
                    .collect(),
            ),
            path: path_name,
            geometry,
            block: a.block,
            threads: a.threads,
            model_has_sweeps: model.has_block_sweeps(),
            avx2: path == RhsPath::Sweep && model.has_block_sweeps() && wide_simd(),
        });
    }
    let mut out = String::new();
    for f in &figures {
        if a.json {
            out.push_str(&serde_json::to_string(f).map_err(|e| cli_error!("serialising: {e}"))?);
            out.push('\n');
        } else {
            out.push_str(&format!(
                "{} {} {}² cells ({}, blocks of {}², {} thread{}{}): {:.3e} cells/s, {:.1} GB/s at {} B/cell = {:.0} % of the triad ({:.2} GB/s alongside)\n",
                f.model,
                f.path,
                a.cells,
                f.geometry,
                f.block,
                f.threads,
                if f.threads == 1 { "" } else { "s" },
                if f.avx2 { ", AVX2" } else { "" },
                f.cells_per_second,
                f.cells_per_second * f.bytes_per_cell / 1e9,
                f.bytes_per_cell,
                100.0 * f.fraction_of_triad,
                f.triad_gbs,
            ));
        }
    }
    Ok(out)
}
