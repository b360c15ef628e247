//! Benchmarks the DEM core against LIGGGHTS on the settle bed, one and two threads.
//!
//! The scenario is the settle-bed benchmark of `../shared/peers/liggghts/in.bench_settle`: ~30,000 beads
//! (d = 1 mm) packed at solid fraction 0.35 in a 25 mm × 25 mm box periodic in x and y, settled
//! on a floor, then timed on one and on two threads.
//!
//! `cargo run --release --example bench_settle [-- --settle 15000 --steps 4000]`
//!
//! stdout: `threads=1 particle_steps_per_second=<n>` and `threads=2 ...`; details on stderr.
//! Timed blocks run A (1 thread), B (2 threads), A2 (1 thread), as the LIGGGHTS input brackets
//! its runs; the one-thread figure is the mean of A and A2.

use std::time::Instant;

use grist::prelude::*;

#[path = "common/bench_bed.rs"]
mod bench_bed;

#[path = "common/args.rs"]
mod args;
use args::named as arg;

fn main() -> anyhow::Result<()> {
    let settle = arg("--settle", 15_000);
    let steps = arg("--steps", 4_000);
    let t = Instant::now();
    let mut sim = bench_bed::settled(2, settle)?;
    let n = sim.particle_count();
    eprintln!(
        "{n} particles inserted and settled {settle} steps in {:.1} s (2 threads)",
        t.elapsed().as_secs_f64()
    );

    let timed = |sim: &mut Simulation, threads: usize, label: &str| -> anyhow::Result<f64> {
        sim.world_mut().insert_resource(Threads(threads));
        let builds0 = sim.world().resource::<ContactState>().builds();
        let t = Instant::now();
        sim.run(steps)?;
        let secs = t.elapsed().as_secs_f64();
        let rate = n as f64 * steps as f64 / secs;
        let state = sim.world().resource::<ContactState>();
        eprintln!(
            "block {label}: threads={threads} {steps} steps in {secs:.2} s = {rate:.4e} particle-steps/s ({:.1} ns per particle-step; {} neighbour builds, {} listed pairs)",
            1e9 / rate,
            state.builds() - builds0,
            state.listed_pairs()
        );
        Ok(rate)
    };
    let a = timed(&mut sim, 1, "A")?;
    let b = timed(&mut sim, 2, "B")?;
    let a2 = timed(&mut sim, 1, "A2")?;
    let one = 0.5 * (a + a2);
    eprintln!("two-thread speed-up {:.2}x", b / one);
    println!("threads=1 particle_steps_per_second={one:.0}");
    println!("threads=2 particle_steps_per_second={b:.0}");
    Ok(())
}
