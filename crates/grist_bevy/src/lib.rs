//! Grist inside a `bevy_app` [`App`](bevy_app::App): the simulation lives on the App's world
//! (particles are the App's entities, Grist's resources the App's resources) and a host
//! schedule steps it.
//!
//! ```no_run
//! use bevy_app::App;
//! use grist_bevy::GristPlugin;
//!
//! let mut app = App::new();
//! app.add_plugins(bevy_time::TimePlugin);
//! app.add_plugins(GristPlugin::scenario("assets/scenarios/settle.ron")?.steps_per_tick(10));
//! app.update();
//! # Ok::<(), grist_scenario::ScenarioError>(())
//! ```
//!
//! By default [`GristPlugin`] adds a driver to `FixedUpdate` (which needs `bevy_time`'s
//! `TimePlugin`) that runs [`SimStep`](grist_core::SimStep) `steps_per_tick` times per run of
//! that schedule; [`GristDriver`] pauses it or changes the rate at run time.
//! [`GristPlugin::without_driver`] leaves stepping to the tool: [`step`] advances one step,
//! [`Snapshot`] saves and restores the whole state for scrubbing.

mod plugin;
mod snapshot;

pub use plugin::{BuildError, GristDriver, GristPlugin, GristSystems, drive};
pub use snapshot::Snapshot;

use bevy_ecs::world::World;
use grist_core::SimError;

/// Advances the simulation on `world` by one timestep; the first error stops it for good.
pub fn step(world: &mut World) -> Result<(), SimError> {
    grist_core::step_world(world)
}

/// The error that stopped the simulation on `world` (a failed build, a non-finite value), if
/// any.
pub fn error(world: &World) -> Option<&SimError> {
    world
        .get_resource::<grist_core::SimStatus>()
        .and_then(|s| s.error.as_ref())
}
