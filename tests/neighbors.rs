//! Neighbour lists against brute force.

mod common;

use common::*;
use grist::prelude::*;
use proptest::prelude::*;

fn brute_force(sim: &mut Simulation) -> Vec<(u64, u64)> {
    let domain = *sim.world().resource::<Domain>();
    let world = sim.world_mut();
    let mut q = world.query::<(&ParticleId, &Position, &Radius)>();
    let p: Vec<(u64, DVec3, f64)> = q.iter(world).map(|(i, x, r)| (i.0, x.0, r.0)).collect();
    let mut out = Vec::new();
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            let rs = p[a].2 + p[b].2;
            if domain.minimum_image(p[a].1 - p[b].1).length_squared() < rs * rs {
                out.push((p[a].0.min(p[b].0), p[a].0.max(p[b].0)));
            }
        }
    }
    out.sort_unstable();
    out
}

proptest! {
    // A fixed seed keeps CI reproducible; raise the case count to explore more.
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261212),
        ..ProptestConfig::with_cases(24)
    })]

    /// On random polydisperse configurations with random periodic axes, the contacts in the
    /// neighbour list equal the brute-force all-pairs contacts, at every step of a short run
    /// in which particles move and lists are rebuilt.
    #[test]
    fn neighbor_contacts_equal_brute_force(
        seed in 0u64..10_000,
        n in 20usize..160,
        periodic in proptest::array::uniform3(any::<bool>()),
        speed in 0.05f64..2.0,
    ) {
        let mut soft = bead(0.8, 0.3);
        soft.youngs_modulus = 1e4;
        let (mats, id) = materials(soft);
        let l = 5e-3;
        let particles: Vec<ParticleSpec> = (0..n as u64)
            .map(|k| {
                let mut rng = CounterRng::new(seed, k, 0, RngStream::User);
                let x = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * l;
                let v = (DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * speed;
                ParticleSpec::new(x, 2e-4 + 4e-4 * rng.uniform(), id).with_velocity(v)
            })
            .collect();
        let mut sim = Simulation::builder()
            .dt(2e-5)
            .domain(Domain::new(DVec3::ZERO, DVec3::splat(l), periodic))
            .plugin(DemPlugin { materials: mats, walls: vec![], insert: vec![Insert::Particles(particles)] })
            .plugin(ContactPlugin::default())
            .build()
            .unwrap();
        let builds0 = sim.world().resource::<ContactState>().builds();
        for _ in 0..30 {
            prop_assert_eq!(grist::dem::contact::pairs_in_contact(sim.world()), brute_force(&mut sim));
            sim.step().unwrap();
        }
        prop_assert_eq!(grist::dem::contact::pairs_in_contact(sim.world()), brute_force(&mut sim));
        let builds = sim.world().resource::<ContactState>().builds() - builds0;
        // Fast cases must have rebuilt: 30 steps at `speed` cover more than half the skin.
        if speed * 30.0 * 2e-5 > 2e-4 {
            prop_assert!(builds > 0, "no rebuild at speed {}", speed);
        }
    }
}
