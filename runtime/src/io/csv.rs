//! CSV time series: a header of column names, then one row of [`Value`]s per call,
//! each row written whole and flushed. The columns of a run are the phase
//! simulation's totals ([`totals_columns`]: `time,step,dt,free_energy`, then
//! `total_<species>` for each conserved field, then `cells_level_<l>` for each level
//! up to the deepest allowed), then whatever the driver's column providers add (a
//! coupled run: [`FLOW_COLUMNS`], the flow's `kinetic_energy` `Σ ½ ρ |u|² V` (per
//! radian in axisymmetric geometry), `max_velocity` `max_f |u_f|`, `divergence`
//! `‖V ⊙ D u‖₂` of the projected velocity, and the last step's `viscous_iterations`
//! and `pressure_iterations`).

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
        let want = columns.join(",");
        if text.lines().next() != Some(want.as_str()) {
            return Err(std::io::Error::other(format!(
                "{}: header does not match `{want}`",
                path.display()
            )));
        }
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
