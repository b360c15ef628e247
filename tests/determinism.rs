//! Same seed, same bits; one thread or two, same bits.

mod common;

use common::*;
use grist::dem::KernelPath;
use grist::prelude::*;

fn bed(seed: u64, threads: usize) -> u64 {
    bed_on(seed, threads, KernelPath::best())
}

/// The bed's state hash with the pair law on `path`.
fn bed_on(seed: u64, threads: usize, path: KernelPath) -> u64 {
    bed_sorted(seed, threads, path, ContactConfig::default().sort_every)
}

/// The bed's state hash with the pair law on `path`, its particles' storage put back into
/// the neighbour order every `sort_every` steps (0: never).
fn bed_sorted(seed: u64, threads: usize, path: KernelPath, sort_every: u64) -> u64 {
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    let l = 8e-3;
    let mut sim = Simulation::builder()
        .dt(5e-6)
        .seed(seed)
        .threads(threads)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(l, l, 0.03),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![
                Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead_id),
                Wall::cylinder(
                    "post",
                    Axis::Z,
                    DVec3::new(4e-3, 4e-3, 0.0),
                    1e-3,
                    false,
                    bead_id,
                )
                .rotating(DVec3::new(0.0, 0.0, 20.0)),
            ],
            insert: vec![pack_box(
                DVec3::new(0.0, 0.0, 5e-4),
                DVec3::new(l, l, 0.02),
                PackTarget::VolumeFraction(0.3),
                Template {
                    radius: RadiusDistribution::Uniform(3e-4, 5e-4),
                    material: bead_id,
                    group: Group::default(),
                    velocity: DVec3::new(0.0, 0.0, -0.5),
                },
            )],
        })
        .plugin(ContactPlugin(ContactConfig {
            sort_every,
            ..ContactConfig::default()
        }))
        .plugin(earth_gravity())
        .build()
        .unwrap();
    let n = sim.particle_count();
    assert!(n > 800, "{n} particles");
    let state = &mut sim
        .world_mut()
        .resource_mut::<grist::dem::contact::ContactState>();
    assert!(state.set_kernel(path), "{path:?} is supported");
    sim.run(3000).unwrap();
    sim.state_hash()
}

/// The same scenario and seed give the same final state hash; a different seed does not.
#[test]
fn same_seed_same_hash() {
    assert_eq!(bed(1, 1), bed(1, 1));
    assert_ne!(bed(1, 1), bed(2, 1));
}

/// One and two threads give bit-identical states.
#[test]
fn one_and_two_threads_same_hash() {
    assert_eq!(bed(4, 1), bed(4, 2));
}

/// Every instruction set this CPU has for the pair law gives the scalar law's bits, with
/// walls (a plane and a spinning cylinder), periodic boundaries, polydisperse beads and their
/// tangential histories in play, on one thread and on two.
#[test]
fn every_kernel_path_same_hash() {
    let scalar = bed_on(5, 1, KernelPath::Scalar);
    let paths: Vec<KernelPath> = KernelPath::ALL
        .into_iter()
        .filter(|p| p.supported())
        .collect();
    eprintln!("paths on this CPU: {paths:?}");
    for path in paths {
        assert_eq!(bed_on(5, 1, path), scalar, "{path:?}, one thread");
        assert_eq!(bed_on(5, 2, path), scalar, "{path:?}, two threads");
    }
}

/// Sorting the particles' storage changes no bit: never, every 1000 steps (the default) and
/// at every neighbour build whose order has drifted give the same state.
#[test]
fn storage_order_changes_no_bit() {
    let never = bed_sorted(6, 1, KernelPath::best(), 0);
    assert_eq!(bed_sorted(6, 1, KernelPath::best(), 1000), never);
    assert_eq!(bed_sorted(6, 2, KernelPath::best(), 1), never);
}
