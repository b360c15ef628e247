//! Bounded reads of the files a user names (scenarios, particle CSVs, state and restart
//! files): only regular files are read, and never more than a limit, however the file
//! behaves while it is read (a device such as `/dev/zero` or a FIFO never ends).

use std::{io::Read, path::Path};

use crate::problem::ReadError;

/// Reads the regular file `path`, refusing anything else (a folder, a device, a FIFO) and a
/// file of more than `limit` bytes, counted while reading. The error says which and names
/// the file.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let shown = || path.display().to_string();
    let cannot = |e: std::io::Error| ReadError::Cannot {
        path: shown(),
        message: e.to_string(),
    };
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder, not a file"
        } else {
            "not a regular file (a device, a FIFO or a socket)"
        };
        return Err(ReadError::NotAFile {
            path: shown(),
            kind,
        });
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge {
            path: shown(),
            bytes: meta.len(),
            limit,
        });
    }
    let file = std::fs::File::open(path).map_err(cannot)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::Grew {
            path: shown(),
            limit,
        });
    }
    Ok(bytes)
}

/// As [`read_bounded`], as UTF-8 text.
pub fn read_text_bounded(path: &Path, limit: u64) -> Result<String, ReadError> {
    let bytes = read_bounded(path, limit)?;
    String::from_utf8(bytes).map_err(|e| ReadError::NotText {
        path: path.display().to_string(),
        byte: e.utf8_error().valid_up_to(),
    })
}

/// The limit for a file whose parsed form takes about `expansion` times its size in memory:
/// the memory cap over `expansion`, and at most `hard` bytes.
pub fn limit_for(expansion: u64, hard: u64) -> u64 {
    (grist_core::memory::cap().0 / expansion.max(1)).min(hard)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_folders_and_large_files_are_refused() {
        let e = read_bounded(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(matches!(e, ReadError::NotAFile { .. }), "{e:?}");
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = read_bounded(Path::new("/tmp"), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("a folder"), "{e}");
        let dir = std::env::temp_dir().join(format!("grist_read_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("ten");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_bounded(&f, 10).unwrap(), b"0123456789");
        let e = read_bounded(&f, 9).unwrap_err();
        let (bytes, limit) = (10, 9);
        assert!(
            matches!(
                e,
                ReadError::TooLarge {
                    bytes: 10,
                    limit: 9,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .contains(&format!("{bytes} bytes, larger than the {limit} bytes"))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
