//! Measures the step of the settle bed at several sizes in one process, their steps interleaved.
//!
//! `bench_scaling` runs each bed in a process of its own, minutes apart, and this machine's
//! speed moves by tens of percent in that time (other tenants share its memory and its last
//! cache), so its ratio of a large bed's step to a small one's moves as much. Here every bed
//! is held at once and the rounds alternate: each bed runs `W` steps untimed (so that a bed
//! that fits the caches finds itself in them, as it would running alone), then one step timed.
//! One untimed step is not enough: a 3·10⁴ bed's step after one step of its own that followed
//! a 3·10⁶ bed's was 7 % slower than after two of its own; after two, 1 % (BENCHMARKS.md).
//! Every bed so goes through the same step numbers, and a slow moment of the machine falls on
//! every bed of a round alike. Reported: each bed's mean cost per particle-step, and its
//! ratio to the first bed's, as the ratio of the sums and as the median of the rounds' ratios;
//! each bed's fastest timed step and its ratio to the first bed's fastest (the least
//! disturbed figures: other tenants only ever slow a step down); and, on standard error, each
//! bed's timed steps by phase of the step and its listed and touching pairs a particle.
//!
//! With `--stream B`, each bed also has a pure memory stream of `B` bytes a particle (a STREAM
//! triad, `common/stream_pass.rs`), timed after the bed's step in every round and reported in
//! a second table the same way: the machine's own ratio between the sizes for a pass with no
//! arithmetic, in the same minutes as the steps.
//!
//! `cargo run --release --example bench_interleaved -- [AREA...] [--rounds R] [--threads T]
//! [--warm W] [--beds DIR] [--stream B]` (defaults: areas 1 and 100, 60 rounds, 3 untimed
//! steps, one thread, no stream). The beds are packed as
//! `bench_scaling` packs them, or, with `--beds DIR`, loaded (`FromFile`) from the
//! `DIR/area-AREA/bed.csv` that `bench_scaling AREA --save-bed DIR` wrote.

use std::time::Instant;

use grist::dem::{ContactConfig, ContactState, contact};

#[path = "common/args.rs"]
mod args;
#[path = "common/bench_bed.rs"]
mod bench_bed;
#[path = "common/stream_pass.rs"]
mod stream_pass;

use stream_pass::StreamPass;

/// One bed: its area, its simulation, its particle count, its timed steps' seconds and their
/// sum by phase of the step, and its memory stream when one is asked for.
struct Bed {
    area: f64,
    sim: grist::Simulation,
    n: f64,
    seconds: Vec<f64>,
    phases: Vec<(String, f64)>,
    stream: Option<StreamPass>,
}

impl Bed {
    /// Each phase's seconds so far (the simulation's `PhaseTimes`), in timestep order.
    fn phase_seconds(&self) -> Vec<(String, f64)> {
        let times = (self.sim.world()).resource::<grist::core::phase_times::PhaseTimes>();
        times.named().collect()
    }

    /// Runs one timed step, adding its seconds and its phases' seconds to the bed's.
    fn timed_step(&mut self) -> anyhow::Result<()> {
        let before = self.phase_seconds();
        let start = Instant::now();
        self.sim.run(1)?;
        self.seconds.push(start.elapsed().as_secs_f64());
        let after = self.phase_seconds();
        if self.phases.is_empty() {
            self.phases = after.iter().map(|(p, _)| (p.clone(), 0.0)).collect();
        }
        for ((total, (_, b)), (_, a)) in self.phases.iter_mut().zip(&before).zip(&after) {
            total.1 += a - b;
        }
        Ok(())
    }
}

/// The bed of `area`, packed, or loaded from `beds/area-AREA` when `beds` is given, and
/// stepped once (its set-up step); with a stream of `stream_bytes` a particle when that is
/// positive.
fn bed(area: f64, threads: usize, beds: Option<&str>, stream_bytes: f64) -> anyhow::Result<Bed> {
    let mut sim = match beds {
        Some(dir) => {
            let dir = std::path::Path::new(dir).join(format!("area-{area}"));
            bench_bed::from_file(threads, area, &dir)?
        }
        None => bench_bed::build_wide_with(threads, area, false, ContactConfig::default())?,
    };
    sim.run(1)?;
    let n = sim.particle_count();
    let stream = (stream_bytes > 0.0).then(|| StreamPass::for_bed(n, stream_bytes));
    Ok(Bed {
        area,
        sim,
        n: n as f64,
        seconds: Vec::new(),
        phases: Vec::new(),
        stream,
    })
}

/// The shortest of the timed steps `v`, s: the step least disturbed by the machine's other
/// tenants.
fn fastest(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One row of a table: the area, the particle count, the mean seconds a particle of
/// `seconds` (one entry a round, over `n` particles), its ratio to `first`'s (the first bed's,
/// over `first_n`) as the ratio of the sums and as the median of the rounds' ratios, the
/// fastest entry a particle and its ratio to the first's fastest. Times in ns.
fn row(area: f64, n: f64, seconds: &[f64], first_n: f64, first: &[f64]) -> String {
    let per = |v: &[f64], n: f64| v.iter().sum::<f64>() / (n * v.len() as f64);
    let mut per_round: Vec<f64> = (seconds.iter().zip(first))
        .map(|(s, f)| (s / n) / (f / first_n))
        .collect();
    let best = fastest(seconds) / n;
    format!(
        "{area},{n},{:.1},{:.3},{:.3},{:.1},{:.3}",
        per(seconds, n) * 1e9,
        per(seconds, n) / per(first, first_n),
        median(&mut per_round),
        best * 1e9,
        best / (fastest(first) / first_n)
    )
}

fn main() -> anyhow::Result<()> {
    let rounds = args::named("--rounds", 60) as usize;
    let warm = args::named("--warm", 3);
    let threads = args::named("--threads", 1) as usize;
    let stream_bytes = args::named("--stream", 0) as f64;
    let beds_dir = args::text("--beds");
    let areas = args::leading_numbers(&[1.0, 100.0]);
    let mut beds = Vec::new();
    for &area in &areas {
        beds.push(bed(area, threads, beds_dir.as_deref(), stream_bytes)?);
    }
    for _ in 0..rounds {
        for b in &mut beds {
            b.sim.run(warm)?;
            b.timed_step()?;
            if let Some(stream) = &mut b.stream {
                stream.timed_pass();
            }
        }
    }
    const COLUMNS: &str = "ratio_of_sums,median_ratio_of_rounds,fastest_ns_per_particle_step,\
                           ratio_of_fastest";
    println!("area,particles,ns_per_particle_step,{COLUMNS}");
    let (first_n, first) = (beds[0].n, &beds[0].seconds);
    for b in &beds {
        println!("{}", row(b.area, b.n, &b.seconds, first_n, first));
        let phases: Vec<String> = (b.phases.iter())
            .filter(|(_, s)| *s > 0.0)
            .map(|(p, s)| format!("{p} {:.1}", s / (b.n * rounds as f64) * 1e9))
            .collect();
        let world = b.sim.world();
        let listed = world.resource::<ContactState>().listed_pairs() as f64 / b.n;
        let touching = contact::pairs_in_contact(world).len() as f64 / b.n;
        eprintln!(
            "area {}, timed steps, ns a particle-step by phase: {}; at the end {listed:.2} \
             listed and {touching:.2} touching pairs a particle",
            b.area,
            phases.join(", ")
        );
    }
    if let Some(first) = &beds[0].stream {
        println!("stream of {stream_bytes} bytes a particle:");
        println!("area,particles,ns_per_particle,{COLUMNS}");
        for (b, stream) in beds.iter().filter_map(|b| Some((b, b.stream.as_ref()?))) {
            println!(
                "{}",
                row(b.area, b.n, &stream.seconds, first_n, &first.seconds)
            );
        }
    }
    Ok(())
}
