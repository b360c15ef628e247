//! The `thermo.csv` time series: step, time, particle count, kinetic energy, every global
//! scalar (`<id>.<name>`) and wall time, one row per interval.

use std::{path::PathBuf, time::Instant};

use bevy_ecs::prelude::*;
use grist_core::{GlobalScalars, ParticleId, SimClock, SimError, SimPlugin, SimStatus, Simulation};

use crate::{atomic::write_atomic, dump::OutputFiles, dump::add_output_system};

/// The rows written so far; the whole table is rewritten atomically at every row, so the file
/// on disk is always a complete CSV.
#[derive(Resource, Clone, Debug)]
pub struct ThermoTable {
    /// The CSV file.
    pub path: PathBuf,
    /// Header plus rows, as written.
    pub text: String,
    /// Wall clock at the start of the run.
    pub started: Instant,
}

/// Writes a `thermo.csv` row every `every` steps and at step 0.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermoPlugin {
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The CSV file.
    pub path: PathBuf,
}

impl SimPlugin for ThermoPlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config("thermo_every", "must be >= 1 step"));
        }
        sim.world_mut().insert_resource(ThermoTable {
            path: self.path.clone(),
            text: String::new(),
            started: Instant::now(),
        });
        let every = self.every;
        add_output_system(sim, move |world: &mut World| {
            let step = world.resource::<SimClock>().step;
            if step.is_multiple_of(every) && world.resource::<SimStatus>().error.is_none() {
                write_row(world);
            }
        });
        Ok(())
    }
}

/// Appends the current row to the table and rewrites the file.
pub fn write_row(world: &mut World) {
    let clock = *world.resource::<SimClock>();
    let particles = world.query::<&ParticleId>().iter(world).count();
    let ke = grist_dem::measure::kinetic_energy(world);
    let scalars = world.resource::<GlobalScalars>().clone();
    let mut table = world.resource_mut::<ThermoTable>();
    if table.text.is_empty() {
        table.text.push_str("step,time,particles,kinetic_energy");
        for (name, _) in scalars.iter() {
            table.text.push(',');
            table.text.push_str(name);
        }
        table.text.push_str(",wall_time\n");
    }
    let wall = table.started.elapsed().as_secs_f64();
    let mut row = format!("{},{:e},{particles},{ke:e}", clock.step, clock.time());
    for (_, v) in scalars.iter() {
        row.push_str(&format!(",{v:e}"));
    }
    row.push_str(&format!(",{wall:.3}\n"));
    table.text.push_str(&row);
    let (path, result) = (
        table.path.clone(),
        write_atomic(&table.path, table.text.as_bytes()),
    );
    match result {
        Ok(()) => world.resource_mut::<OutputFiles>().record(&path),
        Err(e) => world.resource_mut::<SimStatus>().fail(e),
    }
}
