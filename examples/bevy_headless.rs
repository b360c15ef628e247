//! Embeds Grist in a headless `bevy_app` App driven by `ScheduleRunnerPlugin`.
//!
//! The App loads the bundled settling scenario, steps it 20 times per `FixedUpdate` tick,
//! prints the kinetic energy from a system of its own and exits after 50 ticks. Build with
//! the `bevy` feature:
//!
//! ```sh
//! cargo run --release --features bevy --example bevy_headless
//! ```

use std::time::Duration;

use bevy_app::{App, AppExit, ScheduleRunnerPlugin, Update};
use bevy_ecs::prelude::*;
use bevy_time::{TimePlugin, TimeUpdateStrategy};
use grist::bevy::GristPlugin;
use grist::core::{Mass, SimClock, Velocity};

// ANCHOR: app
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenarios/settle.ron");
    let mut app = App::new();
    app.add_plugins((
        ScheduleRunnerPlugin::run_loop(Duration::ZERO),
        TimePlugin,
        GristPlugin::scenario(scenario)?
            .out_dir("out/bevy_headless")
            .threads(2)
            .steps_per_tick(20),
    ))
    // One fixed tick per frame, whatever the wall clock says: the run is reproducible.
    .insert_resource(TimeUpdateStrategy::FixedTimesteps(1))
    .add_systems(Update, report);
    app.run();
    Ok(())
}
// ANCHOR_END: app

// ANCHOR: system
/// A tool's own system: reads Grist's particles like any other entities.
fn report(
    clock: Res<SimClock>,
    particles: Query<(&Mass, &Velocity)>,
    mut ticks: Local<u32>,
    mut exit: MessageWriter<AppExit>,
) {
    *ticks += 1;
    if ticks.is_multiple_of(10) {
        let kinetic: f64 = particles
            .iter()
            .map(|(m, v)| 0.5 * m.0 * v.0.length_squared())
            .sum();
        println!(
            "tick {:3}  step {:5}  t = {:.4} s  kinetic energy {kinetic:.3e} J",
            *ticks,
            clock.step,
            clock.time()
        );
    }
    if *ticks == 50 {
        exit.write(AppExit::Success);
    }
}
// ANCHOR_END: system
