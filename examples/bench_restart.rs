//! Benchmarks restart files on the 30,000-bead benchmark bed.
//!
//! It measures the time to capture and write one,
//! its size, and the time to read it back and set a freshly built simulation to it, which
//! then continues with the same bits as the original.
//!
//! ```text
//! cargo run --release --example bench_restart [-- SETTLE_STEPS]
//! ```

use std::time::Instant;

use grist::scenario::restart;

#[path = "common/bench_bed.rs"]
mod bench_bed;

fn main() -> anyhow::Result<()> {
    let settle: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5000);
    let mut sim = bench_bed::settled(1, settle)?;
    let n = sim.particle_count();
    let file = std::env::temp_dir().join(format!("grist_bench_{}.restart", std::process::id()));
    let t = Instant::now();
    let saved = restart::Restart {
        scenario_file: "bench_bed".into(),
        scenario_text: String::new(),
        out_dir: std::env::temp_dir(),
        stage: 0,
        done: 0,
        world: restart::capture(sim.world_mut())?,
    };
    let capture = t.elapsed().as_secs_f64();
    let bytes = restart::to_bytes(&saved)?;
    grist::io::write_atomic(&file, &bytes)?;
    let write = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let read = restart::read(&file).map_err(anyhow::Error::msg)?;
    let decode = t.elapsed().as_secs_f64();
    // The resumed run is built from its scenario (here: the bed's packing) before the state
    // is set; only the setting is timed.
    let mut again = bench_bed::build(1)?;
    let t = Instant::now();
    restart::restore(again.world_mut(), &read.world)?;
    let apply = t.elapsed().as_secs_f64();
    sim.run(200)?;
    again.run(200)?;
    let same = sim.state_hash() == again.state_hash();
    println!(
        "{n} particles after {settle} steps: restart file {:.1} MB; capture {:.3} s, capture + encode + write {:.3} s; read + decode {:.3} s, apply {:.3} s; 200 steps later the restored run {} the original",
        bytes.len() as f64 / 1e6,
        capture,
        write,
        decode,
        apply,
        if same { "equals" } else { "DIFFERS FROM" }
    );
    let _ = std::fs::remove_file(&file);
    anyhow::ensure!(same, "the restored run differs");
    Ok(())
}
