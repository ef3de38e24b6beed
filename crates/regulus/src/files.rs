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
/// removed and `path` is untouched. `path` is a [`destination`] and `temp` its sibling.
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

/// Where a write to `path` must go: `path` itself when it is a regular file or nothing yet;
/// the final target when it is a symbolic link (so that the link stays and its target is
/// replaced). Anything else (a directory, a FIFO, a device, a socket) is refused: a file
/// written whole and renamed into place would replace it, or a reader on it would hang.
pub fn destination(path: &Path) -> io::Result<PathBuf> {
    let mut path = path.to_path_buf();
    // Follows a chain of links, as the operating system would, up to its own limit of 40.
    for _ in 0..40 {
        let meta = match std::fs::symlink_metadata(&path) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(path),
            other => other?,
        };
        let kind = meta.file_type();
        if kind.is_file() {
            return Ok(path);
        }
        if !kind.is_symlink() {
            let what =
                if kind.is_dir() { "a directory" } else { "not a regular file (a FIFO, device or socket)" };
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} is {what}: regulus writes a file whole and moves it into place, so give the \
                     path of a file (or `-` for standard output where the option allows it)",
                    path.display()
                ),
            ));
        }
        let target = std::fs::read_link(&path)?;
        path = match path.parent() {
            Some(dir) if target.is_relative() => dir.join(target),
            _ => target,
        };
    }
    Err(io::Error::new(io::ErrorKind::InvalidInput, "too many levels of symbolic links"))
}

/// Writes `contents` to `path` atomically (see the module docs), through a symbolic link to
/// its target, and never over anything but a regular file ([`destination`]).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let path = &destination(path)?;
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

/// The lock file a directory's holder keeps open.
pub const LOCK_FILE: &str = ".lock";

/// An exclusive advisory lock on a directory, held until dropped: `DIR/.lock`, locked with
/// the operating system's file lock (released even when the holder is killed) and holding the
/// holder's process id for the message another process gets.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
}

/// Why a directory could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it.
    #[error(
        "{} is in use by {}; wait for it to finish or stop it, then try again",
        dir.display(),
        holder.map_or("another process".to_string(), |pid| format!("process {pid}"))
    )]
    Held {
        /// The directory.
        dir: PathBuf,
        /// The holder's process id, as it wrote it.
        holder: Option<u32>,
    },
    /// The lock file could not be opened or written.
    #[error("locking {}: {source}", dir.display())]
    Io {
        /// The directory.
        dir: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
}

impl DirLock {
    /// Locks `dir` (which must exist) for this process, or says who holds it.
    pub fn acquire(dir: &Path) -> Result<Self, LockError> {
        let io = |source| LockError::Io { dir: dir.to_path_buf(), source };
        let path = dir.join(LOCK_FILE);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).ok().and_then(|t| t.trim().parse().ok());
                return Err(LockError::Held { dir: dir.to_path_buf(), holder });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        write!(file, "{}", std::process::id()).map_err(io)?;
        Ok(Self { _file: file })
    }
}

/// Removes the temporary siblings ([`temp_sibling`]) that interrupted writes left in `dir`.
/// Call it only while holding the directory's [`DirLock`], so no live write is removed.
pub fn remove_stale_temps(dir: &Path) -> io::Result<usize> {
    let mut removed = 0;
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if is_temp_sibling(name) && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Whether `name` has the shape `.{name}.{pid}.tmp{.ext}` that [`temp_sibling`] gives.
fn is_temp_sibling(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else { return false };
    let Some(at) = rest.rfind(".tmp") else { return false };
    let (stem, after) = (&rest[..at], &rest[at + 4..]);
    let ext_ok = after.is_empty() || after.starts_with('.');
    let pid_ok = stem.rsplit_once('.').is_some_and(|(base, pid)| {
        !base.is_empty() && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
    });
    ext_ok && pid_ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_temp_siblings_are_taken_for_leftovers() {
        let p = Path::new("/x/checkpoint.bin");
        let temp = temp_sibling(p);
        assert!(is_temp_sibling(temp.file_name().unwrap().to_str().unwrap()));
        assert!(is_temp_sibling(".plot.png.123.tmp.png"));
        for name in ["checkpoint.bin", ".lock", ".a.tmp", ".a.12x.tmp", "a.12.tmp", "..12.tmp", ".a.1.tmpx"] {
            assert!(!is_temp_sibling(name), "{name}");
        }
    }
}
