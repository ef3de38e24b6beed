//! Writing files so that nothing already written is lost: a file is written whole to a
//! temporary sibling, synced, renamed over its destination, and the directory is synced, so
//! a crash or a full disk leaves either the old file or the new one, never half of one.
//!
//! Every file regulus writes in one piece (checkpoints, configs, networks, reports, tables,
//! trajectories, plots) goes through here; the metric logs, which grow by appending, do not.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The temporary sibling a write to `path` goes through: hidden, named after the process,
/// and with `path`'s extension (plotting libraries pick the format from it).
pub fn temp_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Moves a finished temporary file into place: syncs it, renames it over `path` and syncs
/// the directory so the rename itself survives a crash. On failure the temporary file is
/// removed and `path` is untouched.
pub fn commit(temp: &Path, path: &Path) -> io::Result<()> {
    let result = (|| {
        File::open(temp)?.sync_all()?;
        std::fs::rename(temp, path)?;
        sync_dir(path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(temp);
    }
    result
}

/// Writes `contents` to `path` atomically (see the module docs).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let temp = temp_sibling(path);
    let written = File::create(&temp).and_then(|mut f| f.write_all(contents));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&temp);
        return Err(e);
    }
    commit(&temp, path)
}

/// Syncs the directory that holds `path` (a no-op where directories cannot be opened).
fn sync_dir(path: &Path) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match File::open(dir) {
        Ok(d) => d.sync_all().or_else(|e| if cfg!(windows) { Ok(()) } else { Err(e) }),
        Err(_) if cfg!(windows) => Ok(()),
        Err(e) => Err(e),
    }
}
