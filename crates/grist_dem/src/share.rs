//! The particles of a decomposed run without contacts (issue 19): every process inserts (or
//! restores) the whole bed, then keeps the particles whose id modulo the process count is its
//! rank and drops the rest.
//!
//! Without contacts no particle acts on another, so nothing needs the particles near each
//! other on one process: a split by id balances the count exactly, never has to migrate, and
//! keeps every per-particle component (a forcing's fluctuation, a group) where it is. A run
//! with contacts splits by bricks instead ([`crate::contact::ranked`]).

use bevy_ecs::prelude::*;
use grist_core::{ParticleId, ranks::Ranks};

use crate::ContactState;

/// Present once this process dropped the particles of the others; a restore removes it, so
/// that a resumed run splits the restored bed at its next step.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct SplitById;

/// Whether the particle `id` belongs to rank `rank` of `size` processes.
#[inline]
pub fn owns(id: u64, rank: usize, size: usize) -> bool {
    id % size as u64 == rank as u64
}

/// Keeps this process's share of the particles (an exclusive system, at the first neighbour
/// phase and after a restore): only in a decomposed run without contacts, once.
pub fn keep_own_share(world: &mut World) {
    if world.contains_resource::<SplitById>() || world.contains_resource::<ContactState>() {
        return;
    }
    let Some(ranks) = world.get_resource::<Ranks>() else {
        return;
    };
    let (rank, size) = (ranks.rank(), ranks.size());
    let mut q = world.query::<(Entity, &ParticleId)>();
    let others: Vec<Entity> = (q.iter(world))
        .filter(|(_, id)| !owns(id.0, rank, size))
        .map(|(e, _)| e)
        .collect();
    for e in others {
        world.despawn(e);
    }
    world.insert_resource(SplitById);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every id has exactly one owner, and the shares differ in size by at most one.
    #[test]
    fn every_id_has_one_owner() {
        for size in 1..=5 {
            let mut counts = vec![0usize; size];
            for id in 0..103u64 {
                let owners: Vec<usize> = (0..size).filter(|&r| owns(id, r, size)).collect();
                assert_eq!(owners.len(), 1, "id {id} on {size} processes");
                counts[owners[0]] += 1;
            }
            let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
            assert!(hi - lo <= 1, "{counts:?}");
        }
    }
}
