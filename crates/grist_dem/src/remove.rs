//! An outlet: the particles whose centre enters a region are deleted (LIGGGHTS' atoms lost
//! through a fixed boundary, MercuryDPM's `DeletionBoundary`), counted and weighed.
//!
//! The removal runs in the neighbour phase, before the lists are built, so that the rebuild
//! the changed count asks for happens in the same step. The count (`<id>.count`) and the mass
//! (`<id>.mass`, kg) removed so far are global scalars for `thermo.csv`, and a restart file
//! keeps them. The mass is summed in particle-id order: the same bits on any number of threads
//! and after a restart. In a decomposed run each process deletes its own particles and every
//! process adds every process's removals, gathered, in id order: the same tally everywhere
//! and on any number of processes.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{
    GlobalScalars, Mass, ParticleId, Position, Region, SaveState, SimError, SimPlugin, SimStep,
    Simulation, ranks::Ranks, saved::Unfit,
};

use crate::NeighborSystems;

/// Deletes the particles whose centre lies in `region` (neighbour phase, every step).
#[derive(Clone, Debug, PartialEq)]
pub struct RemovePlugin {
    /// Identifier: the prefix of the scalars `<id>.count` and `<id>.mass`.
    pub id: String,
    /// Where particles are removed.
    pub region: Region,
}

/// What one outlet has removed so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Removed {
    /// Particles removed.
    pub count: u64,
    /// Their mass, kg.
    pub mass: f64,
}

/// The outlets, in plugin order: each one's region, tally and scalar indices.
#[derive(Resource, Clone, Debug, Default)]
struct Outlets(Vec<(Region, Removed, [usize; 2])>);

impl SimPlugin for RemovePlugin {
    /// Across processes: each deletes its own, every one adds all removals in id order.
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let at = sim.at();
        self.region.validate(&format!("{at}.region"))?;
        let world = sim.world_mut();
        let mut scalars = world.resource_mut::<GlobalScalars>();
        let ids = [
            scalars.register(format!("{}.count", self.id)),
            scalars.register(format!("{}.mass", self.id)),
        ];
        let mut outlets = world.get_resource_or_init::<Outlets>();
        let k = outlets.0.len();
        outlets
            .0
            .push((self.region.clone(), Removed::default(), ids));
        sim.save_state(self.id.clone(), 1, OutletState(k))?;
        sim.add_systems_in(
            SimStep,
            NeighborSystems::Insert,
            move |world: &mut World| {
                remove_in(world, k);
            },
        );
        Ok(())
    }
}

/// Deletes the particles of outlet `k`'s region and publishes its tally.
fn remove_in(world: &mut World, k: usize) {
    let region = world.resource::<Outlets>().0[k].0.clone();
    let mut q = world.query::<(Entity, &ParticleId, &Position, &Mass)>();
    let mut in_region: Vec<(Entity, u64, DVec3, f64)> = (q.iter(world))
        .filter(|(.., x, _)| region.contains(x.0))
        .map(|(e, id, x, m)| (e, id.0, x.0, m.0))
        .collect();
    // Deleted in id order, whatever the order of the query.
    in_region.sort_unstable_by_key(|g| g.1);
    let mut gone: Vec<(u64, f64)> = (in_region.iter())
        .filter(|&&(_, id, x, _)| crate::contact::ranked::answers_for(world, x, id))
        .map(|&(_, id, _, m)| (id, m))
        .collect();
    for &(e, ..) in &in_region {
        world.despawn(e);
    }
    if let Some(ranks) = world.get_resource::<Ranks>() {
        gone = every_process(ranks, &gone);
        gone.sort_unstable_by_key(|g| g.0);
    }
    let mut outlets = world.resource_mut::<Outlets>();
    let (_, tally, ids) = &mut outlets.0[k];
    for &(_, m) in &gone {
        tally.count += 1;
        tally.mass += m;
    }
    let (ids, tally) = (*ids, *tally);
    let mut scalars = world.resource_mut::<GlobalScalars>();
    scalars.set(ids[0], tally.count as f64);
    scalars.set(ids[1], tally.mass);
}

/// Every process's removals `(id, mass in kg)` (a collective).
fn every_process(ranks: &Ranks, mine: &[(u64, f64)]) -> Vec<(u64, f64)> {
    let words: Vec<u64> = mine.iter().flat_map(|&(id, m)| [id, m.to_bits()]).collect();
    (ranks.gather_words(&words).iter())
        .flat_map(|w| w.chunks_exact(2).map(|c| (c[0], f64::from_bits(c[1]))))
        .collect()
}

/// The [`SaveState`] of outlet `k`: its tally.
struct OutletState(usize);

impl SaveState for OutletState {
    type Saved = Removed;

    fn save(&self, world: &mut World) -> Result<Removed, Unfit> {
        Ok(world.resource::<Outlets>().0[self.0].1)
    }

    fn restore(&self, world: &mut World, saved: Removed) -> Result<(), SimError> {
        let mut outlets = world.resource_mut::<Outlets>();
        let (_, tally, ids) = &mut outlets.0[self.0];
        *tally = saved;
        let ids = *ids;
        let mut scalars = world.resource_mut::<GlobalScalars>();
        scalars.set(ids[0], saved.count as f64);
        scalars.set(ids[1], saved.mass);
        Ok(())
    }
}
