//! A poured bed settles to a random packing.

mod common;

use std::collections::HashMap;

use common::*;
use grist::prelude::*;

/// Solid fraction of the box `[lo, hi]` by sampling a regular lattice of points (spacing `h`)
/// and counting those inside a sphere (minimum image on periodic axes).
fn solid_fraction(sim: &mut Simulation, lo: DVec3, hi: DVec3, h: f64) -> f64 {
    let domain = *sim.world().resource::<Domain>();
    let world = sim.world_mut();
    let mut q = world.query::<(&Position, &Radius)>();
    let spheres: Vec<(DVec3, f64)> = q.iter(world).map(|(x, r)| (x.0, r.0)).collect();
    let cell = 2.0 * spheres.iter().map(|s| s.1).fold(0.0, f64::max);
    let key = |x: DVec3| (x / cell).floor().as_ivec3();
    let mut bins: HashMap<glam::IVec3, Vec<usize>> = HashMap::new();
    for (k, s) in spheres.iter().enumerate() {
        bins.entry(key(s.0)).or_default().push(k);
    }
    let n = ((hi - lo) / h).floor().as_ivec3();
    let (mut inside, mut total) = (0u64, 0u64);
    for k in 0..n.z {
        for j in 0..n.y {
            for i in 0..n.x {
                let p = lo + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * h;
                total += 1;
                let c = key(p);
                let lcell = (domain.length() / cell).floor().as_ivec3();
                let hit = (-1..=1).any(|dz| {
                    (-1..=1).any(|dy| {
                        (-1..=1).any(|dx| {
                            let mut q = c + glam::IVec3::new(dx, dy, dz);
                            // periodic x and y: wrap the cell key
                            q.x = q.x.rem_euclid(lcell.x);
                            q.y = q.y.rem_euclid(lcell.y);
                            bins.get(&q).is_some_and(|m| {
                                m.iter().any(|&s| {
                                    domain.minimum_image(p - spheres[s].0).length_squared()
                                        < spheres[s].1 * spheres[s].1
                                })
                            })
                        })
                    })
                });
                inside += hit as u64;
            }
        }
    }
    inside as f64 / total as f64
}

/// 5,000 spheres (d = 1 mm, μ = 0.5, e = 0.5) dropped into a box periodic in x and y onto a
/// floor settle to a bulk solid fraction in [0.56, 0.64] (random packing), measured in a slab
/// at least 3 diameters from the floor and from the free surface.
#[test]
fn poured_bed_settles_to_random_packing() {
    let l = 16e-3;
    let template = Template::new(RadiusDistribution::Constant(5e-4), MaterialId(0));
    let mut sim = floored_box(l, 0.0315, PackTarget::Count(5000), template)
        .seed(3)
        .threads(2)
        .plugin(ContactPlugin::default())
        .plugin(earth_gravity())
        .build()
        .unwrap();
    assert_eq!(sim.particle_count(), 5000);
    let mut steps = 0;
    loop {
        sim.run(2000).unwrap();
        steps += 2000;
        let ke = grist::dem::measure::kinetic_energy(sim.world_mut());
        // Settled: mean kinetic energy per grain below that of a 1 mm/s drift.
        let m = Mass::sphere(5e-4, 2500.0).0;
        if ke / 5000.0 < 0.5 * m * 1e-6 && steps > 20_000 {
            break;
        }
        assert!(steps < 100_000, "bed did not settle");
    }
    let top = {
        let world = sim.world_mut();
        let mut q = world.query::<&Position>();
        let mut z: Vec<f64> = q.iter(world).map(|x| x.0.z).collect();
        z.sort_by(f64::total_cmp);
        z[z.len() * 95 / 100]
    };
    let phi = solid_fraction(
        &mut sim,
        DVec3::new(0.0, 0.0, 3e-3),
        DVec3::new(l, l, top - 3e-3),
        1e-4,
    );
    eprintln!("settled after {steps} steps, bed top {top:e} m, solid fraction {phi:.4}");
    assert!((0.56..=0.64).contains(&phi), "solid fraction {phi}");
}
