//! Uniform gravity, a body force `f += m·g` in the post-force phase.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{
    Force, Mass, SimError, SimPlugin, SimStep, Simulation, StartupSystems, StepSystems, Threads,
};

/// Gravitational acceleration, m/s².
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Gravity(pub DVec3);

/// Adds uniform gravity `g` (m/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GravityPlugin {
    /// Acceleration, m/s² (Earth: `(0, 0, -9.81)` with z up).
    pub g: DVec3,
}

impl GravityPlugin {
    /// Checks that `g` is finite; the error names `<at>.g`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        if self.g.is_finite() {
            Ok(())
        } else {
            Err(SimError::config(format!("{at}.g"), "must be finite m/s²"))
        }
    }
}

impl SimPlugin for GravityPlugin {
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        self.validate("gravity")?;
        sim.world_mut().insert_resource(Gravity(self.g));
        sim.add_systems_in(SimStep, StepSystems::PostForce, apply_gravity)
            .add_systems_in(
                grist_core::SimStartup,
                StartupSystems::PostForce,
                apply_gravity,
            );
        Ok(())
    }
}

/// Adds `m·g` to every particle's force (in parallel only for very large systems, see
/// [`Threads::parallel_pass`]).
pub fn apply_gravity(
    mut particles: Query<(&mut Force, &Mass)>,
    g: Res<Gravity>,
    threads: Res<Threads>,
) {
    let g = g.0;
    let add = |(mut f, m): (Mut<Force>, &Mass)| crate::integrate::unmarked(&mut f).0 += m.0 * g;
    if !threads.parallel_pass(particles.iter().len()) {
        particles.iter_mut().for_each(add);
    } else {
        particles.par_iter_mut().for_each(add);
    }
}
