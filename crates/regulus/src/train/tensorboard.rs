//! TensorBoard event files, written by hand: TensorBoard reads TFRecords, each a little-endian
//! `u64` length, the masked CRC-32C of those 8 bytes, the data and the masked CRC-32C of the
//! data; the data is an `Event` protobuf, of which a scalar needs four fields (wall time, step,
//! and a `Summary` holding one `Value` with a tag and a `simple_value`). Writing those few
//! fields directly keeps a protobuf code generator out of the build.
//!
//! One file per directory, `events.out.tfevents.<unix time>.<host>`, as TensorFlow names them.
//! A resumed run keeps the file and drops its events after the step it continues from, so
//! that TensorBoard never shows a step twice.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

const PREFIX: &str = "events.out.tfevents.";

/// An event file being written.
pub struct EventWriter {
    file: BufWriter<File>,
    path: PathBuf,
}

impl EventWriter {
    /// Opens the event file of `dir` (created with its parents where missing), keeping the
    /// events up to `resume_step` (0: a new run, whose file starts afresh).
    pub fn open(dir: &Path, resume_step: u64) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let existing = event_file(dir)?;
        let path = match (&existing, resume_step) {
            (Some(path), step) if step > 0 => {
                let kept = records_up_to(&std::fs::read(path)?, step);
                crate::files::write_atomic(path, &kept)?;
                path.clone()
            }
            _ => {
                if let Some(old) = existing {
                    // A new run in this directory: an earlier run's events would mix with it.
                    std::fs::remove_file(old)?;
                }
                let path = dir.join(file_name());
                let mut first = Vec::new();
                first.extend(record(&event(0, |e| string_field(e, 3, "brain.Event:2"))));
                crate::files::write_atomic(&path, &first)?;
                path
            }
        };
        let file = OpenOptions::new().append(true).open(&path)?;
        Ok(Self { file: BufWriter::new(file), path })
    }

    /// Appends the scalar `value` of `tag` at `step` (NaN and infinities are written as they
    /// are; TensorBoard shows them as gaps).
    pub fn scalar(&mut self, tag: &str, step: u64, value: f64) -> io::Result<()> {
        let data = event(step, |e| {
            let mut v = Vec::new();
            string_field(&mut v, 1, tag);
            v.push(0x15); // field 2, fixed32: simple_value
            v.extend((value as f32).to_le_bytes());
            let mut summary = Vec::new();
            bytes_field(&mut summary, 1, &v);
            bytes_field(e, 5, &summary);
        });
        self.file.write_all(&record(&data))
    }

    /// Writes what is buffered.
    pub fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The event file of `dir`, if there is one.
fn event_file(dir: &Path) -> io::Result<Option<PathBuf>> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(PREFIX))
        .map(|e| e.path())
        .collect();
    found.sort();
    Ok(found.into_iter().next())
}

fn file_name() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let mut host = String::new();
    if let Ok(mut f) = File::open("/proc/sys/kernel/hostname") {
        let _ = f.read_to_string(&mut host);
    }
    let host: String =
        host.trim().chars().filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '.').collect();
    format!("{PREFIX}{secs}.{}", if host.is_empty() { "localhost" } else { &host })
}

/// The leading records of `bytes` whose step is at most `step` (the file-version record, at
/// step 0, always); reading stops at the first later, damaged or cut record.
fn records_up_to(bytes: &[u8], step: u64) -> Vec<u8> {
    let mut at = 0;
    while let Some((data, next)) = read_record(bytes, at) {
        if event_step(data).is_none_or(|s| s > step) {
            break;
        }
        at = next;
    }
    bytes[..at].to_vec()
}

/// The data of the record at `at` and where the next begins, if the record is whole and its
/// checksums hold.
fn read_record(bytes: &[u8], at: usize) -> Option<(&[u8], usize)> {
    let header = bytes.get(at..at + 12)?;
    let len = u64::from_le_bytes(header[..8].try_into().ok()?) as usize;
    if masked_crc(&header[..8]) != u32::from_le_bytes(header[8..12].try_into().ok()?) {
        return None;
    }
    let data = bytes.get(at + 12..at + 12 + len)?;
    let crc = bytes.get(at + 12 + len..at + 16 + len)?;
    (masked_crc(data) == u32::from_le_bytes(crc.try_into().ok()?)).then_some((data, at + 16 + len))
}

/// The `step` field (2) of an encoded `Event` (0 when absent, as protobuf defaults it).
fn event_step(data: &[u8]) -> Option<u64> {
    let mut at = 0;
    while at < data.len() {
        let (key, n) = varint(&data[at..])?;
        at += n;
        match (key >> 3, key & 7) {
            (2, 0) => return varint(&data[at..]).map(|(v, _)| v),
            (_, 0) => at += varint(&data[at..])?.1,
            (_, 1) => at += 8,
            (_, 2) => {
                let (len, n) = varint(&data[at..])?;
                at += n + len as usize;
            }
            (_, 5) => at += 4,
            _ => return None,
        }
    }
    Some(0)
}

fn varint(bytes: &[u8]) -> Option<(u64, usize)> {
    let mut value = 0u64;
    for (i, b) in bytes.iter().enumerate().take(10) {
        value |= u64::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            return Some((value, i + 1));
        }
    }
    None
}

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn bytes_field(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    put_varint(out, field << 3 | 2);
    put_varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

fn string_field(out: &mut Vec<u8>, field: u64, s: &str) {
    bytes_field(out, field, s.as_bytes());
}

/// An `Event` at `step` with the current wall time and the fields `body` adds.
fn event(step: u64, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let wall =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
    let mut e = vec![0x09]; // field 1, fixed64: wall_time
    e.extend(wall.to_le_bytes());
    if step > 0 {
        e.push(0x10); // field 2, varint: step
        put_varint(&mut e, step);
    }
    body(&mut e);
    e
}

fn record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(data.len() + 16);
    out.extend(len);
    out.extend(masked_crc(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend(masked_crc(data).to_le_bytes());
    out
}

/// TFRecord's masked CRC-32C (Castagnoli), so that a CRC stored in the data does not confuse
/// a reader that checks the data's own CRC.
fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_file_keeps_the_events_up_to_its_step() {
        let dir = std::env::temp_dir().join(format!("regulus-tb-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut w = EventWriter::open(&dir, 0).unwrap();
        for step in [10, 20, 30, 40] {
            w.scalar("a/b", step, step as f64).unwrap();
        }
        w.flush().unwrap();
        let path = w.path().to_path_buf();
        drop(w);
        let mut w = EventWriter::open(&dir, 20).unwrap();
        assert_eq!(w.path(), path, "the file is kept");
        w.scalar("a/b", 30, -1.0).unwrap();
        w.flush().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut steps = Vec::new();
        let mut at = 0;
        while let Some((data, next)) = read_record(&bytes, at) {
            steps.push(event_step(data).unwrap());
            at = next;
        }
        assert_eq!(at, bytes.len(), "every record reads back whole");
        assert_eq!(steps, vec![0, 10, 20, 30]);
        // A new run in the directory starts the file afresh.
        drop(w);
        let w = EventWriter::open(&dir, 0).unwrap();
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        drop(w);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
