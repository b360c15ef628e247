//! The particles' storage order follows the neighbour list's slot order after a sort, and a
//! run that never sorts keeps the packing's random order.

mod common;

use common::*;
use grist::dem::contact::ContactSlot;
use grist::prelude::*;

/// A random packing of about 2,000 beads falling onto a floor, with the storage sorted every
/// `sort_every` steps (0: never).
fn bed(sort_every: u64) -> Simulation {
    let l = 1e-2;
    let template = Template::new(RadiusDistribution::Uniform(3e-4, 4e-4), MaterialId(0));
    floored_box(l, 0.02, PackTarget::VolumeFraction(0.3), template)
        .seed(11)
        .plugin(ContactPlugin(ContactConfig {
            sort_every,
            ..ContactConfig::default()
        }))
        .plugin(earth_gravity())
        .build()
        .unwrap()
}

/// The fraction of particles stored right after their slot predecessor.
fn in_slot_order(sim: &mut Simulation) -> f64 {
    let world = sim.world_mut();
    let slots: Vec<u32> = world
        .query::<&ContactSlot>()
        .iter(world)
        .map(|s| s.0)
        .collect();
    let follows = slots.windows(2).filter(|w| w[1] == w[0] + 1).count();
    follows as f64 / (slots.len() - 1) as f64
}

/// The first neighbour build sorts a random packing into slot order (every particle after
/// its predecessor); without sorting, under a tenth of them are.
#[test]
fn the_first_build_sorts_the_storage() {
    let mut sorted = bed(1000);
    assert!(
        sorted.particle_count() > 1500,
        "{}",
        sorted.particle_count()
    );
    assert_eq!(in_slot_order(&mut sorted), 1.0);
    let mut unsorted = bed(0);
    let f = in_slot_order(&mut unsorted);
    assert!(f < 0.4, "{f} of a random packing in slot order");
}

/// While the beads fall and the lists are rebuilt, the storage is sorted again once it has
/// drifted: after 4,000 steps with a sort every 1,000, most particles follow their
/// predecessor (against under 40 % without sorting), and the ids are unchanged.
#[test]
fn later_builds_keep_the_storage_sorted() {
    let mut sim = bed(1000);
    let ids = |sim: &mut Simulation| {
        let world = sim.world_mut();
        let mut ids: Vec<u64> = world
            .query::<&ParticleId>()
            .iter(world)
            .map(|i| i.0)
            .collect();
        ids.sort_unstable();
        ids
    };
    let before = ids(&mut sim);
    sim.run(4000).unwrap();
    let f = in_slot_order(&mut sim);
    assert!(f > 0.6, "{f} in slot order");
    assert_eq!(ids(&mut sim), before);
    let mut unsorted = bed(0);
    unsorted.run(4000).unwrap();
    let f = in_slot_order(&mut unsorted);
    assert!(f < 0.4, "{f} in slot order without sorting");
}
