//! Global scalars of the particle system.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{Mass, Omega, Radius, Velocity, exact_sum::ExactSum, ranks::Ranks};

/// Total kinetic energy `Σ ½·m·v² + ½·I·ω²` with `I = 2/5·m·r²`, J: summed exactly
/// ([`ExactSum`]), so the same bits in any order and, in a decomposed run, over every
/// process's particles on any number of processes.
pub fn kinetic_energy(world: &mut World) -> f64 {
    let mut sum = ExactSum::default();
    for (m, r, v, w) in world
        .query::<(&Mass, &Radius, &Velocity, &Omega)>()
        .iter(world)
    {
        sum.add(
            0.5 * m.0 * v.0.length_squared() + 0.5 * m.sphere_inertia(r.0) * w.0.length_squared(),
        );
    }
    match world.get_resource::<Ranks>() {
        Some(ranks) => ranks.sum_exact(&sum).value(),
        None => sum.value(),
    }
}

/// Total linear momentum `Σ m·v`, kg·m/s.
pub fn momentum(world: &mut World) -> DVec3 {
    world
        .query::<(&Mass, &Velocity)>()
        .iter(world)
        .map(|(m, v)| m.0 * v.0)
        .sum()
}
