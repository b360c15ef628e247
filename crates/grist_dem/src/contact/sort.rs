//! The particles' storage kept in the neighbour list's slot order, like LAMMPS' `atom_modify
//! sort`: after a neighbour build, at most every [`ContactConfig::sort_every`] steps, the
//! particle entities are moved into fresh tables in slot order when their order has drifted
//! from it. The passes over the entities (the integration, the gather of positions into the
//! slots and the scatter of the forces back) then walk both in the same order, a stream
//! instead of a random access per particle. Sorting moves no value and changes no bit: the
//! slot order is by cell and id, never by storage order.
//!
//! Bevy has no call to reorder a table. Inserting a component moves an entity to the end of
//! the table of its archetype with that component, and removing it moves it back; so a sort
//! first brings every particle to one side (with or without [`SlotOrdered`]), then moves each,
//! in slot order, to the other side, whose tables are then empty.

use bevy_ecs::entity::Entity;
use bevy_ecs::prelude::*;
use grist_core::SimClock;

use super::{ContactConfig, ContactSlot, ContactState};

/// Tags the particles on one side of the last sort (zero-sized: it moves entities between
/// tables and carries nothing).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct SlotOrdered;

/// Where the sorting stands: which side the particles are on, and the build and step it last
/// looked at the order.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub(crate) struct StorageOrder {
    /// Whether the particles sorted last carry [`SlotOrdered`].
    tagged: bool,
    /// The neighbour build the order was last looked at after.
    build: Option<u64>,
    /// The step the order was last looked at.
    step: Option<u64>,
}

/// A sort is worth its cost when more than this fraction of the particles are stored after a
/// particle other than their slot predecessor (a random order: all of them).
pub(crate) const DRIFT: f64 = 0.25;

/// After a neighbour build, when [`ContactConfig::sort_every`] steps have passed since the
/// order was last looked at, and the entity order has drifted from the slot order by more than
/// a quarter (`DRIFT`): moves the particle entities into slot order.
pub fn sort_particles(world: &mut World) {
    let every = world.resource::<ContactConfig>().sort_every;
    let step = world.resource::<SimClock>().step;
    let builds = world.resource::<ContactState>().builds;
    let mut order = *world.get_resource_or_init::<StorageOrder>();
    let due = every > 0
        && order.build != Some(builds)
        && order.step.is_none_or(|s| step >= s.saturating_add(every));
    if !due {
        return;
    }
    order.build = Some(builds);
    order.step = Some(step);
    if drift(world) > DRIFT {
        let entities: Vec<Entity> = (world.resource::<ContactState>().entities.iter())
            .copied()
            .filter(|&e| e != Entity::PLACEHOLDER)
            .collect();
        if order.tagged {
            move_all_from::<true>(world, &entities);
        } else {
            move_all_from::<false>(world, &entities);
        }
        order.tagged = !order.tagged;
    }
    world.insert_resource(order);
}

/// The fraction of particles stored after one that is not their slot predecessor.
fn drift(world: &mut World) -> f64 {
    let mut query = world.query::<&ContactSlot>();
    let (mut breaks, mut count, mut last) = (0usize, 0usize, None::<u32>);
    for slot in query.iter(world) {
        breaks += usize::from(last.is_none_or(|l| l.wrapping_add(1) != slot.0));
        count += 1;
        last = Some(slot.0);
    }
    breaks as f64 / count.max(1) as f64
}

/// Moves every particle to the side `FROM_TAGGED` names (the particles spawned since the
/// last sort are on the other), then each of `entities`, in their order, off it into the
/// other side's tables, which are then empty.
fn move_all_from<const FROM_TAGGED: bool>(world: &mut World, entities: &[Entity]) {
    let strays: Vec<Entity> = if FROM_TAGGED {
        let mut q = world.query_filtered::<Entity, (With<ContactSlot>, Without<SlotOrdered>)>();
        q.iter(world).collect()
    } else {
        let mut q = world.query_filtered::<Entity, (With<ContactSlot>, With<SlotOrdered>)>();
        q.iter(world).collect()
    };
    if FROM_TAGGED {
        world.insert_batch(strays.into_iter().map(|e| (e, SlotOrdered)));
        for &e in entities {
            if let Ok(mut particle) = world.get_entity_mut(e) {
                particle.remove::<SlotOrdered>();
            }
        }
    } else {
        for e in strays {
            world.entity_mut(e).remove::<SlotOrdered>();
        }
        let live = entities.iter().filter(|&&e| world.get_entity(e).is_ok());
        let batch: Vec<(Entity, SlotOrdered)> = live.map(|&e| (e, SlotOrdered)).collect();
        world.insert_batch(batch);
    }
}
