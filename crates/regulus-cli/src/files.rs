//! Writing output files atomically, so an interrupted or failed run never leaves a
//! half-written file in place of a good one.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A sibling temporary path with the same extension (plotters picks the format from it).
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Moves a finished temporary file into place.
pub fn commit(temp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(temp, path).with_context(|| format!("could not move the output into {}", path.display()))
}

/// Writes `contents` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let temp = temp_path(path);
    std::fs::write(&temp, contents).with_context(|| {
        format!("could not write {} (does the directory exist and is it writable?)", path.display())
    })?;
    commit(&temp, path)
}
