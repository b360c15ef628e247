//! Reads a steady-state file and queries its cells as entities, as a tool would.
//!
//! The file is the drum's bundled steady state (`assets/scenarios/data/drum_sample/`). Its
//! cells become entities of a plain `World` with the time mean of every stored property and
//! their variances; the queries below find the flowing layer and the fastest cell.
//!
//! ```sh
//! cargo run --release --example state_cells [-- path/to/file.state]
//! ```

use bevy_ecs::prelude::*;
use grist::euler::cells::{CellCenter, CellVariances, CellVel, CellVf};
use grist::io::state::{SteadyStateFile, StoredState};

/// The bundled steady state of the drum.
pub const BUNDLED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/scenarios/data/drum_sample/drum_steady.state"
);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| BUNDLED.into());
    summarize(&path).map(|_| ())
}

/// Prints what the cells of the state file `path` hold; returns the number of cells with
/// material and the number in the flowing layer.
pub fn summarize(path: &str) -> Result<(usize, usize), Box<dyn std::error::Error>> {
    // ANCHOR: load
    let state = SteadyStateFile::read(path.as_ref())?;
    let mut world = World::new();
    let owner = state.spawn_cells(&mut world);
    // ANCHOR_END: load
    let stored = world.get::<StoredState>(owner).ok_or("no owner")?;
    let n = stored.grid.n;
    println!(
        "{path}: {} x {} x {} cells, {} samples, converged: {}",
        n.x, n.y, n.z, stored.samples, stored.converged
    );

    // ANCHOR: query
    // Cells with material: vf above 5 %.
    let mut cells = world.query::<(&CellCenter, &CellVf, &CellVel, &CellVariances)>();
    let full: Vec<_> = cells
        .iter(&world)
        .filter(|(_, vf, _, _)| vf.0 > 0.05)
        .collect();
    // The fastest of them, and the flowing layer: speed above half the fastest.
    let (at, _, top, _) = full
        .iter()
        .max_by(|a, b| a.2.0.length().total_cmp(&b.2.0.length()))
        .ok_or("no cell with material")?;
    let flowing = full
        .iter()
        .filter(|c| c.2.0.length() > 0.5 * top.0.length())
        .count();
    // ANCHOR_END: query
    println!(
        "{} cells hold material; the fastest moves at {:.3} m/s at ({:.4}, {:.4}, {:.4}) m",
        full.len(),
        top.0.length(),
        at.0.x,
        at.0.y,
        at.0.z
    );
    println!("{flowing} cells move faster than half of that (the flowing layer)");
    let mean_var: f64 =
        full.iter().map(|c| c.3.0.iter().sum::<f64>()).sum::<f64>() / full.len() as f64;
    println!("mean summed variance of the stored components per cell: {mean_var:.3e}");
    Ok((full.len(), flowing))
}
