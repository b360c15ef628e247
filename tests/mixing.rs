//! The Lacey mixing index of SPEC's `Mixing` system: 0 for a fully segregated bed, 1 within 5 %
//! for a randomly mixed one, on a lattice bed of two groups.

use glam::DVec3;
use grist::euler::{CellSize, MixingConfig, MixingIndex, MixingPlugin};
use grist::prelude::*;

mod common;

/// A 40×20×20 lattice of 1 mm spheres in a 40×20×20 mm box; `group_of(k, x)` colours
/// particle `k` at `x`.
fn lacey_of(group_of: impl Fn(usize, DVec3) -> u16) -> (f64, f64) {
    let (materials, glass) = common::materials(common::bead(0.5, 0.5));
    let mut list = Vec::new();
    for k in 0..20 {
        for j in 0..20 {
            for i in 0..40 {
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * 1e-3;
                let mut p = ParticleSpec::new(x, 4e-4, glass);
                p.group = Group(group_of(list.len(), x));
                list.push(p);
            }
        }
    }
    let mut sim = Simulation::builder()
        .dt(1e-6)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(0.04, 0.02, 0.02),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(MixingPlugin(MixingConfig {
            id: "mix".into(),
            groups: [Group(1), Group(2)],
            cell_size: CellSize::Absolute(4e-3),
            region: None,
            min_count: 10,
            every: 1,
        }))
        .build()
        .unwrap();
    sim.step().unwrap();
    let world = sim.world_mut();
    let m = world.query::<&MixingIndex>().single(world).unwrap().lacey;
    let scalar = world.resource::<GlobalScalars>().get("mix.lacey").unwrap();
    assert_eq!(m.to_bits(), scalar.to_bits());
    let n = world
        .query::<&MixingIndex>()
        .single(world)
        .unwrap()
        .counts
        .iter()
        .filter(|c| c[0] + c[1] > 0)
        .count();
    (m, n as f64)
}

#[test]
fn a_segregated_bed_has_index_zero_and_a_random_one_index_one() {
    // Left half group 1, right half group 2: every 4 mm cell holds one group only.
    let (segregated, cells) = lacey_of(|_, x| if x.x < 0.02 { 1 } else { 2 });
    assert!(segregated.abs() < 1e-12, "segregated: {segregated}");
    assert_eq!(cells, 250.0);
    // Each particle group 1 or 2 with probability 1/2, independently.
    let (random, _) = lacey_of(|k, _| {
        let mut rng = CounterRng::new(3, k as u64, 0, RngStream::Insertion);
        1 + (rng.uniform() < 0.5) as u16
    });
    // 64 particles per cell: σr² = 1/256 and the estimate of σ² over 250 cells scatters by
    // about 9 % of σr², i.e. 0.1 % of the index.
    assert!((random - 1.0).abs() < 0.05, "random: {random}");
    println!("Lacey: segregated {segregated:.2e}, random {random:.4} (250 cells of 64)");
}
