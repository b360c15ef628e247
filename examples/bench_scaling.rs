//! Measures how the set-up and the step of the settle bed grow with the number of beads.
//!
//! The settle bed of `bench_settle`, its floor widened to `AREA` times the area (as many times
//! the beads), one thread: the time to build it (packing and the first neighbour build), the
//! cost of the first `STEPS` steps per particle-step (the beads falling onto the floor and
//! onto each other), and the resident memory per particle after them. Then this machine's
//! memory bandwidth on one thread (a STREAM triad over three arrays of 256 MiB, larger than
//! any last-level cache), and what one pass over each bed's resident bytes per particle
//! costs at that bandwidth: a bed that does not fit the caches moves at least that much per
//! step.
//!
//! `cargo run --release --example bench_scaling -- [AREA...] [--steps STEPS] [--threads T]
//! [--lattice]` (defaults: areas 1 and 10, 3000 steps, one thread; `--lattice` puts the beads
//! on a simple cubic lattice of the same solid fraction instead of packing them at random). Areas 1, 10 and 100 are beds of about
//! 3·10⁴, 3·10⁵ and 3·10⁶ beads.

use std::time::Instant;

#[path = "common/args.rs"]
mod args;
#[path = "common/bench_bed.rs"]
mod bench_bed;

/// The resident set of this process, bytes (`VmRSS` of `/proc/self/status`), if known.
fn resident_bytes() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// The best of five STREAM triads `a = b + 3·c` over arrays of 2²⁵ f64 (256 MiB each), bytes
/// per second, counted as STREAM counts them: 24 bytes an element (two read, one written).
fn triad_bandwidth() -> f64 {
    let n = 1 << 25;
    let (mut a, b, c) = (vec![0.0f64; n], vec![1.0f64; n], vec![2.0f64; n]);
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        for ((a, b), c) in a.iter_mut().zip(&b).zip(&c) {
            *a = b + 3.0 * c;
        }
        best = best.min(start.elapsed().as_secs_f64());
        std::hint::black_box(&mut a);
    }
    24.0 * n as f64 / best
}

fn main() -> anyhow::Result<()> {
    let steps = args::named("--steps", 3_000);
    let threads = args::named("--threads", 1) as usize;
    let lattice = std::env::args().any(|a| a == "--lattice");
    let mut areas: Vec<f64> = std::env::args()
        .skip(1)
        .take_while(|a| !a.starts_with("--"))
        .filter_map(|a| a.parse().ok())
        .collect();
    if areas.is_empty() {
        areas = vec![1.0, 10.0];
    }
    println!(
        "area,particles,setup_s,setup_us_per_particle,ns_per_particle_step,rss_bytes_per_particle"
    );
    let mut resident = Vec::new();
    for area in areas {
        let start = Instant::now();
        let mut sim = bench_bed::build_wide(threads, area, lattice)?;
        sim.run(1)?;
        let setup = start.elapsed().as_secs_f64();
        let n = sim.particle_count() as f64;
        let start = Instant::now();
        sim.run(steps)?;
        let per_step = start.elapsed().as_secs_f64() / (n * steps as f64);
        let rss = resident_bytes().map_or(f64::NAN, |b| b / n);
        println!(
            "{area},{n},{setup:.2},{:.1},{:.1},{rss:.0}",
            setup / n * 1e6,
            per_step * 1e9
        );
        resident.push((area, rss));
    }
    let bandwidth = triad_bandwidth();
    println!("one-thread triad bandwidth: {:.1} GB/s", bandwidth / 1e9);
    for (area, rss) in resident {
        println!(
            "area {area}: one pass over its {rss:.0} resident bytes per particle at that bandwidth (the least a step costs once the bed outgrows the caches): {:.1} ns",
            rss / bandwidth * 1e9
        );
    }
    Ok(())
}
