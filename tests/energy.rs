//! Energy conservation of an elastic, frictionless gas.

mod common;

use common::*;
use grist::prelude::*;

/// An elastic (e = 1), frictionless gas in a fully periodic box: kinetic energy plus the
/// elastic energy held in open contacts drifts less than 1e-4 (relative) over 10,000 steps.
#[test]
fn elastic_gas_conserves_energy() {
    let (mats, bead_id) = materials(bead(1.0, 0.0));
    let l = 8e-3;
    let mut sim = Simulation::builder()
        .dt(1e-6)
        .seed(11)
        .domain(Domain::new(DVec3::ZERO, DVec3::splat(l), [true; 3]))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Pack {
                region: Region::Box {
                    lo: DVec3::ZERO,
                    hi: DVec3::splat(l),
                },
                target: PackTarget::VolumeFraction(0.25),
                template: Template::new(RadiusDistribution::Uniform(3e-4, 5e-4), bead_id),
                max_attempts: 1000,
            }],
        })
        .plugin(ContactPlugin::default())
        .build()
        .unwrap();
    // Random velocities, zero total momentum.
    {
        let world = sim.world_mut();
        let mut q = world.query::<(&ParticleId, &mut Velocity)>();
        for (id, mut v) in q.iter_mut(world) {
            let mut rng = CounterRng::new(5, id.0, 0, RngStream::User);
            v.0 = DVec3::new(
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
            ) * 2.0;
        }
    }
    let energy = |sim: &mut Simulation| {
        grist::dem::measure::kinetic_energy(sim.world_mut())
            + grist::dem::contact::contact_elastic_energy(sim.world())
    };
    sim.step().unwrap();
    let e0 = energy(&mut sim);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        sim.run(100).unwrap();
        worst = worst.max(rel(energy(&mut sim), e0));
    }
    let n = sim.particle_count();
    eprintln!("{n} particles, relative energy drift {worst:e}");
    assert!(n > 300, "gas of {n} particles");
    assert!(worst < 1e-4, "relative energy drift {worst:e}");
}
