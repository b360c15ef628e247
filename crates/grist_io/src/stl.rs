//! STL files (ASCII or binary, read with the `stl_io` crate) as triangles in metres, for mesh
//! walls. A bad file is refused with the triangle, the line (ASCII) or the byte offset
//! (binary) at fault.

use std::{io::Cursor, path::Path};

use glam::DVec3;

use crate::{problem::ReadError, read};

/// Bytes of memory a file's triangles take per byte of the file, at most (a binary triangle
/// is 50 bytes on disk; read, binned and with its normal it is about 200 in memory, plus the
/// file itself while it is parsed).
const EXPANSION: u64 = 5;

/// Size of a binary STL's header (80 bytes of free text, then the triangle count), bytes.
const HEADER: usize = 84;

/// Size of one binary triangle record (normal, three vertices, attribute), bytes.
const RECORD: usize = 50;

/// Why an STL file was refused; every case names the file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StlError {
    /// It could not be read (missing, not a file, larger than memory allows).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// It holds no triangle.
    #[error("`{path}` holds no triangles")]
    Empty {
        /// The file.
        path: String,
    },
    /// Neither ASCII (`solid ...`) nor long enough for a binary header.
    #[error(
        "`{path}` is not an STL: {bytes} bytes, short of a binary STL's 84-byte header, and not ASCII (`solid ...`)"
    )]
    Short {
        /// The file.
        path: String,
        /// Its size, bytes.
        bytes: u64,
    },
    /// A binary file shorter than its header's triangle count says.
    #[error(
        "`{path}` is a truncated binary STL: its header announces {announced} triangles ({expected} bytes), the file has {bytes} bytes; triangle {triangle} (from byte {offset}) is incomplete"
    )]
    Truncated {
        /// The file.
        path: String,
        /// The triangle count of the header.
        announced: u64,
        /// The size that count needs, bytes.
        expected: u64,
        /// The file's size, bytes.
        bytes: u64,
        /// The first incomplete triangle.
        triangle: u64,
        /// Its byte offset.
        offset: u64,
    },
    /// An ASCII file that does not parse.
    #[error("`{path}`: triangle {triangle} (line {line}): {message}")]
    Parse {
        /// The file.
        path: String,
        /// The triangle being read.
        triangle: usize,
        /// Its `facet` line (1-based).
        line: usize,
        /// What the reader found.
        message: String,
    },
}

/// The triangles of the STL file `path`, in the file's units (the caller scales them), in
/// the file's order. A binary file is told from an ASCII one by its size (84 + 50 per
/// triangle), since exporters often start a binary header with `solid` too.
pub fn read_stl(path: &Path) -> Result<Vec<[DVec3; 3]>, StlError> {
    let bytes = read::read_bounded(path, read::limit_for(EXPANSION, u64::MAX))?;
    parse_stl(bytes, &path.display().to_string())
}

/// The triangles of the STL file whose bytes are `bytes`; errors name the file `name`.
pub fn parse_stl(mut bytes: Vec<u8>, name: &str) -> Result<Vec<[DVec3; 3]>, StlError> {
    let shown = || name.to_owned();
    if bytes.is_empty() {
        return Err(StlError::Empty { path: shown() });
    }
    let size = bytes.len() as u64;
    let binary = match announced(&bytes) {
        Some(n) if size == HEADER as u64 + RECORD as u64 * n => true,
        _ if is_ascii_stl(&bytes) => false,
        Some(n) => return Err(truncated(shown(), n, size)),
        None => {
            return Err(StlError::Short {
                path: shown(),
                bytes: size,
            });
        }
    };
    if binary {
        // The header's text is free: keep `stl_io` from taking it for ASCII.
        bytes[..5].copy_from_slice(b"\0\0\0\0\0");
    }
    let text_lines = (!binary).then(|| facet_lines(&bytes));
    let mut cursor = Cursor::new(&bytes);
    let parse = |triangle: usize, e: std::io::Error| StlError::Parse {
        path: shown(),
        triangle,
        line: (text_lines.as_ref())
            .and_then(|l| l.get(triangle).copied())
            .unwrap_or(0),
        message: e.to_string(),
    };
    let reader = stl_io::create_stl_reader(&mut cursor).map_err(|e| parse(0, e))?;
    let mut triangles = Vec::new();
    for (k, t) in reader.enumerate() {
        let t = t.map_err(|e| parse(k, e))?;
        triangles.push(
            t.vertices
                .map(|v| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)),
        );
    }
    if triangles.is_empty() {
        return Err(StlError::Empty { path: shown() });
    }
    Ok(triangles)
}

/// Whether the file reads as ASCII STL: `solid` first, and text (no control bytes but
/// whitespace) in its first kilobyte, which a binary file's floats would not be.
fn is_ascii_stl(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(1024)];
    bytes.starts_with(b"solid")
        && head
            .iter()
            .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace() || b >= 0x80)
}

/// The triangle count of a binary header, if the file is long enough to have one.
fn announced(bytes: &[u8]) -> Option<u64> {
    let count = bytes.get(80..HEADER)?;
    Some(u32::from_le_bytes([count[0], count[1], count[2], count[3]]) as u64)
}

/// The error for a binary file of `bytes` bytes whose header announces `n` triangles.
fn truncated(path: String, n: u64, bytes: u64) -> StlError {
    let whole = bytes.saturating_sub(HEADER as u64) / RECORD as u64;
    StlError::Truncated {
        path,
        announced: n,
        expected: HEADER as u64 + RECORD as u64 * n,
        bytes,
        triangle: whole,
        offset: HEADER as u64 + RECORD as u64 * whole,
    }
}

/// The 1-based line of each `facet` of an ASCII file, and one past the last line (where a
/// missing facet would be).
fn facet_lines(bytes: &[u8]) -> Vec<usize> {
    let text = String::from_utf8_lossy(bytes);
    let mut lines: Vec<usize> = (text.lines().enumerate())
        .filter(|(_, l)| l.trim_start().starts_with("facet"))
        .map(|(k, _)| k + 1)
        .collect();
    lines.push(text.lines().count() + 1);
    lines
}

#[cfg(test)]
mod tests;
