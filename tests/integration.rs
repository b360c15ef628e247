//! Velocity Verlet against analytic motion.

mod common;

use common::*;
use grist::prelude::*;

/// Free fall under gravity: velocity Verlet is exact for a constant force, so after 1000 steps
/// position and velocity match `x0 + v0·t + ½·g·t²` and `v0 + g·t` to 1e-9 relative.
#[test]
fn free_fall_matches_analytic_to_1e9() {
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    let g = DVec3::new(0.3, -0.2, -9.81);
    let x0 = DVec3::new(0.1, 0.2, 0.5);
    let v0 = DVec3::new(0.5, -0.25, 2.0);
    let dt = 1e-5;
    let mut sim = Simulation::builder()
        .dt(dt)
        .domain(Domain::new(
            DVec3::splat(-10.0),
            DVec3::splat(10.0),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Particles(vec![
                ParticleSpec::new(x0, 5e-4, bead_id).with_velocity(v0),
            ])],
        })
        .plugin(ContactPlugin::default())
        .plugin(GravityPlugin { g })
        .build()
        .unwrap();
    sim.run(1000).unwrap();
    let t = 1000.0 * dt;
    let (x, v, _) = particle(&mut sim, 0);
    let x_exact = x0 + v0 * t + 0.5 * g * t * t;
    let v_exact = v0 + g * t;
    assert!(
        (x - x_exact).length() / x_exact.length() < 1e-9,
        "x {x} vs {x_exact}"
    );
    assert!(
        (v - v_exact).length() / v_exact.length() < 1e-9,
        "v {v} vs {v_exact}"
    );
}

/// A torque-free spinning sphere keeps its angular velocity exactly.
#[test]
fn free_rotation_is_conserved() {
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    let w0 = DVec3::new(3.0, -1.0, 2.0);
    let mut sim = Simulation::builder()
        .dt(1e-5)
        .domain(Domain::new(
            DVec3::splat(-1.0),
            DVec3::splat(1.0),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Particles(vec![
                ParticleSpec::new(DVec3::ZERO, 5e-4, bead_id).with_omega(w0),
            ])],
        })
        .build()
        .unwrap();
    sim.run(100).unwrap();
    assert_eq!(particle(&mut sim, 0).2, w0);
}
