//! What a simulation holds, counted and hashed: its particles (of this process, or of every
//! process of a decomposed run) and the hash of their state, the bits runs are compared by.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::components::{Omega, ParticleId, Position, Velocity};
use crate::ranks::Ranks;

/// FNV-1a hash of every particle's id, position, velocity and angular velocity bits in
/// `world`, in id order: equal hashes mean bit-identical states.
pub fn state_hash(world: &mut World) -> u64 {
    let mut rows: Vec<(u64, DVec3, DVec3, DVec3)> = world
        .query::<(&ParticleId, &Position, &Velocity, &Omega)>()
        .iter(world)
        .map(|(id, x, v, w)| (id.0, x.0, v.0, w.0))
        .collect();
    if let Some(ranks) = world.get_resource::<Ranks>() {
        rows = gather_rows(ranks, &rows);
    }
    rows.sort_by_key(|r| r.0);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bits: u64| {
        for b in bits.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for (id, x, v, w) in rows {
        eat(id);
        for q in [x, v, w] {
            eat(q.x.to_bits());
            eat(q.y.to_bits());
            eat(q.z.to_bits());
        }
    }
    h
}

/// The number of particles in `world`, of this process only in a decomposed run.
pub fn local_particle_count(world: &mut World) -> usize {
    world.query::<&ParticleId>().iter(world).count()
}

/// The number of particles in `world`, of every process in a decomposed run (a collective).
pub fn particle_count(world: &mut World) -> usize {
    let n = local_particle_count(world);
    match world.get_resource::<Ranks>() {
        Some(ranks) => ranks.sum_u64(n as u64) as usize,
        None => n,
    }
}

/// Every process's `(id, position, velocity, angular velocity)` rows, on every process.
fn gather_rows(
    ranks: &Ranks,
    rows: &[(u64, DVec3, DVec3, DVec3)],
) -> Vec<(u64, DVec3, DVec3, DVec3)> {
    let words: Vec<u64> = (rows.iter())
        .flat_map(|(id, x, v, w)| {
            let f = [x, v, w].map(|q| q.to_array().map(f64::to_bits));
            std::iter::once(*id).chain(f.into_iter().flatten())
        })
        .collect();
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    let vec3 = |w: &[u64]| {
        DVec3::new(
            f64::from_bits(w[0]),
            f64::from_bits(w[1]),
            f64::from_bits(w[2]),
        )
    };
    (ranks.all_gather(&bytes).iter())
        .flat_map(|b| {
            crate::ranks::words_of(b)
                .chunks_exact(10)
                .map(|w| (w[0], vec3(&w[1..4]), vec3(&w[4..7]), vec3(&w[7..10])))
                .collect::<Vec<_>>()
        })
        .collect()
}
