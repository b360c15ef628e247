//! Whole-state snapshots of the simulation on an App's world, for tools that scrub in time.

use bevy_ecs::world::World;
use grist_core::SimError;
use grist_scenario::restart::{self, WorldState};

/// Everything a restart file holds about the world (particles, clock, scalars and every
/// plugin's saved state: contact histories, walls as moved, averages, forcing, recorders),
/// kept in memory.
/// Restoring it continues exactly as the run did from that step.
#[derive(Clone, Debug)]
pub struct Snapshot(pub WorldState);

impl Snapshot {
    /// The current state of the simulation on `world`; an error when a plugin cannot save
    /// its state.
    pub fn take(world: &mut World) -> Result<Self, SimError> {
        restart::capture(world).map(Self)
    }

    /// The completed steps at which the snapshot was taken.
    pub fn step(&self) -> u64 {
        self.0.step
    }

    /// Puts `world` back to this state; refused (nothing changed) when the snapshot does not
    /// fit the world's systems.
    pub fn restore(&self, world: &mut World) -> Result<(), SimError> {
        restart::restore(world, &self.0)
    }
}
