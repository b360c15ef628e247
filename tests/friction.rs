//! Sliding friction and rolling.

mod common;

use common::*;
use grist::prelude::*;

// ANCHOR: sliding
/// A sphere launched sliding without spin on a plane with friction ends rolling without slip
/// at 5/7 of its launch speed (solid sphere, I = 2/5·m·r²), within 2 %.
#[test]
fn sliding_sphere_ends_rolling_at_five_sevenths() {
    let r = 5e-4;
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    let mut sim = Simulation::builder()
        .dt(2e-6)
        .domain(Domain::new(
            DVec3::new(-0.5, -0.01, 0.0),
            DVec3::new(0.5, 0.01, 0.01),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead_id)],
            insert: vec![Insert::Particles(vec![ParticleSpec::new(
                DVec3::new(0.0, 0.0, r),
                r,
                bead_id,
            )])],
        })
        .plugin(ContactPlugin::default())
        .plugin(earth_gravity())
        .build()
        .unwrap();
    // Let it come to rest on the plane, then launch it.
    sim.run(20_000).unwrap();
    let v0 = 0.2;
    {
        let world = sim.world_mut();
        let mut q = world.query::<(&mut Velocity, &mut Omega)>();
        for (mut v, mut w) in q.iter_mut(world) {
            v.0 = DVec3::new(v0, 0.0, 0.0);
            w.0 = DVec3::ZERO;
        }
    }
    // Sliding lasts 2·v0/(7·μ·g) = 0.0117 s; run 0.06 s.
    sim.run(30_000).unwrap();
    let (_, v, w) = particle(&mut sim, 0);
    let ratio = v.x / v0;
    eprintln!("final/initial speed {ratio:.5} (5/7 = {:.5})", 5.0 / 7.0);
    assert!(rel(ratio, 5.0 / 7.0) < 0.02, "final/initial speed {ratio}");
    // Rolling without slip: contact point at rest, v = -ω × (−r·z) → v_x = ω_y·r.
    let slip = v.x - w.y * r;
    assert!(slip.abs() < 0.01 * v.x, "slip velocity {slip}");
}
// ANCHOR_END: sliding
