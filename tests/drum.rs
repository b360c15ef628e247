//! A rotating drum wall drives a bed by friction.

mod common;

use common::*;
use grist::prelude::*;

/// Mean angular velocity of the bed about the drum axis (y through the origin):
/// `Σ m·(ρ × v)_y / Σ m·|ρ|²`, rad/s.
fn bed_rotation(sim: &mut Simulation) -> f64 {
    let world = sim.world_mut();
    let mut q = world.query::<(&Position, &Velocity, &Mass)>();
    let (mut l, mut i) = (0.0, 0.0);
    for (x, v, m) in q.iter(world) {
        let rho = DVec3::new(x.0.x, 0.0, x.0.z);
        l += m.0 * rho.cross(v.0).y;
        i += m.0 * rho.length_squared();
    }
    l / i
}

fn drum(omega: f64) -> f64 {
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    let r_drum = 1e-2;
    let depth = 6e-3;
    let mut sim = Simulation::builder()
        .dt(5e-6)
        .seed(9)
        .domain(Domain::new(
            DVec3::new(-0.011, 0.0, -0.011),
            DVec3::new(0.011, depth, 0.011),
            [false, true, false],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![
                Wall::cylinder("drum", Axis::Y, DVec3::ZERO, r_drum, true, bead_id)
                    .rotating(DVec3::new(0.0, omega, 0.0)),
            ],
            insert: vec![Insert::Pack {
                region: Region::Cylinder {
                    axis: Axis::Y,
                    center: (0.0, 0.0),
                    radius: 0.0095,
                    lo: 0.0,
                    hi: depth,
                },
                target: PackTarget::Count(400),
                template: Template::new(RadiusDistribution::Constant(5e-4), bead_id),
                max_attempts: 1000,
            }],
        })
        .plugin(ContactPlugin::default())
        .plugin(earth_gravity())
        .build()
        .unwrap();
    // Spin up for 0.1 s, then average over 0.4 s: a thin bed slumps (rises with the drum,
    // then avalanches back), so only the time average is meaningful.
    sim.run(20_000).unwrap();
    let mut sum = 0.0;
    for _ in 0..160 {
        sim.run(500).unwrap();
        sum += bed_rotation(&mut sim);
    }
    sum / 160.0
}

/// A drum turning at ±3 rad/s about y sets its bed rotating in the same sense: the time
/// average of the bed's mean angular velocity has the drum's sign and at least a fifth of its
/// magnitude.
#[test]
fn rotating_drum_drives_bed_in_its_sense() {
    for omega in [3.0, -3.0] {
        let w = drum(omega);
        eprintln!("drum {omega} rad/s: bed mean angular velocity {w:.3} rad/s");
        assert!(
            w * omega > 0.0 && w.abs() > omega.abs() / 5.0,
            "drum {omega}: bed {w}"
        );
    }
}
