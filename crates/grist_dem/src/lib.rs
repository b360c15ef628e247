//! Grist DEM: spheres integrated by velocity Verlet, linked-cell neighbour lists, Hertz-Mindlin
//! and Hooke contacts with tangential history, walls, periodicity, gravity and insertion.

pub mod contact;
pub mod gravity;
pub mod grid;
mod huge_pages;
pub mod insert;
pub mod integrate;
pub mod inventory;
pub mod material;
pub mod measure;
pub mod mesh;
mod prefetch;
pub mod remove;
pub mod saved;
pub mod share;
pub mod timestep;
pub mod wall;

use bevy_ecs::prelude::*;
use grist_core::{
    SimError, SimPlugin, SimStartup, SimStep, Simulation, StartupSystems, StepSystems,
};

pub use contact::{ContactConfig, ContactModel, ContactPlugin, ContactState, KernelPath};
pub use gravity::GravityPlugin;
pub use insert::{Insert, PackTarget, ParticleSpec, RadiusDistribution, Region, Template};
pub use inventory::InventoryPlugin;
pub use material::{Material, MaterialId, Materials};
pub use remove::RemovePlugin;
pub use wall::{Axis, Oscillation, Wall, WallShape, Walls};

/// Sub-phases of [`StepSystems::Neighbor`], in order.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NeighborSystems {
    /// Pouring new particles.
    Insert,
    /// Neighbour lists (the contact plugin).
    Lists,
}

/// The DEM base every granular simulation needs: materials, walls, insertion, velocity-Verlet
/// integration, the periodic wrap, wall motion, the timestep check and the non-finite check.
/// Contacts ([`ContactPlugin`]) and gravity ([`GravityPlugin`]) are separate plugins.
#[derive(Clone, Debug, Default)]
pub struct DemPlugin {
    /// Materials by name.
    pub materials: Materials,
    /// Wall primitives.
    pub walls: Vec<Wall>,
    /// Insertion commands, in order.
    pub insert: Vec<Insert>,
}

impl SimPlugin for DemPlugin {
    /// Across processes, every process inserts the same particles at startup and keeps its
    /// own: by brick at the first neighbour build with contacts, by id without
    /// ([`share`]); a `Pour` draws the same particles everywhere and each process spawns its
    /// own; every process holds every wall, mesh walls included.
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        self.materials.validate()?;
        let domain = *sim.world().resource::<grist_core::Domain>();
        for w in &self.walls {
            w.validate()?;
            w.check_periodic(&domain)?;
            if w.material.0 as usize >= self.materials.len() {
                return Err(SimError::config(
                    format!("walls.{}.material", w.id),
                    "unknown material",
                ));
            }
        }
        for (k, i) in self.insert.iter().enumerate() {
            i.validate(k, &self.materials)?;
        }
        let columns = self.walls.iter().map(wall::Wall::history_width).sum();
        insert::memory::check_memory(&self.insert, columns)?;
        let world = sim.world_mut();
        world.insert_resource(self.materials.clone());
        let r_max = (self.insert.iter()).fold(0.0, |m: f64, i| m.max(i.max_radius()));
        let walls = self.walls.iter().cloned().map(|w| w.fit_to_radius(r_max));
        world.insert_resource(Walls(walls.collect()));
        let insertions = insert::Insertions::new(
            self.insert.clone(),
            &mut world.resource_mut::<grist_core::GlobalScalars>(),
        );
        world.insert_resource(insertions);
        world.init_resource::<insert::NextParticleId>();
        world.init_resource::<integrate::DriftLeftNonFinite>();
        sim.save_state("dem", saved::VERSION, saved::DemState)?;
        let world = sim.world_mut();
        world.schedule_scope(SimStep, |_, s| {
            s.configure_sets(
                (NeighborSystems::Insert, NeighborSystems::Lists)
                    .chain()
                    .in_set(StepSystems::Neighbor),
            );
        });
        sim.add_systems_in(
            SimStep,
            StepSystems::InitialIntegrate,
            integrate::initial_integrate,
        )
        .add_systems_in(SimStep, StepSystems::PostIntegrate, wall::move_walls)
        .add_systems_in(
            SimStep,
            NeighborSystems::Insert,
            (share::keep_own_share, insert::pour_particles).chain(),
        )
        .add_systems_in(
            SimStep,
            StepSystems::FinalIntegrate,
            integrate::final_integrate,
        )
        .add_systems_in(
            SimStartup,
            StartupSystems::Insert,
            (insert::insert_initial, share::keep_own_share).chain(),
        )
        .add_systems_in(SimStartup, StartupSystems::Finish, timestep::check_timestep);
        Ok(())
    }
}
