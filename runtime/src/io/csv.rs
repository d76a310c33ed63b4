//! CSV time series: a header of column names, then one row of [`Value`]s per call,
//! each row written whole and flushed. The columns of a run are the phase
//! simulation's totals ([`totals_columns`]: `time,step,dt,free_energy`, then
//! `total_<species>` for each conserved field, then `cells_level_<l>` for each level
//! up to the deepest allowed), then whatever the driver's column providers add (a
//! coupled run: [`FLOW_COLUMNS`], the flow's `kinetic_energy` `Σ ½ ρ |u|² V` (per
//! radian in axisymmetric geometry), `max_velocity` `max_f |u_f|`, `divergence`
//! `‖V ⊙ D u‖₂` of the projected velocity, and the last step's `viscous_iterations`
//! and `pressure_iterations`).
//!
//! Every column is described with its unit in a companion JSON file
//! ([`write_descriptions`], `series.json` beside `series.csv`):
//! `{"columns": [{"name", "unit", "description"}, …]}` in column order, units in SI
//! words (`s`, `m`, `m/s`, `degree`, `1` for counts and fractions), the model's own
//! units written `[f]` (its energy density) and `[name]` (a field's).
//!
//! A resumed run continues the series of the run it resumes ([`CsvSeries::resume`]):
//! the rows after the checkpoint's step (written by the earlier run after its last
//! checkpoint, or torn by a crash) are dropped by an atomic rewrite before appending,
//! so no row is duplicated and time never runs backwards.

use super::write_atomic;
use crate::mesh::Geometry;
use crate::model::{FieldKind, ModelInfo};
use crate::solver::Totals;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// One entry of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A real number, written in shortest round-trip exponent form (`{:e}`).
    Real(f64),
    /// A count (steps, cells, iterations), written as an integer.
    Count(u64),
    /// No value (a diagnostic undefined at this row): an empty cell, never a made-up
    /// number.
    Empty,
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(v) => write!(f, "{v:e}"),
            Value::Count(n) => write!(f, "{n}"),
            Value::Empty => Ok(()),
        }
    }
}

/// An open time series.
pub struct CsvSeries {
    file: File,
    columns: usize,
}

/// The flow's column names, in order.
pub const FLOW_COLUMNS: [&str; 5] = [
    "kinetic_energy",
    "max_velocity",
    "divergence",
    "viscous_iterations",
    "pressure_iterations",
];

/// A column's name, unit and meaning.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ColumnInfo {
    /// The CSV header's name.
    pub name: String,
    /// Its unit (`1`: a count or a dimensionless number).
    pub unit: String,
    /// What it is.
    pub description: String,
}

impl ColumnInfo {
    /// A column description.
    pub fn new(
        name: impl Into<String>,
        unit: impl Into<String>,
        description: impl Into<String>,
    ) -> Self {
        ColumnInfo {
            name: name.into(),
            unit: unit.into(),
            description: description.into(),
        }
    }
}

/// What a volume integral of the solver is in `geometry`: per radian in
/// axisymmetric geometry (`∫ · r dr dz`).
fn per_radian(geometry: Geometry) -> (&'static str, &'static str) {
    match geometry {
        Geometry::Cartesian => ("", ""),
        Geometry::Axisymmetric => ("/rad", " per radian of the body of revolution"),
    }
}

/// The descriptions of [`totals_columns`] in `geometry`.
pub fn totals_descriptions(info: &ModelInfo, max_level: u8, geometry: Geometry) -> Vec<ColumnInfo> {
    let (rad, per) = per_radian(geometry);
    let mut cols = vec![
        ColumnInfo::new("time", "s", "simulated time"),
        ColumnInfo::new("step", "1", "steps taken since t = 0"),
        ColumnInfo::new("dt", "s", "the last step's Δt (0 before the first step)"),
        ColumnInfo::new(
            "free_energy",
            format!("[f] m³{rad}"),
            format!(
                "total free energy ∫ f dV{per}, [f] the model's energy-density unit (J/m³ \
                 for the reference model, so J)"
            ),
        ),
    ];
    cols.extend(
        info.fields
            .iter()
            .filter(|f| f.kind == FieldKind::Species)
            .map(|f| {
                ColumnInfo::new(
                    format!("total_{}", f.name),
                    format!("[{}] m³{rad}", f.name),
                    format!(
                        "∫ {} dV{per}, conserved by the fluxes and the regrids",
                        f.name
                    ),
                )
            }),
    );
    cols.extend((0..=max_level).map(|l| {
        ColumnInfo::new(
            format!("cells_level_{l}"),
            "1",
            format!("leaf cells at level {l}"),
        )
    }));
    cols
}

/// The descriptions of [`FLOW_COLUMNS`] in `geometry`.
pub fn flow_descriptions(geometry: Geometry) -> Vec<ColumnInfo> {
    let (rad, per) = per_radian(geometry);
    vec![
        ColumnInfo::new(
            "kinetic_energy",
            format!("J{rad}"),
            format!("Σ ½ ρ |u|² V over the velocity unknowns{per}"),
        ),
        ColumnInfo::new(
            "max_velocity",
            "m/s",
            "max over faces of the face-normal |u_f|",
        ),
        ColumnInfo::new(
            "divergence",
            format!("m³/s{rad}"),
            format!("‖V ⊙ D u‖₂ of the projected velocity, V the cell volumes{per}"),
        ),
        ColumnInfo::new(
            "viscous_iterations",
            "1",
            "Krylov iterations of the last step's viscous solve",
        ),
        ColumnInfo::new(
            "pressure_iterations",
            "1",
            "Krylov iterations of the last step's pressure solve",
        ),
    ]
}

/// Write the column descriptions of a series as `{"columns": [...]}` to `path`
/// atomically.
pub fn write_descriptions(path: &Path, columns: &[ColumnInfo]) -> std::io::Result<()> {
    #[derive(serde::Serialize)]
    struct Series<'a> {
        columns: &'a [ColumnInfo],
    }
    let mut text =
        serde_json::to_string_pretty(&Series { columns }).map_err(std::io::Error::other)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// The totals' column names of a model whose mesh refines up to `max_level`.
pub fn totals_columns(info: &ModelInfo, max_level: u8) -> Vec<String> {
    let mut cols = vec![
        "time".to_string(),
        "step".into(),
        "dt".into(),
        "free_energy".into(),
    ];
    cols.extend(
        info.fields
            .iter()
            .filter(|f| f.kind == FieldKind::Species)
            .map(|f| format!("total_{}", f.name)),
    );
    cols.extend((0..=max_level).map(|l| format!("cells_level_{l}")));
    cols
}

/// The totals' values in [`totals_columns`] order, `levels` cell counts.
pub fn totals_values(t: &Totals, levels: usize) -> Vec<Value> {
    let mut row = vec![
        Value::Real(t.time),
        Value::Count(t.step),
        Value::Real(t.dt),
        Value::Real(t.free_energy),
    ];
    row.extend(t.species.iter().map(|(_, v)| Value::Real(*v)));
    row.extend(
        (0..levels).map(|l| Value::Count(t.cells_per_level.get(l).copied().unwrap_or(0) as u64)),
    );
    row
}

/// Refuse a series whose header is not `columns` (the caller names the file).
fn check_header(text: &str, columns: &[String]) -> std::io::Result<()> {
    let want = columns.join(",");
    let got = text.lines().next().unwrap_or("");
    if got == want {
        return Ok(());
    }
    let have: Vec<&str> = got.split(',').collect();
    let missing: Vec<&str> = columns
        .iter()
        .map(String::as_str)
        .filter(|c| !have.contains(c))
        .collect();
    let extra: Vec<&str> = have
        .iter()
        .copied()
        .filter(|c| !columns.iter().any(|w| w == c))
        .collect();
    Err(std::io::Error::other(format!(
        "its columns are not this run's (this run adds [{}] and lacks [{}]; a changed \
         mesh.max_level changes the cells_level_<l> columns, a [flow] or [wetting] section \
         their own): resume into a fresh --out directory to start a new series",
        missing.join(", "),
        extra.join(", ")
    )))
}

impl CsvSeries {
    /// Create (truncate) `path` and write the header `columns`.
    pub fn create(path: &Path, columns: &[String]) -> std::io::Result<Self> {
        let mut file = File::create(path)?;
        writeln!(file, "{}", columns.join(","))?;
        file.flush()?;
        Ok(CsvSeries {
            file,
            columns: columns.len(),
        })
    }

    /// Open an existing series for appending (restart), checking that its header is
    /// `columns`.
    pub fn append(path: &Path, columns: &[String]) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        check_header(&text, columns)?;
        Self::open_append(path, columns)
    }

    /// Continue the series at `path` from a checkpoint of step `step`: check that its
    /// header is `columns`, keep the rows whose `step` column is at most `step` (the
    /// rows an earlier run wrote up to its checkpoint) and drop the rest — later rows
    /// and a torn last line — by an atomic rewrite, then open it for appending.
    pub fn resume(path: &Path, columns: &[String], step: u64) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        check_header(&text, columns)?;
        let at = columns
            .iter()
            .position(|c| c == "step")
            .ok_or_else(|| std::io::Error::other("the series has no `step` column"))?;
        let mut kept = String::with_capacity(text.len());
        let mut lines = text.split_inclusive('\n');
        if let Some(header) = lines.next() {
            kept.push_str(header);
        }
        let mut dropped = false;
        for line in lines {
            let fields: Vec<&str> = line.trim_end_matches('\n').split(',').collect();
            let whole = line.ends_with('\n') && fields.len() == columns.len();
            match fields.get(at).map(|s| s.parse::<u64>()) {
                Some(Ok(s)) if whole && s <= step && !dropped => kept.push_str(line),
                // A row after the checkpoint, or torn: everything from here on goes.
                Some(_) | None => dropped = true,
            }
        }
        if dropped {
            write_atomic(path, kept.as_bytes())?;
        }
        Self::open_append(path, columns)
    }

    fn open_append(path: &Path, columns: &[String]) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(CsvSeries {
            file,
            columns: columns.len(),
        })
    }

    /// Append one row; it must have one value per column.
    pub fn write(&mut self, row: &[Value]) -> std::io::Result<()> {
        if row.len() != self.columns {
            return Err(std::io::Error::other(format!(
                "a row of {} values for {} columns",
                row.len(),
                self.columns
            )));
        }
        let mut line = row
            .iter()
            .map(Value::to_string)
            .collect::<Vec<_>>()
            .join(",");
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.flush()
    }
}
