//! What the DEM saves in a restart file (section `dem`): each particle's material and contact
//! slot, the contact working set whole (slot order, neighbour list with the positions of its
//! build, tangential histories, build count), so that a resumed run rebuilds on the same
//! steps and sums its forces in the same order; the walls as moved; the pour progress and the
//! next particle id.

use std::collections::HashMap;

use bevy_ecs::{entity::Entity, world::World};
use grist_core::{Domain, ParticleId, SaveState, SimError, Threads, ranks::Ranks, saved::Unfit};
use serde::{Deserialize, Serialize};

use crate::{
    ContactState, MaterialId, Materials, Walls,
    contact::ContactSlot,
    insert::{Insertions, NextParticleId},
};

/// The layout version of the `dem` section.
pub const VERSION: u32 = 1;

/// The `dem` section.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DemSaved {
    /// `(particle id, material, contact slot)`, in id order.
    particles: Vec<(u64, u16, u32)>,
    /// The contact working set, when there are contacts.
    contacts: Option<ContactState>,
    /// The walls, as moved so far.
    walls: Walls,
    /// Pour progress per insertion command.
    poured: Vec<u64>,
    /// The next unused particle id.
    next_id: u64,
}

/// The `dem` section of a decomposed run: the whole bed's contact set (one process's, as
/// [`crate::contact::whole_state`] gathers it) and every particle in id order with its slot
/// there (a collective).
fn save_whole(world: &mut World, ranks: &Ranks) -> Result<DemSaved, Unfit> {
    let domain = *world.resource::<Domain>();
    let threads = *world.resource::<Threads>();
    let contacts = match world.get_resource::<ContactState>() {
        Some(state) => {
            let skin = world.resource::<crate::ContactConfig>().skin;
            let whole = crate::contact::whole_state(state, ranks, &domain, skin, threads)
                .map_err(|e| Unfit(e.to_string()))?;
            Some(whole)
        }
        None => None,
    };
    let mut q = world.query::<(&ParticleId, &MaterialId)>();
    let mine: Vec<u8> = (q.iter(world))
        .flat_map(|(id, m)| [id.0, u64::from(m.0)])
        .flat_map(u64::to_le_bytes)
        .collect();
    let mut slot_of: HashMap<u64, u32> = HashMap::new();
    if let Some(c) = &contacts {
        slot_of.extend(c.ids.iter().copied().zip(0..));
    }
    let mut particles: Vec<(u64, u16, u32)> = (ranks.all_gather(&mine).iter())
        .flat_map(|b| grist_core::ranks::words_of(b))
        .collect::<Vec<u64>>()
        .chunks_exact(2)
        .map(|w| {
            (
                w[0],
                w[1] as u16,
                slot_of.get(&w[0]).copied().unwrap_or(ContactSlot::NEW.0),
            )
        })
        .collect();
    particles.sort_unstable_by_key(|p| p.0);
    Ok(DemSaved {
        particles,
        contacts,
        walls: world.resource::<Walls>().clone(),
        poured: world.resource::<Insertions>().poured.clone(),
        next_id: world.resource::<NextParticleId>().0,
    })
}

/// The [`SaveState`] of the DEM plugin.
pub(crate) struct DemState;

impl SaveState for DemState {
    type Saved = DemSaved;

    fn save(&self, world: &mut World) -> Result<DemSaved, Unfit> {
        if let Some(ranks) = world.get_resource::<Ranks>().cloned() {
            return save_whole(world, &ranks);
        }
        let mut q = world.query::<(&ParticleId, &MaterialId, &ContactSlot)>();
        let mut particles: Vec<(u64, u16, u32)> =
            q.iter(world).map(|(id, m, s)| (id.0, m.0, s.0)).collect();
        // In id order: the file does not depend on how the entities are stored, which the
        // contact plugin's sorting changes.
        particles.sort_unstable_by_key(|p| p.0);
        Ok(DemSaved {
            particles,
            contacts: (world.get_resource::<ContactState>()).map(ContactState::with_forces_written),
            walls: world.resource::<Walls>().clone(),
            poured: world.resource::<Insertions>().poured.clone(),
            next_id: world.resource::<NextParticleId>().0,
        })
    }

    fn check(&self, world: &mut World, s: &DemSaved) -> Result<(), Unfit> {
        if let Some(c) = &s.contacts {
            c.check_consistency()?;
            let n = c.len();
            let slots = s.particles.iter().map(|p| p.2);
            if s.particles.len() != n && slots.clone().all(|k| k != ContactSlot::NEW.0) {
                return Err(
                    format!("{} particles for {n} contact slots", s.particles.len()).into(),
                );
            }
            if slots
                .clone()
                .any(|k| k != ContactSlot::NEW.0 && k as usize >= n)
            {
                return Err("a particle slot beyond the contact slots".into());
            }
        }
        let walls = &world.resource::<Walls>().0;
        if s.walls.0.len() != walls.len() {
            return Err("another number of walls than the scenario's".into());
        }
        let kind = |w: &crate::wall::Wall| std::mem::discriminant(&w.shape);
        if let Some(k) = (s.walls.0.iter().zip(walls)).position(|(a, b)| kind(a) != kind(b)) {
            return Err(format!("wall {k} of another shape than the scenario's").into());
        }
        if s.poured.len() != world.resource::<Insertions>().poured.len() {
            return Err("another number of insertion commands than the scenario's".into());
        }
        let materials = world.resource::<Materials>().len();
        if s.particles.iter().any(|p| p.1 as usize >= materials) {
            return Err("a particle of a material the scenario does not define".into());
        }
        Ok(())
    }

    fn restore(&self, world: &mut World, s: DemSaved) -> Result<(), SimError> {
        let saved: HashMap<u64, (u16, u32)> =
            s.particles.iter().map(|&(id, m, k)| (id, (m, k))).collect();
        // In table order, so that the particles keep their order when they move tables.
        let mut q = world.query::<(Entity, &ParticleId)>();
        let particles: Vec<(Entity, u64)> = q.iter(world).map(|(e, id)| (e, id.0)).collect();
        let mut by_slot = Vec::with_capacity(particles.len());
        for (e, id) in particles {
            let Some(&(m, k)) = saved.get(&id) else {
                return Err(SimError::config(
                    "restart",
                    format!("particle {id} has no material in the restart file"),
                ));
            };
            world.entity_mut(e).insert((MaterialId(m), ContactSlot(k)));
            by_slot.push((k, e));
        }
        if let Some(mut c) = s.contacts {
            let mut entities = vec![Entity::PLACEHOLDER; c.len()];
            for (k, e) in by_slot {
                if let Some(x) = entities.get_mut(k as usize) {
                    *x = e;
                }
            }
            c.set_entities(entities);
            world.insert_resource(c);
        }
        // A decomposed run makes its own part of the restored set at its next step.
        world.remove_resource::<crate::contact::ranked::Halo>();
        world.insert_resource(crate::contact::ranked::RestoredBricks::default());
        world.remove_resource::<crate::share::SplitById>();
        let walls = s.walls.keep_geometry_of(world.resource::<Walls>());
        world.insert_resource(walls);
        world.resource_mut::<Insertions>().poured = s.poured;
        world.insert_resource(NextParticleId(s.next_id));
        Ok(())
    }
}
