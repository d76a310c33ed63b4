//! Output: VTK unstructured grids of the leaf cells, CSV time series of the totals,
//! and binary checkpoints that restart bit for bit. Every file is written to a
//! temporary name in the same directory and renamed into place, so a reader never
//! sees a half-written file.

pub mod checkpoint;
pub mod csv;
pub mod vtk;

use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically: a sibling temporary file, flushed and synced,
/// then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other(format!("{} has no file name", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
