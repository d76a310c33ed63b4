//! The schedule loop: one loop for every [`Stepper`]. It steps to `t_end` (or
//! `max_steps` steps), each step limited to the next frame time so that frames land
//! on `t_end · k / frames`, `k = 0..=frames`; writes a VTU frame there (with a `.pvd`
//! index), a CSV row at every frame, every `csv_every` steps and at the end, a
//! checkpoint every `checkpoint_every` steps, at the end and when asked to stop
//! (SIGINT, SIGTERM: see [`schedule`]); calls the progress
//! callback after every step; stops on the first error of a step (non-finite values
//! name field, cell and time); and measures the wall time of the phases
//! ([`RunStats`]).
//!
//! A CSV row is the stepper's own columns ([`Stepper::columns`]) followed by those of
//! every extra [`Columns`] provider, in the order given. A new per-frame diagnostic
//! (e.g. of the contact line of a wetting drop, from the forest and the fields) is a
//! type implementing [`Columns`], passed to [`super::run_with`] (or [`schedule`]): its
//! names join the header and its values every row, without a change to the loop.
//!
//! ```
//! use onsager_runtime::driver::{Columns, FieldState};
//! use onsager_runtime::io::csv::Value;
//! use onsager_runtime::ModelInfo;
//!
//! /// The largest value of the first field over the interior cells.
//! struct PeakOfFirstField;
//!
//! impl<const D: usize> Columns<D> for PeakOfFirstField {
//!     fn names(&self, info: &ModelInfo) -> Vec<String> {
//!         vec![format!("max_{}", info.fields[0].name)]
//!     }
//!     fn values(&mut self, state: &FieldState<'_, D>) -> Vec<Value> {
//!         let interior = state.forest.layout().interior();
//!         let peak = state
//!             .blocks
//!             .iter()
//!             .flat_map(|b| interior.iter().map(move |c| b.get(0, c)))
//!             .fold(f64::NEG_INFINITY, f64::max);
//!         vec![Value::Real(peak)]
//!     }
//! }
//! ```

use super::stepper::{CellValues, PhaseSeconds, StepReport, Stepper};
use super::{OutputConfig, RunError};
use crate::io::csv::{write_descriptions, ColumnInfo, CsvSeries, Value};
use crate::io::vtk::{self, CellArray};
use crate::io::write_atomic;
use crate::mesh::{BlockData, Forest};
use crate::model::{Model, ModelInfo};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The file names a run writes into its output directory.
pub const CSV_NAME: &str = "series.csv";
/// Final (and periodic) checkpoint file name.
pub const CHECKPOINT_NAME: &str = "checkpoint.bin";
/// ParaView collection of the VTK frames.
pub const PVD_NAME: &str = "fields.pvd";
/// The units and meanings of the CSV columns ([`crate::io::csv::write_descriptions`]).
pub const SERIES_JSON_NAME: &str = "series.json";

/// The state a column provider reads at a row.
pub struct FieldState<'a, const D: usize> {
    /// The model (metadata, parameters, kernels).
    pub model: &'a dyn Model<D>,
    /// The forest of the model fields.
    pub forest: &'a Forest<D>,
    /// The model fields, one block per leaf in forest order: the interiors are the
    /// state, the ghosts are stale (fill them on a copy, [`crate::mesh::fill_ghosts`],
    /// for gradients).
    pub blocks: &'a [BlockData<D>],
    /// Time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// The report of the step just taken (none at the first row of a run).
    pub last: Option<&'a StepReport>,
}

/// Extra CSV columns computed from the state at every row (see the module
/// documentation).
pub trait Columns<const D: usize> {
    /// The column names (fixed for the run).
    fn names(&self, info: &ModelInfo) -> Vec<String>;
    /// One value per name, now.
    fn values(&mut self, state: &FieldState<'_, D>) -> Vec<Value>;
    /// The units and meanings of [`Columns::names`], for `series.json` (default:
    /// the names with an empty unit and no description).
    fn column_info(&self, info: &ModelInfo) -> Vec<ColumnInfo> {
        self.names(info)
            .into_iter()
            .map(|n| ColumnInfo::new(n, "", ""))
            .collect()
    }
}

/// Where a run stands, for progress reporting.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Time (s).
    pub time: f64,
    /// End time (s).
    pub t_end: f64,
    /// Steps taken.
    pub step: u64,
    /// Last Δt (s).
    pub dt: f64,
    /// Leaf cells.
    pub cells: usize,
    /// The limit that bound the last Δt (steppers that weigh several).
    pub binding: Option<&'static str>,
}

/// The multigrid iterations of the steps whose finest leaf level was one value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LevelSolves {
    /// Steps (one viscous and one pressure solve each).
    pub steps: u64,
    /// Viscous iterations summed over them.
    pub viscous_iterations: u64,
    /// Pressure iterations summed over them.
    pub pressure_iterations: u64,
}

/// What the steps of one invocation cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Steps taken by this invocation.
    pub steps: u64,
    /// Simulated time they covered, s.
    pub simulated: f64,
    /// Wall-clock seconds of the whole stepping loop (steps and output).
    pub wall: f64,
    /// Its split by phase.
    pub seconds: PhaseSeconds,
    /// Steppers with linear solves: iterations by the finest leaf level present
    /// during the step.
    pub solves: BTreeMap<u8, LevelSolves>,
    /// Steppers that weigh several Δt limits: how many steps each bound, by name.
    pub binding: BTreeMap<&'static str, u64>,
}

impl RunStats {
    fn record(&mut self, report: &StepReport) {
        self.steps += 1;
        self.seconds.add(&report.seconds);
        if let Some(s) = report.solves {
            let level = self.solves.entry(s.finest_level).or_default();
            level.steps += 1;
            level.viscous_iterations += s.viscous_iterations as u64;
            level.pressure_iterations += s.pressure_iterations as u64;
        }
        if let Some(name) = report.binding {
            *self.binding.entry(name).or_default() += 1;
        }
    }
}

/// What a finished run produced.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Final time (s).
    pub time: f64,
    /// Steps taken in total.
    pub steps: u64,
    /// VTK files written by this invocation.
    pub vtk_files: Vec<PathBuf>,
    /// The CSV series.
    pub csv: PathBuf,
    /// The final checkpoint.
    pub checkpoint: PathBuf,
    /// What the steps cost.
    pub stats: RunStats,
}

/// When a run ends and what it writes.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// End time, s.
    pub t_end: f64,
    /// Stop when the stepper's step count (from t = 0) reaches this, even before
    /// `t_end`.
    pub max_steps: u64,
    /// Frames, rows and checkpoints.
    pub output: OutputConfig,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |e| RunError::Io(format!("{}: {e}", path.display()))
}

fn frame_name(k: u64) -> String {
    format!("fields_{k:05}.vtu")
}

/// The piece of rank `rank` of frame `k` of a run split over ranks.
fn piece_name(k: u64, rank: usize) -> String {
    format!("fields_{k:05}_{rank}.vtu")
}

/// The `k` of a [`frame_name`] or of a `.pvtu` frame.
fn frame_index(name: &str) -> Option<u64> {
    let stem = name.strip_prefix("fields_")?;
    stem.strip_suffix(".vtu")
        .or_else(|| stem.strip_suffix(".pvtu"))?
        .parse()
        .ok()
}

/// The frame arrays of `values`.
fn cell_arrays(values: &[CellValues]) -> Vec<CellArray<'_>> {
    values
        .iter()
        .map(|a| CellArray {
            name: a.name,
            components: a.components,
            values: &a.values,
        })
        .collect()
}

/// The next frame at the stepper's time: one `.vtu` by the writer, or where the run
/// is split over ranks a piece by every process and the `.pvtu` by the writer. The
/// frame's number is the writer's.
fn write_frame<const D: usize, S: Stepper<D> + ?Sized>(
    stepper: &S,
    out: Option<&mut Outputs<'_>>,
    dir: &Path,
    format: vtk::VtuEncoding,
) -> Result<(), RunError> {
    let index = stepper.writer_value(out.as_ref().map_or(0, |o| o.next_index));
    let Some(piece) = stepper.frame_piece() else {
        return out.map_or(Ok(()), |o| o.frame(stepper, index));
    };
    let info = stepper.model().info();
    let path = dir.join(piece_name(index, piece.rank));
    let bytes = vtk::vtu_piece_bytes(
        stepper.forest(),
        piece.leaves.clone(),
        piece.blocks,
        info,
        stepper.time(),
        &cell_arrays(&piece.cell_arrays),
        format,
    );
    write_atomic(&path, &bytes).map_err(io(&path))?;
    let extra: Vec<(&str, usize)> = piece
        .cell_arrays
        .iter()
        .map(|a| (a.name, a.components))
        .collect();
    out.map_or(Ok(()), |o| {
        o.pieces_frame(info, stepper.time(), &extra, piece.ranks, index)
    })
}

/// The output files of a run and what has been written to them.
struct Outputs<'a> {
    dir: &'a Path,
    csv: CsvSeries,
    csv_path: PathBuf,
    checkpoint_path: PathBuf,
    pvd: Vec<(f64, String)>,
    /// The number of the next frame file.
    next_index: u64,
    vtk_files: Vec<PathBuf>,
    vtk_format: vtk::VtuEncoding,
}

impl<'a> Outputs<'a> {
    /// The output files of a run into `dir` with CSV columns `header` (described
    /// by `described`): a new series, or the one `continued` from the step
    /// `step_start` at `t_start` (its rows after that step dropped, the `.pvd`
    /// keeping the frames up to `t_start`).
    fn open(
        dir: &'a Path,
        header: &[String],
        described: &[ColumnInfo],
        continued: bool,
        step_start: u64,
        t_start: f64,
        plan: &Schedule,
    ) -> Result<Self, RunError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let csv_path = dir.join(CSV_NAME);
        let pvd_path = dir.join(PVD_NAME);
        let json_path = dir.join(SERIES_JSON_NAME);
        write_descriptions(&json_path, described).map_err(io(&json_path))?;
        let csv = if continued {
            CsvSeries::resume(&csv_path, header, step_start)
        } else {
            CsvSeries::create(&csv_path, header)
        }
        .map_err(io(&csv_path))?;
        let mut pvd = Vec::new();
        if continued && pvd_path.exists() {
            pvd = vtk::read_pvd(&pvd_path).map_err(io(&pvd_path))?;
            pvd.retain(|(t, _)| *t <= t_start);
        }
        let next_index = pvd
            .iter()
            .filter_map(|(_, f)| frame_index(f))
            .max()
            .map_or(0, |k| k + 1);
        Ok(Outputs {
            dir,
            csv,
            csv_path,
            checkpoint_path: dir.join(CHECKPOINT_NAME),
            pvd,
            next_index,
            vtk_files: Vec::new(),
            vtk_format: plan.output.vtk_format,
        })
    }

    fn row<const D: usize, S: Stepper<D> + ?Sized>(
        &mut self,
        stepper: &S,
        columns: &mut [&mut dyn Columns<D>],
        last: Option<&StepReport>,
    ) -> Result<(), RunError> {
        let mut row = stepper.row(last);
        let state = FieldState {
            model: stepper.model(),
            forest: stepper.forest(),
            blocks: stepper.blocks(),
            time: stepper.time(),
            step: stepper.step_count(),
            last,
        };
        for c in columns.iter_mut() {
            row.extend(c.values(&state));
        }
        self.csv.write(&row).map_err(io(&self.csv_path))
    }

    /// Frame `index` as one `.vtu` of the whole forest, listed in the `.pvd`.
    fn frame<const D: usize, S: Stepper<D> + ?Sized>(
        &mut self,
        stepper: &S,
        index: u64,
    ) -> Result<(), RunError> {
        let name = frame_name(index);
        let path = self.dir.join(&name);
        let arrays = stepper.cell_arrays();
        vtk::write_vtu_encoded(
            &path,
            stepper.forest(),
            stepper.blocks(),
            stepper.model().info(),
            stepper.time(),
            &cell_arrays(&arrays),
            self.vtk_format,
        )
        .map_err(io(&path))?;
        self.listed(stepper.time(), name, path, index)
    }

    /// Frame `index` of a run split over `ranks` ranks: the `.pvtu` naming the
    /// pieces the ranks write ([`piece_name`]), with the further cell arrays
    /// `extra` (name, components), listed in the `.pvd`.
    fn pieces_frame(
        &mut self,
        info: &ModelInfo,
        time: f64,
        extra: &[(&str, usize)],
        ranks: usize,
        index: u64,
    ) -> Result<(), RunError> {
        let name = format!("fields_{index:05}.pvtu");
        let path = self.dir.join(&name);
        let pieces: Vec<String> = (0..ranks).map(|r| piece_name(index, r)).collect();
        write_atomic(&path, vtk::pvtu_string(info, extra, &pieces).as_bytes())
            .map_err(io(&path))?;
        self.listed(time, name, path, index)
    }

    /// Frame `name` (number `index`, at `path`) added to the `.pvd`.
    fn listed(
        &mut self,
        time: f64,
        name: String,
        path: PathBuf,
        index: u64,
    ) -> Result<(), RunError> {
        self.next_index = index + 1;
        self.pvd.push((time, name));
        let pvd_path = self.dir.join(PVD_NAME);
        vtk::write_pvd(&pvd_path, &self.pvd).map_err(io(&pvd_path))?;
        self.vtk_files.push(path);
        Ok(())
    }

    fn checkpoint<const D: usize, S: Stepper<D> + ?Sized>(
        &self,
        stepper: &S,
    ) -> Result<(), RunError> {
        write_atomic(&self.checkpoint_path, &stepper.checkpoint())
            .map_err(io(&self.checkpoint_path))
    }
}

/// Drive `stepper` by `plan`, writing into `out_dir`.
///
/// A fresh run writes the initial row and frame. A `resumed` run continues the series
/// of the run it resumes when `out_dir` holds one: the CSV rows after the checkpoint's
/// step are dropped ([`CsvSeries::resume`]; its header must be this run's), the `.pvd`
/// keeps the frames it lists up to the checkpoint's time, and the next frames are
/// numbered after the last kept one at the times of this plan after the checkpoint's
/// (so a changed `t_end` or `vtk_frames` lists true times and overwrites no listed
/// frame); into a directory without a series it starts a new one from the
/// checkpoint's time (a first row and frame of the restored state). `columns` add
/// their columns to every row; `progress` is called after every step. When `stop`
/// is set (a signal handler's flag), the step under way finishes, the checkpoint is
/// written and the run ends with [`RunError::Interrupted`]; the rows and frames
/// written are those the uninterrupted run writes up to that step, so resuming from
/// the checkpoint gives the same series.
pub fn schedule<const D: usize, S: Stepper<D> + ?Sized>(
    stepper: &mut S,
    plan: &Schedule,
    out_dir: &Path,
    resumed: bool,
    mut progress: impl FnMut(&Progress),
    columns: &mut [&mut dyn Columns<D>],
    stop: Option<&AtomicBool>,
) -> Result<RunSummary, RunError> {
    let (t_end, max_steps, output) = (plan.t_end, plan.max_steps, &plan.output);
    // Only the writing process touches the files (every process of a serial run);
    // each decision that depends on them is the writer's, on every process.
    let writer = stepper.writes_output();
    let csv_path = out_dir.join(CSV_NAME);
    let checkpoint_path = out_dir.join(CHECKPOINT_NAME);
    let mut header = stepper.columns();
    let mut described = stepper.column_info();
    let info = stepper.model().info();
    for c in columns.iter() {
        header.extend(c.names(info));
        described.extend(c.column_info(info));
    }
    let (t_start, step_start) = (stepper.time(), stepper.step_count());
    // Continue the earlier series here, or start one.
    let continued = stepper.writer_value(u64::from(writer && resumed && csv_path.exists())) != 0;
    let frames = output.vtk_frames;
    let interval = if frames > 0 {
        t_end / frames as f64
    } else {
        f64::INFINITY
    };
    let opened = if writer {
        Outputs::open(
            out_dir, &header, &described, continued, step_start, t_start, plan,
        )
        .map(Some)
    } else {
        // Its frame pieces go there too (the same directory where the file system
        // is shared).
        std::fs::create_dir_all(out_dir)
            .map_err(io(out_dir))
            .map(|()| None)
    };
    let ok = stepper.all_agree(opened.is_ok());
    let mut out = agreed(ok, opened)?;
    let format = output.vtk_format;
    if !continued {
        let at = Due {
            row: true,
            frame: frames > 0,
            checkpoint: false,
        };
        write_due(stepper, &mut out, out_dir, format, columns, None, at)?;
    }
    // The plan's first frame time after the start (frame 0 is the start's own).
    let mut next_frame = if frames > 0 {
        (0..=frames)
            .find(|&k| k as f64 * interval > t_start)
            .unwrap_or(frames + 1)
    } else {
        1
    };
    let mut stats = RunStats::default();
    let (loop_clock, t0) = (Instant::now(), stepper.time());
    let mut interrupted = false;
    while stepper.time() < t_end && stepper.step_count() < max_steps {
        if stepper.writer_value(u64::from(stop.is_some_and(|s| s.load(Ordering::SeqCst)))) != 0 {
            interrupted = true;
            break;
        }
        let target = if next_frame <= frames {
            (next_frame as f64 * interval).min(t_end)
        } else {
            t_end
        };
        let report = stepper.step(target - stepper.time())?;
        stats.record(&report);
        let clock = Instant::now();
        if (target - stepper.time()).abs() <= 1e-12 * t_end {
            stepper.snap_clock(target);
        }
        let step = stepper.step_count();
        let at_frame = frames > 0 && next_frame <= frames && stepper.time() >= target;
        let every = output.csv_every;
        let at_row =
            at_frame || (every > 0 && step.is_multiple_of(every)) || stepper.time() >= t_end;
        let ck = output.checkpoint_every;
        let at = Due {
            row: at_row,
            frame: at_frame,
            checkpoint: ck > 0 && step.is_multiple_of(ck),
        };
        write_due(
            stepper,
            &mut out,
            out_dir,
            format,
            columns,
            Some(&report),
            at,
        )?;
        if at_frame {
            next_frame += 1;
        }
        stats.seconds.output += clock.elapsed().as_secs_f64();
        progress(&Progress {
            time: stepper.time(),
            t_end,
            step,
            dt: report.dt,
            cells: stepper.cell_count(),
            binding: report.binding,
        });
    }
    let clock = Instant::now();
    let at = Due {
        row: false,
        frame: false,
        checkpoint: true,
    };
    write_due(stepper, &mut out, out_dir, format, columns, None, at)?;
    stats.seconds.output += clock.elapsed().as_secs_f64();
    if interrupted {
        return Err(RunError::Interrupted {
            checkpoint: checkpoint_path,
            time: stepper.time(),
            step: stepper.step_count(),
        });
    }
    stats.simulated = stepper.time() - t0;
    stats.wall = loop_clock.elapsed().as_secs_f64();
    Ok(RunSummary {
        time: stepper.time(),
        steps: stepper.step_count(),
        vtk_files: out.map_or_else(Vec::new, |o| o.vtk_files),
        csv: csv_path,
        checkpoint: checkpoint_path,
        stats,
    })
}

/// What a step writes.
#[derive(Clone, Copy)]
struct Due {
    row: bool,
    frame: bool,
    checkpoint: bool,
}

/// The row, frame and checkpoint `at` says are due, on every process (the outputs
/// prepared first when they read the whole state), the success agreed by all.
fn write_due<const D: usize, S: Stepper<D> + ?Sized>(
    stepper: &mut S,
    out: &mut Option<Outputs<'_>>,
    dir: &Path,
    format: vtk::VtuEncoding,
    columns: &mut [&mut dyn Columns<D>],
    last: Option<&StepReport>,
    at: Due,
) -> Result<(), RunError> {
    if !(at.row || at.frame || at.checkpoint) {
        return Ok(());
    }
    let frame_of_blocks = at.frame && stepper.frame_piece().is_none();
    if at.row || at.checkpoint || frame_of_blocks {
        stepper.prepare_output(at.checkpoint || frame_of_blocks || (at.row && !columns.is_empty()));
    }
    let stepper = &*stepper;
    let mut written = || -> Result<(), RunError> {
        if let (true, Some(o)) = (at.row, out.as_mut()) {
            o.row(stepper, columns, last)?;
        }
        if at.frame {
            write_frame(stepper, out.as_mut(), dir, format)?;
        }
        if let (true, Some(o)) = (at.checkpoint, out.as_ref()) {
            o.checkpoint(stepper)?;
        }
        Ok(())
    };
    let written = written();
    agreed(stepper.all_agree(written.is_ok()), written)
}

/// A process's `result`, with `ok` whether every process succeeded: its own error,
/// or an error saying another process failed, so that every process of a split run
/// stops together.
fn agreed<T>(ok: bool, result: Result<T, RunError>) -> Result<T, RunError> {
    match (result, ok) {
        (Err(e), _) => Err(e),
        (Ok(v), true) => Ok(v),
        (Ok(_), false) => Err(RunError::Io(
            "another rank could not write its part of the run's output (its error is on its \
             stderr)"
                .into(),
        )),
    }
}
