//! Command-line arguments of the benchmark and profiling examples.

// Each example includes this file and uses one of its readers.
#![allow(dead_code)]

/// The `k`-th command-line argument as an integer, or `default` when it is absent or not one.
pub fn positional(k: usize, default: u64) -> u64 {
    std::env::args()
        .nth(k)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The integer after the argument `name` (`--steps 4000`), or `default` when it is absent or
/// not one.
pub fn named(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|k| args.get(k + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The argument after `name` (`--load /tmp/bed`), if there is one.
pub fn text(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    let k = args.iter().position(|a| a == name)?;
    args.get(k + 1).cloned()
}

/// The numbers before the first `--` argument (`bench_scaling 1 10 100 --steps 300`), or
/// `default` when there are none.
pub fn leading_numbers(default: &[f64]) -> Vec<f64> {
    let numbers: Vec<f64> = std::env::args()
        .skip(1)
        .take_while(|a| !a.starts_with("--"))
        .filter_map(|a| a.parse().ok())
        .collect();
    if numbers.is_empty() {
        default.to_vec()
    } else {
        numbers
    }
}
