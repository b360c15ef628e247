//! Benchmarks steady-state extrapolation against DEM on the bundled drum.
//!
//! It measures the speed-up of steady-state extrapolation over DEM on the bundled drum: the
//! particle-steps per second and the simulated seconds per wall second of
//! `drum_dem_mixing.ron` (contacts, dt = 1e-5 s) and `drum_extrapolate.ron` (no contacts,
//! dt = 1e-3 s), on 1 and 2 threads, measured back to back in one process.
//!
//! ```text
//! cargo run --release --example bench_extrapolate [-- STEPS]
//! ```

use std::{error::Error, path::Path, time::Instant};

/// Runs `steps` steps of the scenario `file` on `threads` threads; returns (particle-steps
/// per second, simulated seconds per wall second).
fn measure(file: &str, threads: usize, steps: u64) -> Result<(f64, f64), Box<dyn Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("grist_bench_{}", std::process::id()));
    let loaded = grist::scenario::load(&root.join(file), Some(&out))?;
    let mut sim = loaded.build(threads)?;
    sim.run(10)?; // neighbour lists and caches warm
    let n = sim.particle_count() as f64;
    let start = Instant::now();
    sim.run(steps)?;
    let wall = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    Ok((
        n * steps as f64 / wall,
        sim.clock().dt * steps as f64 / wall,
    ))
}

fn main() -> Result<(), Box<dyn Error>> {
    let steps: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2000);
    println!("{steps} steps of each, 5,000 particles");
    println!("threads  DEM p-steps/s  DEM sim-s/s  extrap. p-steps/s  extrap. sim-s/s  speed-up");
    for threads in [1, 2] {
        let (dem_rate, dem_sim) = measure("assets/scenarios/drum_dem_mixing.ron", threads, steps)?;
        let (ext_rate, ext_sim) = measure("assets/scenarios/drum_extrapolate.ron", threads, steps)?;
        println!(
            "{threads:>7}  {dem_rate:>13.3e}  {dem_sim:>11.4}  {ext_rate:>17.3e}  {ext_sim:>15.3}  {:>7.0}x",
            ext_sim / dem_sim
        );
    }
    Ok(())
}
