//! Global scalars of the particle system.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{Mass, Omega, Radius, Velocity};

/// Total kinetic energy `Σ ½·m·v² + ½·I·ω²` with `I = 2/5·m·r²`, J.
pub fn kinetic_energy(world: &mut World) -> f64 {
    world
        .query::<(&Mass, &Radius, &Velocity, &Omega)>()
        .iter(world)
        .map(|(m, r, v, w)| {
            0.5 * m.0 * v.0.length_squared() + 0.5 * m.sphere_inertia(r.0) * w.0.length_squared()
        })
        .sum()
}

/// Total linear momentum `Σ m·v`, kg·m/s.
pub fn momentum(world: &mut World) -> DVec3 {
    world
        .query::<(&Mass, &Velocity)>()
        .iter(world)
        .map(|(m, v)| m.0 * v.0)
        .sum()
}
