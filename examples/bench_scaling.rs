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
//! [--lattice | --from-file] [--sort-every N] [--save-bed DIR]` (defaults: areas 1 and 10, 3000
//! steps, one thread, the particles' storage sorted as `Contacts` sorts it by default). `--lattice`
//! puts the beads on a simple cubic lattice of the same solid fraction instead of packing them at
//! random; `--from-file` writes that lattice bed to a particle CSV and times a scenario that loads
//! it with `FromFile` (reading and parsing the file, the spawns and the first neighbour build).
//! `--save-bed DIR` writes each bed, once set up, to `DIR/area-AREA/bed.csv`, for
//! `bench_interleaved --beds DIR` to step again without packing it anew (the packing of 3·10⁶ beads
//! takes minutes), and to `DIR/area-AREA/bed.data` for LIGGGHTS to step the same beads
//! (`peers/liggghts/in.bed`). Areas 1, 10 and 100 are beds of about 3·10⁴, 3·10⁵ and 3·10⁶
//! beads. Each bed runs in a process of its own (this example started again with
//! `--bed-only`): a bed built after another in one process would reuse the memory the other
//! freed and skip the page faults a fresh run pays, which flatters the small beds' set-up.

use std::time::Instant;

use grist::dem::ContactConfig;

#[path = "common/args.rs"]
mod args;
#[path = "common/bench_bed.rs"]
mod bench_bed;
#[path = "common/liggghts_data.rs"]
mod liggghts_data;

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

/// The row of the bed of `area`, run by this example in a process of its own (the other
/// arguments passed on, and `extra`), so that no bed starts on memory an earlier one faulted
/// in and freed, and its resident memory is its own.
fn bed_in_own_process(area: f64, extra: &[&str]) -> anyhow::Result<String> {
    let flags = std::env::args()
        .skip(1)
        .skip_while(|a| !a.starts_with("--"));
    let flags = flags.filter(|a| a != "--bed-only");
    let out = std::process::Command::new(std::env::current_exe()?)
        .arg(area.to_string())
        .args(flags)
        .arg("--bed-only")
        .args(extra)
        .stderr(std::process::Stdio::inherit())
        .output()?;
    anyhow::ensure!(out.status.success(), "the bed of area {area} failed");
    Ok(String::from_utf8(out.stdout)?.trim().to_string())
}

/// Builds the bed of `area` (packed or on a lattice), times its set-up and `steps` steps:
/// the CSV row. With `from_file`, writes the lattice bed to a particle CSV and times, in a
/// process of its own, a scenario that loads it (`--load DIR`).
fn bed_row(
    area: f64,
    steps: u64,
    threads: usize,
    lattice: bool,
    from_file: bool,
) -> anyhow::Result<String> {
    let load = args::text("--load");
    let start = Instant::now();
    let mut sim = match &load {
        Some(dir) => bench_bed::from_file(threads, area, std::path::Path::new(dir))?,
        None => {
            let sort_every = args::named("--sort-every", ContactConfig::default().sort_every);
            let contacts = ContactConfig {
                sort_every,
                ..ContactConfig::default()
            };
            bench_bed::build_wide_with(threads, area, lattice, contacts)?
        }
    };
    sim.run(1)?;
    let setup = start.elapsed().as_secs_f64();
    if let Some(dir) = args::text("--save-bed") {
        let csv = grist::io::particles_csv::particles_csv(sim.world_mut(), &[]);
        let dir = std::path::Path::new(&dir).join(format!("area-{area}"));
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join("bed.csv"), csv)?;
        let data = liggghts_data::liggghts_data(sim.world_mut());
        std::fs::write(dir.join("bed.data"), data)?;
    }
    if from_file && load.is_none() {
        let dir = bench_bed::write_bed_file(&grist::io::particles_csv::particles_csv(
            sim.world_mut(),
            &[],
        ))?;
        drop(sim);
        let row = bed_in_own_process(area, &["--load", &dir.to_string_lossy()]);
        std::fs::remove_dir_all(&dir)?;
        return row;
    }
    let n = sim.particle_count() as f64;
    let start = Instant::now();
    sim.run(steps)?;
    let per_step = start.elapsed().as_secs_f64() / (n * steps as f64);
    print_phases(&sim, area, n * steps as f64);
    let rss = resident_bytes().map_or(f64::NAN, |b| b / n);
    Ok(format!(
        "{area},{n},{setup:.2},{:.1},{:.1},{rss:.0}",
        setup / n * 1e6,
        per_step * 1e9
    ))
}

/// Writes to standard error the wall time of each phase of the step that took any, ns per
/// particle-step over `particle_steps` (the set-up's step included: one in hundreds).
fn print_phases(sim: &grist::core::Simulation, area: f64, particle_steps: f64) {
    let times = sim
        .world()
        .resource::<grist::core::phase_times::PhaseTimes>();
    let phases: Vec<String> = (times.named())
        .filter(|(_, s)| *s > 0.0)
        .map(|(p, s)| format!("{p} {:.1}", s / particle_steps * 1e9))
        .collect();
    eprintln!(
        "area {area}, ns a particle-step by phase: {}",
        phases.join(", ")
    );
}

fn main() -> anyhow::Result<()> {
    let steps = args::named("--steps", 3_000);
    let threads = args::named("--threads", 1) as usize;
    let from_file = std::env::args().any(|a| a == "--from-file");
    let lattice = from_file || std::env::args().any(|a| a == "--lattice");
    let areas = args::leading_numbers(&[1.0, 10.0]);
    // A bed alone (`--bed-only`, as the runs below start it): its row, nothing else.
    if std::env::args().any(|a| a == "--bed-only") {
        for area in areas {
            println!("{}", bed_row(area, steps, threads, lattice, from_file)?);
        }
        return Ok(());
    }
    println!(
        "area,particles,setup_s,setup_us_per_particle,ns_per_particle_step,rss_bytes_per_particle"
    );
    let mut resident = Vec::new();
    for area in areas {
        let row = bed_in_own_process(area, &[])?;
        println!("{row}");
        let rss = row.rsplit(',').next().and_then(|r| r.parse().ok());
        resident.push((area, rss.unwrap_or(f64::NAN)));
    }
    let bandwidth = triad_bandwidth();
    println!("one-thread triad bandwidth: {:.1} GB/s", bandwidth / 1e9);
    for (area, rss) in resident {
        println!(
            "area {area}: one pass over its {rss:.0} resident bytes per particle at that \
             bandwidth (the least a step costs once the bed outgrows the caches): {:.1} ns",
            rss / bandwidth * 1e9
        );
    }
    Ok(())
}
