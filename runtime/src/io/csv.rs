//! CSV time series of the run's totals: `time,step,dt,free_energy`, then
//! `total_<species>` for each conserved field, then `cells_level_<l>` for each level
//! up to the deepest allowed. Each row is written whole and flushed.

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
}

/// The header line (without newline).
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

impl CsvSeries {
    /// Create (truncate) `path` and write the header; `max_level` fixes the columns.
    pub fn create(path: &Path, info: &ModelInfo, max_level: u8) -> std::io::Result<Self> {
        let mut file = File::create(path)?;
        writeln!(file, "{}", header(info, max_level))?;
        file.flush()?;
        Ok(Self::from_file(file, info, max_level))
    }

    /// Open an existing series for appending (restart), checking its header.
    pub fn append(path: &Path, info: &ModelInfo, max_level: u8) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let want = header(info, max_level);
        if text.lines().next() != Some(want.as_str()) {
            return Err(std::io::Error::other(format!(
                "{}: header does not match `{want}`",
                path.display()
            )));
        }
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(Self::from_file(file, info, max_level))
    }

    fn from_file(file: File, info: &ModelInfo, max_level: u8) -> Self {
        CsvSeries {
            file,
            species: info
                .fields
                .iter()
                .filter(|f| f.kind == FieldKind::Species)
                .count(),
            levels: max_level as usize + 1,
        }
    }

    /// Append one row.
    pub fn write(&mut self, t: &Totals) -> std::io::Result<()> {
        debug_assert_eq!(t.species.len(), self.species);
        let mut line = row(t, self.levels);
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.flush()
    }
}
