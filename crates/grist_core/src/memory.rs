//! The memory a run may ask for: every large allocation a scenario can cause (a grid of
//! Euler cells, a packing, a particle file) is estimated first and refused above the cap, so
//! that no input can make the process abort on a failed allocation.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::SimError;

/// The environment variable that lowers the cap, bytes (`GRIST_MAX_MEMORY=8e9`).
pub const ENV: &str = "GRIST_MAX_MEMORY";

/// The cap where the system does not say how much memory it has, bytes (16 GiB).
pub const FALLBACK: u64 = 16 << 30;

/// A cap set by the program (the `--max-memory` option), bytes; 0 when none is set.
static SET_CAP: AtomicU64 = AtomicU64::new(0);

/// Lowers the cap to `bytes` for the rest of the process (the `--max-memory` option).
pub fn set_cap(bytes: u64) {
    SET_CAP.store(bytes, Ordering::SeqCst);
}

/// The memory the system can still give, bytes: `MemAvailable` of `/proc/meminfo`, or `None`
/// where that cannot be read.
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// The cap and where it comes from: the smallest of the machine's available memory (or
/// [`FALLBACK`] where it cannot be read), the [`ENV`] variable and [`set_cap`].
pub fn cap() -> (u64, &'static str) {
    let mut cap = match available() {
        Some(a) => (a, "the machine's available memory"),
        None => (
            FALLBACK,
            "a default: this system does not say how much memory it has",
        ),
    };
    let env = std::env::var(ENV)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0);
    if let Some(v) = env
        && (v as u64) < cap.0
    {
        cap = (v as u64, "GRIST_MAX_MEMORY");
    }
    let set = SET_CAP.load(Ordering::SeqCst);
    if set > 0 && set < cap.0 {
        cap = (set, "--max-memory");
    }
    cap
}

/// Refuses `bytes` (an estimate, before allocating) above the cap; the error names `field`
/// and says what needs the memory (`what`, for example "4.2e8 cells of 3 values").
pub fn check(field: &str, what: &str, bytes: f64) -> Result<(), SimError> {
    let (cap, source) = cap();
    if bytes.is_finite() && bytes <= cap as f64 {
        return Ok(());
    }
    Err(SimError::config(
        field,
        format!(
            "{what} need about {} (estimate), above the memory cap of {} ({source}; `--max-memory` or {ENV} lower it)",
            human(bytes),
            human(cap as f64)
        ),
    ))
}

/// `bytes` in GB or MB for a message.
pub fn human(bytes: f64) -> String {
    if !bytes.is_finite() {
        "more than any machine has".into()
    } else if bytes >= 1e15 {
        format!("{bytes:.2e} bytes")
    } else if bytes >= 1e12 {
        format!("{:.1} TB", bytes / 1e12)
    } else if bytes >= 1e9 {
        format!("{:.1} GB", bytes / 1e9)
    } else {
        format!("{:.1} MB", bytes / 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cap_refuses_above_and_names_the_field() {
        let (cap, _) = cap();
        assert!(cap > 0);
        assert!(check("f", "things", 1.0).is_ok());
        let e = check("systems[1].cell_size_absolute", "cells", 2.0 * cap as f64).unwrap_err();
        let m = e.to_string();
        assert!(
            m.starts_with("invalid `systems[1].cell_size_absolute`: cells need about"),
            "{m}"
        );
        assert!(check("f", "x", f64::INFINITY).is_err());
        assert!(check("f", "x", f64::NAN).is_err());
    }
}
