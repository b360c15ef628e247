//! What can be wrong with a file a user names: it cannot be read ([`ReadError`]), or its bytes
//! are not a good Grist binary file ([`FileProblem`]). Each says which, for a caller to match
//! on, and prints the sentence a user reads.

/// A file that could not be read ([`crate::read::read_bounded`]); every case names the file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The operating system refused (missing, no permission, an I/O error).
    #[error("cannot read `{path}`: {message}")]
    Cannot {
        /// The file.
        path: String,
        /// The system's reason.
        message: String,
    },
    /// A folder, a device, a FIFO or a socket: only regular files are read.
    #[error("`{path}` is {kind}")]
    NotAFile {
        /// The path.
        path: String,
        /// What it is instead.
        kind: &'static str,
    },
    /// Larger than the limit before it is read.
    #[error("`{path}` is {bytes} bytes, larger than the {limit} bytes read")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size, bytes.
        bytes: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// It grew past the limit while it was read.
    #[error("`{path}` grew past {limit} bytes while it was read")]
    Grew {
        /// The file.
        path: String,
        /// The limit, bytes.
        limit: u64,
    },
    /// Not UTF-8, where text was expected.
    #[error("cannot read `{path}`: not UTF-8 text (byte {byte})")]
    NotText {
        /// The file.
        path: String,
        /// The offset of the first byte that is not UTF-8.
        byte: usize,
    },
}

/// What is wrong with the bytes of a Grist binary file (a state or a restart file): its
/// envelope ([`crate::state::open_envelope`]) or its payload.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FileProblem {
    /// Another magic: not a Grist file of the kind expected.
    #[error("not a Grist {what} file (bad magic)")]
    NotGrist {
        /// The kind expected (`state`, `restart`).
        what: &'static str,
    },
    /// A layout version this build does not read.
    #[error("of layout version {found}; this build reads {}", versions(*oldest, *newest))]
    Version {
        /// The file's version.
        found: u32,
        /// The oldest version read.
        oldest: u32,
        /// The newest version read (the one written).
        newest: u32,
    },
    /// The header's payload length does not match the file.
    #[error(
        "truncated or padded: the header announces {announced} payload bytes, the file has {found}"
    )]
    Length {
        /// The length the header gives, bytes.
        announced: u64,
        /// The payload bytes the file holds.
        found: u64,
    },
    /// The payload's checksum does not match.
    #[error("corrupt (checksum mismatch)")]
    Checksum,
    /// The payload ends before its last field.
    #[error("truncated")]
    Truncated,
    /// A field of the payload is impossible; the text says which.
    #[error("corrupt ({0})")]
    Corrupt(String),
}

fn versions(oldest: u32, newest: u32) -> String {
    if oldest == newest {
        format!("version {newest}")
    } else {
        format!("versions {oldest} to {newest}")
    }
}

impl FileProblem {
    /// A payload field that is impossible: `what` says which.
    pub fn corrupt(what: impl Into<String>) -> Self {
        Self::Corrupt(what.into())
    }
}
