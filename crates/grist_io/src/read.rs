//! Bounded reads of the files a user names (scenarios, particle CSVs, state and restart
//! files): only regular files are read, and never more than a limit, however the file
//! behaves while it is read (a device such as `/dev/zero` or a FIFO never ends).

use std::{io::Read, path::Path};

/// Reads the regular file `path`, refusing anything else (a folder, a device, a FIFO) and a
/// file of more than `limit` bytes, counted while reading. The error says which and names
/// the file.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read `{shown}`: {e}"))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder, not a file"
        } else {
            "not a regular file (a device, a FIFO or a socket)"
        };
        return Err(format!("`{shown}` is {kind}"));
    }
    if meta.len() > limit {
        return Err(format!(
            "`{shown}` is {} bytes, larger than the {limit} bytes read",
            meta.len()
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read `{shown}`: {e}"))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read `{shown}`: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "`{shown}` grew past {limit} bytes while it was read"
        ));
    }
    Ok(bytes)
}

/// As [`read_bounded`], as UTF-8 text.
pub fn read_text_bounded(path: &Path, limit: u64) -> Result<String, String> {
    let bytes = read_bounded(path, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "cannot read `{}`: not UTF-8 text (byte {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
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
        assert!(e.contains("not a regular file"), "{e}");
        let e = read_bounded(Path::new("/tmp"), 1 << 20).unwrap_err();
        assert!(e.contains("a folder"), "{e}");
        let dir = std::env::temp_dir().join(format!("grist_read_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("ten");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_bounded(&f, 10).unwrap(), b"0123456789");
        let e = read_bounded(&f, 9).unwrap_err();
        assert!(e.contains("larger than the 9 bytes"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
