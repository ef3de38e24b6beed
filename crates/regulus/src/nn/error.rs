//! The one error type of the network engine: what can go wrong building a network from a
//! spec or reading one from a file. Shape mistakes in the hot path (a buffer of the wrong
//! length) are programming errors and panic instead.

use std::path::PathBuf;

/// Everything that can go wrong building, saving or loading a network.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// The file does not start with the network file's magic bytes.
    #[error("not a regulus network file: it starts with {} instead of \"RGLS-NN\\0\"", found.escape_ascii())]
    NotNetworkFile {
        /// The first 8 bytes found.
        found: [u8; 8],
    },

    /// The file was written in a format version this build cannot read.
    #[error("unsupported network file format version {found}: this build reads versions 1 to {supported}; re-save the network with a build that reads it, or upgrade regulus")]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
        /// The newest version this build reads (it reads every version from 1 up).
        supported: u32,
    },

    /// The file ends before the network does.
    #[error("truncated network file: expected {expected} bytes, found {found}")]
    Truncated {
        /// The file's full length once the header has given the sizes (before that, the
        /// length up to the end of the field being read).
        expected: u64,
        /// The bytes the file actually has.
        found: u64,
    },

    /// A count does not match what the spec needs.
    #[error("{what} size mismatch: the network needs {expected} values, got {found}")]
    SizeMismatch {
        /// What was counted (`"parameters"`, `"Adam state"`).
        what: &'static str,
        /// What the spec needs.
        expected: u64,
        /// What was given.
        found: u64,
    },

    /// The spec has a zero width or is too large.
    #[error("invalid network spec: {0}")]
    InvalidSpec(String),

    /// A header field has an impossible value.
    #[error("corrupted network file: {0}")]
    Corrupt(String),

    /// The checksum at the end of the file does not match its contents.
    #[error("corrupted network file: checksum mismatch (stored {stored:#018x}, computed {computed:#018x}); the file was damaged after it was written")]
    Checksum {
        /// The checksum stored in the file.
        stored: u64,
        /// The checksum of the bytes read.
        computed: u64,
    },

    /// Reading or writing failed.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),

    /// An error about a named file.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong with it.
        source: Box<NnError>,
    },
}

impl NnError {
    /// The error itself, without the file it is about.
    pub fn root(&self) -> &NnError {
        match self {
            NnError::File { source, .. } => source.root(),
            e => e,
        }
    }
}
