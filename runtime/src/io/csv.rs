//! CSV time series of the run's totals: `time,step,dt,free_energy`, then
//! `total_<species>` for each conserved field, then `cells_level_<l>` for each level
//! up to the deepest allowed; a coupled run adds the flow's `kinetic_energy`
//! `Σ ½ ρ |u|² V` (per radian in axisymmetric geometry), `max_velocity` `max_f |u_f|`,
//! `divergence` `‖V ⊙ D u‖₂` of the projected velocity, and the last step's
//! `viscous_iterations` and `pressure_iterations`. Each row is written whole and
//! flushed.

use crate::model::{FieldKind, ModelInfo};
use crate::solver::Totals;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// An open time series.
pub struct CsvSeries {
    file: File,
    species: usize,
    levels: usize,
    flow: bool,
}

/// The flow's columns of one row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowTotals {
    /// `Σ ½ ρ |u|² V` over the cells, `u` the cell-centred velocity.
    pub kinetic_energy: f64,
    /// `max_f |u_f|` over the velocity unknowns.
    pub max_velocity: f64,
    /// `‖V ⊙ D u‖₂` of the velocity (projected by the last step or regrid).
    pub divergence: f64,
    /// Iterations of the last viscous solve.
    pub viscous_iterations: usize,
    /// Iterations of the last pressure solve.
    pub pressure_iterations: usize,
}

/// The flow's column names, in order.
pub const FLOW_COLUMNS: [&str; 5] = [
    "kinetic_energy",
    "max_velocity",
    "divergence",
    "viscous_iterations",
    "pressure_iterations",
];

/// The header line (without newline); `flow` adds [`FLOW_COLUMNS`].
pub fn header_with(info: &ModelInfo, max_level: u8, flow: bool) -> String {
    let mut h = header(info, max_level);
    if flow {
        for c in FLOW_COLUMNS {
            h.push(',');
            h.push_str(c);
        }
    }
    h
}

/// The header line of a run without flow (without newline).
pub fn header(info: &ModelInfo, max_level: u8) -> String {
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
    cols.join(",")
}

/// One row (without newline); floats in shortest round-trip form.
pub fn row(t: &Totals, levels: usize) -> String {
    let mut cols = vec![
        format!("{:e}", t.time),
        t.step.to_string(),
        format!("{:e}", t.dt),
        format!("{:e}", t.free_energy),
    ];
    cols.extend(t.species.iter().map(|(_, v)| format!("{v:e}")));
    cols.extend((0..levels).map(|l| t.cells_per_level.get(l).copied().unwrap_or(0).to_string()));
    cols.join(",")
}

/// A row with the flow's columns (without newline).
pub fn row_with(t: &Totals, levels: usize, flow: &FlowTotals) -> String {
    format!(
        "{},{:e},{:e},{:e},{},{}",
        row(t, levels),
        flow.kinetic_energy,
        flow.max_velocity,
        flow.divergence,
        flow.viscous_iterations,
        flow.pressure_iterations
    )
}

impl CsvSeries {
    /// Create (truncate) `path` and write the header; `max_level` fixes the columns.
    pub fn create(path: &Path, info: &ModelInfo, max_level: u8) -> std::io::Result<Self> {
        Self::create_with(path, info, max_level, false)
    }

    /// Create (truncate) `path` and write the header, with the flow's columns if
    /// `flow`.
    pub fn create_with(
        path: &Path,
        info: &ModelInfo,
        max_level: u8,
        flow: bool,
    ) -> std::io::Result<Self> {
        let mut file = File::create(path)?;
        writeln!(file, "{}", header_with(info, max_level, flow))?;
        file.flush()?;
        Ok(Self::from_file(file, info, max_level, flow))
    }

    /// Open an existing series for appending (restart), checking its header.
    pub fn append(path: &Path, info: &ModelInfo, max_level: u8) -> std::io::Result<Self> {
        Self::append_with(path, info, max_level, false)
    }

    /// Open an existing series for appending (restart), checking its header, with
    /// the flow's columns if `flow`.
    pub fn append_with(
        path: &Path,
        info: &ModelInfo,
        max_level: u8,
        flow: bool,
    ) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let want = header_with(info, max_level, flow);
        if text.lines().next() != Some(want.as_str()) {
            return Err(std::io::Error::other(format!(
                "{}: header does not match `{want}`",
                path.display()
            )));
        }
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(Self::from_file(file, info, max_level, flow))
    }

    fn from_file(file: File, info: &ModelInfo, max_level: u8, flow: bool) -> Self {
        CsvSeries {
            file,
            species: info
                .fields
                .iter()
                .filter(|f| f.kind == FieldKind::Species)
                .count(),
            levels: max_level as usize + 1,
            flow,
        }
    }

    /// Append one row (of a series without flow columns).
    pub fn write(&mut self, t: &Totals) -> std::io::Result<()> {
        debug_assert_eq!(t.species.len(), self.species);
        debug_assert!(!self.flow, "a flow series needs its flow columns");
        let mut line = row(t, self.levels);
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.flush()
    }

    /// Append one row with the flow's columns (of a series created with them).
    pub fn write_with(&mut self, t: &Totals, flow: &FlowTotals) -> std::io::Result<()> {
        debug_assert_eq!(t.species.len(), self.species);
        debug_assert!(self.flow, "a series without flow columns");
        let mut line = row_with(t, self.levels, flow);
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.flush()
    }
}
