//! Crash-safe writes: a file is written to a temporary name in its folder, flushed to disk and
//! renamed over the target, so a reader (or a killed run) only ever sees a complete file.

use std::{
    fs,
    io::Write,
    path::{Path, PathBuf},
};

use grist_core::SimError;

/// The error for a failed write of `path`.
pub fn output_error(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The temporary name `path` is written to before the rename: `.<name>.tmp` beside it.
pub fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp"))
}

/// Writes `bytes` to `path` atomically (temporary file, `fsync`, rename), creating the parent
/// folder if needed. On failure the previous content of `path` is intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(|e| output_error(dir, e))?;
    }
    let tmp = temporary_name(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        output_error(path, e)
    })
}

/// Appends `bytes` to `path` with a single `write` (creating it, or truncating it when
/// `fresh`): a file that grows by whole rows is a complete CSV at every moment.
pub fn append_whole(path: &Path, fresh: bool, bytes: &[u8]) -> Result<(), SimError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(|e| output_error(dir, e))?;
    }
    let mut f = fs::OpenOptions::new()
        .create(true)
        .append(!fresh)
        .write(true)
        .truncate(fresh)
        .open(path)
        .map_err(|e| output_error(path, e))?;
    f.write_all(bytes).map_err(|e| output_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_content_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("grist_atomic_{}", std::process::id()));
        let p = dir.join("sub/a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert!(!temporary_name(&p).exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_where_a_folder_must_be_is_a_clear_error() {
        let dir = std::env::temp_dir().join(format!("grist_atomic_f_{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        fs::write(dir.join("blocker"), b"x").unwrap();
        let e = write_atomic(&dir.join("blocker/a.txt"), b"one").unwrap_err();
        assert!(e.to_string().contains("blocker"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
