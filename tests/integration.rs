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

/// Beads drifting across the faces of a box periodic along x and y come back in at the
/// opposite face: after 1000 steps at constant velocity each lies at `x0 + v·t` wrapped into
/// `[lo, hi)` along x and y to 1e-12 m, and unwrapped along z (not periodic).
#[test]
fn drift_wraps_across_periodic_faces() {
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    let domain = Domain::new(
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(0.05, 0.05, 1.0),
        [true, true, false],
    );
    // Far apart, so that no contact ever changes a velocity; each crosses one face or more.
    let starts = [
        (DVec3::new(0.045, 0.01, 0.0), DVec3::new(2.0, 0.0, 0.3)),
        (DVec3::new(0.005, 0.04, 0.2), DVec3::new(-3.0, 1.5, 0.0)),
        (DVec3::new(0.025, 0.025, -0.2), DVec3::new(0.0, -7.3, -0.4)),
    ];
    let mut sim = Simulation::builder()
        .dt(1e-5)
        .domain(domain)
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Particles(
                (starts.iter())
                    .map(|&(x, v)| ParticleSpec::new(x, 5e-4, bead_id).with_velocity(v))
                    .collect(),
            )],
        })
        .plugin(ContactPlugin::default())
        .build()
        .unwrap();
    sim.run(1000).unwrap();
    let t = 1000.0 * 1e-5;
    for (id, &(x0, v0)) in starts.iter().enumerate() {
        let (x, v, _) = particle(&mut sim, id as u64);
        assert_eq!(v, v0, "bead {id} touched something");
        let mut want = x0 + v0 * t;
        for a in 0..2 {
            want[a] = want[a].rem_euclid(0.05);
        }
        assert!(
            (x - want).abs().max_element() < 1e-12,
            "bead {id}: {x} vs {want}"
        );
        assert!(domain.contains_half_open(x), "bead {id} at {x}");
    }
}
