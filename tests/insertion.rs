//! Insertion: packing targets, lattices, pouring and radius distributions.

mod common;

use common::*;
use grist::prelude::*;

fn template(radius: RadiusDistribution) -> Template {
    Template {
        radius,
        material: MaterialId(0),
        group: Group(1),
        velocity: DVec3::new(0.0, 0.0, -0.1),
    }
}

/// A 10 × 10 × 20 mm box periodic in x and y, of glass beads inserted by `insert`.
fn builder(insert: Vec<Insert>) -> SimulationBuilder {
    let (mats, _) = materials(bead(0.5, 0.5));
    Simulation::builder()
        .dt(1e-5)
        .seed(5)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(0.01, 0.01, 0.02),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert,
        })
}

fn build(insert: Vec<Insert>, steps: u64) -> Simulation {
    let mut sim = builder(insert).build().unwrap();
    sim.run(steps).unwrap();
    sim
}

fn spheres(sim: &mut Simulation) -> Vec<(DVec3, f64)> {
    let world = sim.world_mut();
    let mut q = world.query::<(&Position, &Radius)>();
    q.iter(world).map(|(x, r)| (x.0, r.0)).collect()
}

fn max_overlap(sim: &mut Simulation) -> f64 {
    let domain = *sim.world().resource::<Domain>();
    let s = spheres(sim);
    let mut worst = 0.0f64;
    for a in 0..s.len() {
        for b in a + 1..s.len() {
            let d = domain.minimum_image(s[a].0 - s[b].0).length();
            worst = worst.max(s[a].1 + s[b].1 - d);
        }
    }
    worst
}

/// A volume-fraction pack reaches its target (within one particle) without any overlap,
/// periodic images included; particles carry the template's group and velocity.
#[test]
fn pack_to_volume_fraction_without_overlap() {
    let region = Region::Box {
        lo: DVec3::ZERO,
        hi: DVec3::new(0.01, 0.01, 0.01),
    };
    let mut sim = build(
        vec![Insert::Pack {
            region: region.clone(),
            target: PackTarget::VolumeFraction(0.25),
            template: template(RadiusDistribution::Uniform(3e-4, 5e-4)),
            max_attempts: 1000,
        }],
        0,
    );
    let s = spheres(&mut sim);
    let volume: f64 = s
        .iter()
        .map(|p| 4.0 / 3.0 * std::f64::consts::PI * p.1.powi(3))
        .sum();
    let fraction = volume / region.volume();
    assert!(
        (0.25..0.25 + 5.3e-10 / region.volume()).contains(&fraction),
        "fraction {fraction}"
    );
    assert!(
        max_overlap(&mut sim) <= 0.0,
        "overlap {}",
        max_overlap(&mut sim)
    );
    assert!(s.iter().all(|p| p.1 >= 3e-4 && p.1 <= 5e-4));
    let world = sim.world_mut();
    let mut q = world.query::<(&Group, &Velocity)>();
    assert!(
        q.iter(world)
            .all(|(g, v)| g.0 == 1 && v.0 == DVec3::new(0.0, 0.0, -0.1))
    );
}

/// A lattice of spacing 1 mm in a 10 × 10 × 5 mm box holds 500 particles.
#[test]
fn lattice_fills_region() {
    let mut sim = build(
        vec![Insert::Lattice {
            region: Region::Box {
                lo: DVec3::ZERO,
                hi: DVec3::new(0.01, 0.01, 0.005),
            },
            spacing: 1e-3,
            template: template(RadiusDistribution::Constant(4e-4)),
        }],
        0,
    );
    assert_eq!(sim.particle_count(), 500);
    assert!(max_overlap(&mut sim) <= 0.0);
}

/// A simulation built to resume from a restart file (`SimulationBuilder::resuming`) makes no
/// startup particles, which the restore would replace, but its pour goes on when it steps.
#[test]
fn a_resuming_build_inserts_nothing_at_startup_but_pours_on() {
    let lattice = Insert::Lattice {
        region: Region::Box {
            lo: DVec3::ZERO,
            hi: DVec3::new(0.01, 0.01, 0.005),
        },
        spacing: 1e-3,
        template: template(RadiusDistribution::Constant(4e-4)),
    };
    let pour = Insert::Pour {
        region: Region::Box {
            lo: DVec3::new(0.0, 0.0, 0.01),
            hi: DVec3::new(0.01, 0.01, 0.02),
        },
        rate: 20_000.0,
        until: 0.005,
        template: template(RadiusDistribution::Constant(3e-4)),
    };
    let both = || builder(vec![lattice.clone(), pour.clone()]);
    assert_eq!(both().build().unwrap().particle_count(), 500);
    let mut sim = both().resuming().build().unwrap();
    assert_eq!(sim.particle_count(), 0);
    assert!(
        !sim.world()
            .contains_resource::<grist::core::saved::Resuming>()
    );
    sim.run(100).unwrap();
    assert!(sim.particle_count() > 0, "the pour stopped");
}

/// Pouring at 20,000 particles/s for 5 ms inserts 100 particles, none overlapping, and stops.
#[test]
fn pour_at_rate_until_time() {
    let mut sim = build(
        vec![Insert::Pour {
            region: Region::Cylinder {
                axis: Axis::Z,
                center: (0.005, 0.005),
                radius: 0.004,
                lo: 0.01,
                hi: 0.02,
            },
            rate: 20_000.0,
            until: 0.005,
            template: template(RadiusDistribution::Constant(3e-4)),
        }],
        250,
    );
    assert_eq!(sim.particle_count(), 50);
    sim.run(500).unwrap();
    assert_eq!(sim.particle_count(), 100);
    sim.run(500).unwrap();
    assert_eq!(sim.particle_count(), 100);
}

/// Radius distributions: sample means within 1 % of the analytic mean, bounds respected.
#[test]
fn radius_distributions_sample_their_means() {
    let mut rng = CounterRng::new(1, 0, 0, RngStream::User);
    let cases = [
        (RadiusDistribution::Uniform(1e-4, 3e-4), 2e-4),
        (
            RadiusDistribution::Normal {
                mean: 2e-4,
                sd: 2e-5,
                lo: 1e-4,
                hi: 3e-4,
            },
            2e-4,
        ),
        (
            RadiusDistribution::Discrete(vec![(1e-4, 1.0), (4e-4, 3.0)]),
            3.25e-4,
        ),
    ];
    for (dist, mean) in cases {
        let n = 20_000;
        let samples: Vec<f64> = (0..n).map(|_| dist.sample(&mut rng)).collect();
        let m = samples.iter().sum::<f64>() / n as f64;
        assert!(rel(m, mean) < 0.01, "{dist:?}: mean {m}");
        assert!(samples.iter().all(|&r| r >= dist.min() && r <= dist.max()));
    }
}
