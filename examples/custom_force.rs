//! Writes a custom system, a linear drag force placed in the post-force phase.
//!
//! It extends Grist with a plugin of your own: a linear drag force `f = -c·v` that runs in the
//! post-force phase, then checks it against the analytic terminal velocity `m·g/c`.

use bevy_ecs::prelude::{Query, Res, Resource};
use grist::prelude::*;

// ANCHOR: plugin
/// Linear drag: `f = -c·v`, with `c` in kg/s.
#[derive(Resource, Clone, Copy)]
struct LinearDrag {
    c: f64,
}

/// Adds [`LinearDrag`] to the post-force phase, after the post-force systems of every plugin
/// added before it (gravity here).
struct LinearDragPlugin(LinearDrag);

impl SimPlugin for LinearDragPlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        if !(self.0.c.is_finite() && self.0.c >= 0.0) {
            return Err(SimError::config("drag.c", "must be >= 0 kg/s"));
        }
        sim.world_mut().insert_resource(self.0);
        sim.add_systems_in(SimStep, StepSystems::PostForce, apply_drag);
        Ok(())
    }
}

/// The system: one pass over the particles' velocity and force.
fn apply_drag(mut particles: Query<(&Velocity, &mut Force)>, drag: Res<LinearDrag>) {
    for (v, mut f) in &mut particles {
        f.0 -= drag.c * v.0;
    }
}
// ANCHOR_END: plugin

/// Runs the example (also called by `tests/examples.rs`).
pub fn main() -> anyhow::Result<()> {
    let mut materials = Materials::default();
    let glass = materials.add(
        "glass",
        Material {
            density: 2500.0,
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            restitution: 0.5,
            friction: 0.5,
            rolling_friction: 0.0,
        },
    );
    let radius = 5e-4;
    let c = 1e-4; // kg/s
    // ANCHOR: use
    let mut sim = Simulation::builder()
        .dt(1e-5)
        .domain(Domain::new(
            DVec3::splat(-1.0),
            DVec3::splat(1.0),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(vec![ParticleSpec::new(
                DVec3::ZERO,
                radius,
                glass,
            )])],
        })
        .plugin(GravityPlugin {
            g: DVec3::new(0.0, 0.0, -9.81),
        })
        .plugin(LinearDragPlugin(LinearDrag { c }))
        .build()?;
    sim.run(20_000)?; // 0.2 s, about 15 relaxation times m/c
    // ANCHOR_END: use
    let v = {
        let world = sim.world_mut();
        let mut q = world.query::<&Velocity>();
        q.iter(world).next().map(|v| v.0.z).unwrap_or_default()
    };
    let m = Mass::sphere(radius, 2500.0).0;
    let terminal = -m * 9.81 / c;
    println!("velocity {v:.6} m/s, terminal m·g/c = {terminal:.6} m/s");
    anyhow::ensure!(
        (v - terminal).abs() < 1e-3 * terminal.abs(),
        "not at terminal velocity"
    );
    Ok(())
}
