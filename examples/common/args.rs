//! Positional command-line arguments of the profiling examples.

/// The `k`-th command-line argument as an integer, or `default` when it is absent or not one.
pub fn positional(k: usize, default: u64) -> u64 {
    std::env::args()
        .nth(k)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
