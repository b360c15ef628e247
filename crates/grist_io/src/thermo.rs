//! The `thermo.csv` time series: step, time, particle count, kinetic energy, every global
//! scalar (`<id>.<name>`) and wall time, one row per interval.

use std::{path::PathBuf, time::Instant};

use bevy_ecs::prelude::*;
use grist_core::{
    GlobalScalars, SimClock, SimError, SimPlugin, SimStatus, Simulation, ranks::Ranks,
};

use crate::{atomic::append_whole, dump::OutputFiles, dump::add_output_system};

/// The state of the time series. Each row (with the header, for the first) is appended by a
/// single `write` call, which a killed process cannot leave half done: the file on disk is
/// always a complete CSV, and a row costs the same however long the run.
#[derive(Resource, Clone, Debug)]
pub struct ThermoTable {
    /// The CSV file.
    pub path: PathBuf,
    /// Rows written so far.
    pub rows: u64,
    /// The step of the last row written, if any: no step gets two rows.
    pub last_step: Option<u64>,
    /// Wall clock at the start of the run.
    pub started: Instant,
}

/// Writes a `thermo.csv` row every `every` steps and at step 0 (and, through
/// [`finish_row`], on the last step of each run stage).
#[derive(Clone, Debug, PartialEq)]
pub struct ThermoPlugin {
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The CSV file.
    pub path: PathBuf,
}

impl SimPlugin for ThermoPlugin {
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config("thermo_every", "must be >= 1 step"));
        }
        sim.world_mut().insert_resource(ThermoTable {
            path: self.path.clone(),
            rows: 0,
            last_step: None,
            started: Instant::now(),
        });
        sim.save_state("thermo", crate::saved::VERSION, crate::saved::ThermoState)?;
        let every = self.every;
        add_output_system(sim, move |world: &mut World| {
            let step = world.resource::<SimClock>().step;
            // Every process of a decomposed run makes the row (its sums are collectives),
            // whatever its own status: the processes agree on failures at the step's end.
            let ranked = world.contains_resource::<Ranks>();
            if step.is_multiple_of(every)
                && (ranked || world.resource::<SimStatus>().error.is_none())
            {
                write_row(world);
            }
        });
        Ok(())
    }
}

/// Writes the row of the current step unless it has one: the last step of a `Run` or
/// `RunUntil` stage, and of a run that stops on an error or a signal, always has a row (as
/// LIGGGHTS prints thermo on a run's last step), whatever the interval. Does nothing without
/// a `thermo.csv` table.
pub fn finish_row(world: &mut World) {
    if world.get_resource::<ThermoTable>().is_some() {
        write_row(world);
    }
}

/// The step of the last row of a `thermo.csv` text (`None` for a header only or no text).
pub fn last_row_step(text: &str) -> Option<u64> {
    let last = text.lines().rev().find(|l| !l.trim().is_empty())?;
    last.split(',').next()?.parse().ok()
}

/// Appends the current step's row to the table, unless that step already has one.
pub fn write_row(world: &mut World) {
    let table = world.resource::<ThermoTable>();
    let wall = table.started.elapsed().as_secs_f64();
    let header = table.rows == 0;
    let (step, text) = row_text(world, header, wall);
    append_row(world, step, &text);
}

/// Appends to the table of `into` the row of the current step of `from`, a replay of the
/// same run (the last good step of a run that met a non-finite value), unless `into` has a
/// row of that step or a later one.
pub fn append_row_of(from: &mut World, into: &mut World) {
    let Some(table) = into.get_resource::<ThermoTable>() else {
        return;
    };
    let step = from.resource::<SimClock>().step;
    if table.last_step.is_some_and(|s| s >= step) {
        return;
    }
    let wall = table.started.elapsed().as_secs_f64();
    let header = table.rows == 0;
    let (step, text) = row_text(from, header, wall);
    append_row(into, step, &text);
}

/// The current step of `world` and its row (after the header, when `header`), with the wall
/// time `wall` (s).
fn row_text(world: &mut World, header: bool, wall: f64) -> (u64, String) {
    let clock = *world.resource::<SimClock>();
    let particles = grist_core::particle_count(world);
    let ke = grist_dem::measure::kinetic_energy(world);
    let scalars = world.resource::<GlobalScalars>();
    let mut text = String::new();
    if header {
        text.push_str("step,time,particles,kinetic_energy");
        for (name, _) in scalars.iter() {
            text.push(',');
            text.push_str(name);
        }
        text.push_str(",wall_time\n");
    }
    text.push_str(&format!(
        "{},{:e},{particles},{ke:e}",
        clock.step,
        clock.time()
    ));
    for (_, v) in scalars.iter() {
        text.push_str(&format!(",{v:e}"));
    }
    text.push_str(&format!(",{wall:.3}\n"));
    (clock.step, text)
}

/// Appends the row `text` of `step` to the table of `world` with one `write`, unless that
/// step already has a row; a failure stops the run.
fn append_row(world: &mut World, step: u64, text: &str) {
    let table = world.resource::<ThermoTable>();
    if table.last_step == Some(step) {
        return;
    }
    // A decomposed run's table is written once, by rank 0 (every process made the row).
    if !grist_core::ranks::writes_once(world) {
        let mut table = world.resource_mut::<ThermoTable>();
        table.rows += 1;
        table.last_step = Some(step);
        return;
    }
    let path = table.path.clone();
    match append_whole(&path, table.rows == 0, text.as_bytes()) {
        Ok(()) => {
            let mut table = world.resource_mut::<ThermoTable>();
            table.rows += 1;
            table.last_step = Some(step);
            world.resource_mut::<OutputFiles>().record(&path);
        }
        Err(e) => world.resource_mut::<SimStatus>().fail(e),
    }
}
