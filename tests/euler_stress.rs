//! The cell stress of a static bed against statics: a simple cubic stack of beads resting on a
//! floor under gravity, periodic sideways, carries in each cell the weight above it, so the
//! vertical component of the pressure tensor is `ρ_bulk·g·depth`.

use glam::DVec3;
use grist::euler::{CellSize, EulerConfig, EulerField, EulerPlugin, Property};
use grist::prelude::*;

mod common;

#[test]
fn settled_stack_carries_its_weight_in_the_vertical_stress() {
    // Strong damping (e = 0.1) so that the breathing of the stack dies out quickly.
    let (materials, bead) = common::materials(common::bead(0.1, 0.5));
    let r = 5e-4;
    let mut list = Vec::new();
    for k in 0..20 {
        for j in 0..10 {
            for i in 0..10 {
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * 1e-3;
                list.push(ParticleSpec::new(x, r, bead));
            }
        }
    }
    let g = 9.81;
    let props = vec![
        Property::Count,
        Property::BulkDensity,
        Property::Stress,
        Property::Pressure,
    ];
    let mut sim = Simulation::builder()
        .dt(5e-6)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(0.01, 0.01, 0.024),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead)],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(ContactPlugin::default())
        .plugin(GravityPlugin {
            g: DVec3::new(0.0, 0.0, -g),
        })
        .plugin(EulerPlugin(EulerConfig::new(
            "cells",
            250,
            CellSize::Absolute(2e-3),
            props,
        )))
        .build()
        .unwrap();
    sim.run(10_000).unwrap();
    // The stack still breathes slowly (a period of a few ms): average 24 snapshots over
    // 6,000 steps, about three periods.
    let (mut pzz, mut expected, mut mean_p) = (Vec::new(), Vec::new(), Vec::new());
    let mut depth_of = Vec::new();
    let snapshots = 24;
    for _ in 0..snapshots {
        sim.run(250).unwrap();
        let world = sim.world_mut();
        let top = world
            .query::<(&Position, &Radius)>()
            .iter(world)
            .map(|(x, r)| x.0.z + r.0)
            .fold(0.0, f64::max);
        let field = world.query::<&EulerField>().single(world).unwrap();
        let l = &field.layout;
        let (oc, ob, os, op) = (
            l.offset(Property::Count).unwrap(),
            l.offset(Property::BulkDensity).unwrap(),
            l.offset(Property::Stress).unwrap(),
            l.offset(Property::Pressure).unwrap(),
        );
        let cells = field.grid.len();
        pzz.resize(cells, 0.0);
        expected.resize(cells, 0.0);
        mean_p.resize(cells, 0.0);
        depth_of.resize(cells, (0u32, f64::NAN));
        for c in 0..cells {
            if field.value(c, oc) == 0.0 {
                continue;
            }
            let depth = top - field.grid.center(c).z;
            pzz[c] += -field.value(c, os + 2) / snapshots as f64;
            expected[c] += field.value(c, ob) * g * depth / snapshots as f64;
            mean_p[c] += field.value(c, op) / snapshots as f64;
            depth_of[c] = (field.grid.coords(c).z, depth);
        }
    }
    let ke = grist::dem::measure::kinetic_energy(sim.world_mut());
    // About 3 mm/s left: a kinetic stress of ~0.01 Pa against ~100 Pa of weight.
    assert!(ke < 1e-7, "the stack is not at rest: {ke:e} J");
    let layers_with_beads = depth_of
        .iter()
        .filter(|d| d.1.is_finite())
        .map(|d| d.0 + 1)
        .max()
        .unwrap_or(0);
    let mut worst: f64 = 0.0;
    let mut ratio_sum = 0.0;
    let mut tested = 0;
    for c in 0..pzz.len() {
        let (k, depth) = depth_of[c];
        if !depth.is_finite() || k + 2 >= layers_with_beads {
            continue;
        }
        let rel = (pzz[c] - expected[c]).abs() / expected[c];
        if c % 25 == 0 {
            println!(
                "layer {k}: depth {depth:.4} m, P_zz {:.2} Pa, ρ_bulk·g·depth {:.2} Pa",
                pzz[c], expected[c]
            );
        }
        worst = worst.max(rel);
        ratio_sum += mean_p[c] / pzz[c];
        tested += 1;
    }
    assert!(tested >= 100, "only {tested} cells tested");
    println!(
        "P_zz vs ρ_bulk·g·depth over {tested} cells: worst relative error {worst:.2e}; mean pressure / P_zz = {:.3}",
        ratio_sum / tested as f64
    );
    // The issue asks for 10 %; a regular stack at rest does two orders of magnitude better.
    assert!(worst < 0.02, "worst relative error {worst}");
}

#[test]
fn random_settled_bed_carries_its_weight_layer_by_layer() {
    // 2,500 beads packed loosely, poured onto the floor of a box periodic sideways and left to
    // settle; then the stress of each layer of cells, averaged over its cells and over
    // snapshots, against the weight above it.
    let (materials, bead) = common::materials(common::bead(0.3, 0.5));
    let g = 9.81;
    let mut sim = Simulation::builder()
        .dt(5e-6)
        .seed(4)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(0.01, 0.01, 0.06),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead)],
            insert: vec![Insert::Pack {
                region: Region::Box {
                    lo: DVec3::new(0.0, 0.0, 0.0005),
                    hi: DVec3::new(0.01, 0.01, 0.06),
                },
                target: PackTarget::Count(2500),
                template: Template::new(RadiusDistribution::Constant(5e-4), bead),
                max_attempts: 200,
            }],
        })
        .plugin(ContactPlugin::default())
        .plugin(GravityPlugin {
            g: DVec3::new(0.0, 0.0, -g),
        })
        .plugin(EulerPlugin(EulerConfig::new(
            "cells",
            200,
            CellSize::Absolute(2.5e-3),
            vec![Property::Count, Property::BulkDensity, Property::Stress],
        )))
        .build()
        .unwrap();
    sim.run(40_000).unwrap();
    let snapshots = 20;
    let mut layers: Vec<(f64, f64, f64, f64)> = Vec::new(); // Σ p_zz, Σ p_xx+p_yy, Σ ρ, cells
    let mut cell_pzz: Vec<f64> = Vec::new();
    let mut layer_of: Vec<usize> = Vec::new();
    let mut tops = 0.0;
    for _ in 0..snapshots {
        sim.run(200).unwrap();
        let world = sim.world_mut();
        let mut z: Vec<f64> = world
            .query::<&Position>()
            .iter(world)
            .map(|x| x.0.z)
            .collect();
        z.sort_by(f64::total_cmp);
        // The free surface: the height below which all but the top 1 % of centres lie.
        tops += z[z.len() * 99 / 100] / snapshots as f64;
        let field = world.query::<&EulerField>().single(world).unwrap();
        let l = &field.layout;
        let (ob, os) = (
            l.offset(Property::BulkDensity).unwrap(),
            l.offset(Property::Stress).unwrap(),
        );
        let n = field.grid.n;
        layers.resize(n.z as usize, (0.0, 0.0, 0.0, 0.0));
        cell_pzz.resize(field.grid.len(), 0.0);
        layer_of.resize(field.grid.len(), 0);
        for c in 0..field.grid.len() {
            let k = field.grid.coords(c).z as usize;
            cell_pzz[c] += -field.value(c, os + 2) / snapshots as f64;
            layer_of[c] = k;
            let e = &mut layers[k];
            e.0 += -field.value(c, os + 2);
            e.1 += -field.value(c, os) - field.value(c, os + 1);
            e.2 += field.value(c, ob);
            e.3 += 1.0;
        }
    }
    let h = 2.5e-3;
    // ρ_bulk·g·depth from the measured bulk densities: the weight of the layers above plus
    // half of this one.
    let rho: Vec<f64> = layers.iter().map(|e| e.2 / e.3).collect();
    let filled = rho.iter().rposition(|r| *r > 0.0).unwrap();
    let mut worst: f64 = 0.0;
    let mut k_sum = 0.0;
    let mut tested = 0;
    for k in 0..filled.saturating_sub(1) {
        let above: f64 = rho[k + 1..].iter().sum::<f64>() * h + 0.5 * rho[k] * h;
        let expected = above * g;
        let pzz = layers[k].0 / layers[k].3;
        let lateral = 0.5 * layers[k].1 / layers[k].3;
        let rel = (pzz - expected).abs() / expected;
        println!(
            "layer {k}: P_zz {pzz:7.2} Pa, weight {expected:7.2} Pa, lateral/vertical {:.2}",
            lateral / pzz
        );
        worst = worst.max(rel);
        k_sum += lateral / pzz;
        tested += 1;
    }
    // Single cells (about 16 beads each) carry the force chains that cross them: reported.
    let mut cell_worst: f64 = 0.0;
    for (c, p) in cell_pzz.iter().enumerate() {
        let k = layer_of[c];
        if k + 2 > filled {
            continue;
        }
        let expected = g * (rho[k + 1..].iter().sum::<f64>() * h + 0.5 * rho[k] * h);
        cell_worst = cell_worst.max((p - expected).abs() / expected);
    }
    println!(
        "random bed (top at {:.1} mm): worst layer error {worst:.3}, worst single cell {cell_worst:.3}, mean lateral stress ratio {:.2}",
        tops * 1e3,
        k_sum / tested as f64
    );
    assert!(tested >= 6, "only {tested} layers below the top two");
    assert!(worst < 0.10, "worst layer error {worst}");
}

/// The contact virials the kernel tallies (on the steps an averaging system with stress asks
/// for) after `steps` steps of a random bed falling into a box, on `threads` threads, with
/// the post-pass recomputation of the same state.
fn kernel_and_post_pass_virials(threads: usize, steps: u64) -> (Vec<[f64; 6]>, Vec<[f64; 6]>) {
    let (materials, bead) = common::materials(common::bead(0.5, 0.5));
    let mut sim = Simulation::builder()
        .dt(5e-6)
        .seed(3)
        .threads(threads)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(0.01, 0.01, 0.02),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials,
            walls: Wall::cuboid("box", DVec3::ZERO, DVec3::new(0.01, 0.01, 0.02), bead),
            insert: vec![Insert::Pack {
                region: Region::Box {
                    lo: DVec3::ZERO,
                    hi: DVec3::new(0.01, 0.01, 0.01),
                },
                target: PackTarget::Count(4000),
                template: Template::new(RadiusDistribution::Uniform(2e-4, 3e-4), bead),
                max_attempts: 200,
            }],
        })
        .plugin(ContactPlugin::default())
        .plugin(GravityPlugin {
            g: DVec3::new(0.0, 0.0, -9.81),
        })
        .plugin(EulerPlugin(EulerConfig::new(
            "cells",
            10,
            CellSize::Absolute(2.5e-3),
            vec![Property::Stress],
        )))
        .build()
        .unwrap();
    sim.run(steps).unwrap();
    let step = sim.clock().step;
    let world = sim.world();
    let state = world.resource::<grist::dem::ContactState>();
    let kernel = state
        .virials_at(step)
        .expect("the kernel tallies the virial on the averaging steps")
        .to_vec();
    let mut post = Vec::new();
    grist::dem::contact::virial::contact_virials(
        state,
        world.resource::<Domain>(),
        world.resource::<grist::dem::Materials>(),
        world.resource::<grist::dem::Walls>(),
        world.resource::<grist::dem::ContactConfig>().model,
        &mut post,
    );
    (kernel, post)
}

#[test]
fn the_kernel_virial_equals_the_recomputed_one_and_is_the_same_for_one_and_two_threads() {
    let (one, post) = kernel_and_post_pass_virials(1, 2000);
    let scale = post
        .iter()
        .flat_map(|w| w.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(scale > 0.0);
    let worst = one
        .iter()
        .zip(&post)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0f64, f64::max);
    println!(
        "kernel vs post-pass virial: largest difference {:.1e} of {scale:.1e} N·m",
        worst
    );
    assert!(worst <= 1e-12 * scale, "{worst:e} vs {scale:e}");
    let (two, _) = kernel_and_post_pass_virials(2, 2000);
    let bits = |v: &[[f64; 6]]| -> Vec<u64> { v.iter().flatten().map(|x| x.to_bits()).collect() };
    assert_eq!(bits(&one), bits(&two));
}
