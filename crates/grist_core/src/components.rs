//! Per-particle components. Every particle is an entity carrying all of these; they are the
//! source of truth that dense working copies (contact buffers, cell bins) are made from.
//!
//! The DEM step writes [`Position`], [`Velocity`], [`Omega`], [`Force`] and [`Torque`]
//! without marking them changed (Bevy's change detection): its kicks, drift and forces reach
//! every particle on every step, so `Changed<Position>` would select all of them, and the
//! marks cost ~3 ns of a ~160 ns particle-step. A system of yours that writes them is seen
//! by change detection as usual; nothing in Grist reads the marks.

use bevy_ecs::component::Component;
use glam::DVec3;

/// Centre position of a sphere, m.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Position(pub DVec3);

/// Translational velocity, m/s.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Velocity(pub DVec3);

/// Angular velocity, rad/s.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Omega(pub DVec3);

/// Total force acting on the particle during the current step, N.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Force(pub DVec3);

/// Total torque about the particle centre during the current step, N·m.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Torque(pub DVec3);

/// Sphere radius, m.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Radius(pub f64);

/// Particle mass `m = ρ·4/3·π·r³`, kg. The moment of inertia of a solid sphere is `2/5·m·r²`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Mass(pub f64);

impl Mass {
    /// Mass of a solid sphere of radius `r` (m) and density `rho` (kg/m³).
    pub fn sphere(radius: f64, density: f64) -> Self {
        Self(density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3))
    }

    /// Moment of inertia `2/5·m·r²` of a solid sphere of this mass and radius `r`, kg·m².
    pub fn sphere_inertia(self, radius: f64) -> f64 {
        0.4 * self.0 * radius * radius
    }
}

/// Stable integer identity of a particle; never changes and never gets reused within a run.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ParticleId(pub u64);

/// Optional group tag (for example "red" or "tracer"), an index into the group names a
/// scenario declares. `Group(0)` is the default group "all".
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Group(pub u16);
