//! The cell stress of a static bed against statics: a simple cubic stack of beads resting on a
//! floor under gravity, periodic sideways, carries in each cell the weight above it, so the
//! vertical component of the pressure tensor is `ρ_bulk·g·depth`.

use glam::DVec3;
use grist::euler::{
    CellSize, Deposition, EulerConfig, EulerField, EulerPlugin, Property, VolumeCorrection,
};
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
        .plugin(EulerPlugin(EulerConfig {
            id: "cells".into(),
            nevery: 250,
            cell_size: CellSize::Absolute(2e-3),
            region: None,
            properties: props,
            deposition: Deposition::Center,
            cell_volume_correction: VolumeCorrection::Off,
            temporal: None,
            steady: None,
            display_proposed_values: false,
        }))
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
