//! The sampled `Diffusivity` of a DEM flow against the beads' tracks: the bundled drum, from
//! its flowing bed, sampled with windows of 0.2 s (10–30 velocity correlation times), while
//! the test follows every bead on its own. Along the drum's axis (y, periodic) the mean flow is
//! zero, so the tracks give the diffusivity without any model of the mean flow:
//! `⟨Δy²⟩ / (2 Δt)`; what the test checks is the sampling's windows, their deposit in the start
//! cell, their weighting and their time average.

use std::path::Path;

use glam::DVec3;
use grist::euler::{EulerField, Property};
use grist::prelude::*;

/// The drum of `drum_diffusion.ron` with one averaging system, windows of 0.2 s.
fn drum() -> Simulation {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = root.join("assets/scenarios/drum_diffusion.ron");
    let text = std::fs::read_to_string(&file).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.contains("window_") && !l.contains("DumpEuler"))
        // The self-diffusivity, against the mean flow alone.
        .filter(|l| !l.contains("diffusivity_reference"))
        .map(|l| l.replace("diffusivity_window: 0.1", "diffusivity_window: 0.2"))
        .collect::<Vec<_>>()
        .join("\n");
    let out = std::env::temp_dir().join(format!("grist_diffusivity_dem_{}", std::process::id()));
    let loaded = grist::scenario::load_str(&file, &text, Some(&out)).unwrap();
    loaded.build(2).unwrap()
}

fn positions(sim: &mut Simulation) -> Vec<(u64, DVec3)> {
    let world = sim.world_mut();
    let mut v: Vec<_> = world
        .query::<(&ParticleId, &Position)>()
        .iter(world)
        .map(|(i, x)| (i.0, x.0))
        .collect();
    v.sort_by_key(|p| p.0);
    v
}

/// 0.7 s of DEM (70,000 steps of the 5,000-bead drum). Tracks of 0.2 s start every 0.1 s
/// from 0.1 s; each bead's `Δy²/(2Δt)` goes to the cell it started in. Over the flowing
/// layer's cells (volume fraction above 0.3, mean velocity off the drum's rigid rotation by
/// more than a quarter), the tracks' mean and the sampled field's mean (weighted by the
/// windows' mass) agree within 20 %.
#[test]
fn sampled_axial_diffusivity_matches_the_beads_tracks_in_the_flowing_layer() {
    let mut sim = drum();
    let domain = *sim.world_mut().resource::<Domain>();
    let every = 500u64; // 5 ms
    let mut last = positions(&mut sim);
    let mut unwrapped: Vec<DVec3> = last.iter().map(|p| p.1).collect();
    let at = |k: u64| k * every;
    let starts = [at(20), at(40), at(60), at(80), at(100)];
    let length = at(40);
    let mut origins: Vec<Vec<(DVec3, DVec3)>> = Vec::new();
    let mut tracks: Vec<(DVec3, f64)> = Vec::new();
    let end = starts[4] + length;
    let mut step = 0;
    while step < end {
        sim.run(every).unwrap();
        step += every;
        let now = positions(&mut sim);
        for (k, (p, q)) in now.iter().zip(&last).enumerate() {
            assert_eq!(p.0, q.0);
            unwrapped[k] += domain.minimum_image(p.1 - q.1);
        }
        last = now;
        if starts.contains(&step) {
            origins.push(
                last.iter()
                    .zip(&unwrapped)
                    .map(|(p, u)| (p.1, *u))
                    .collect(),
            );
        }
        for (o, &s) in origins.iter().zip(&starts) {
            if step == s + length {
                for ((x0, u0), u) in o.iter().zip(&unwrapped) {
                    let dy = u.y - u0.y;
                    tracks.push((*x0, dy * dy / (2.0 * length as f64 * 1e-5)));
                }
            }
        }
    }
    let world = sim.world_mut();
    let field = world.query::<&EulerField>().iter(world).next().unwrap();
    let t = field.temporal.as_ref().unwrap();
    let l = &field.layout;
    let (ovf, ovel, od) = (
        l.offset(Property::Vf).unwrap(),
        l.offset(Property::Vel).unwrap(),
        l.offset(Property::Diffusivity).unwrap(),
    );
    let omega = 3.0;
    let layer = |c: usize| {
        let x = field.grid.center(c);
        let rigid = DVec3::new(omega * x.z, 0.0, -omega * x.x);
        let u = DVec3::new(t.mean(c, ovel), 0.0, t.mean(c, ovel + 2));
        t.mean(c, ovf) > 0.3 && (u - rigid).length() > 0.25 * rigid.length()
    };
    let (mut sampled, mut weight, mut cells) = (0.0, 0.0, 0);
    for c in 0..field.grid.len() {
        if layer(c) && t.window_mass[c] > 0.0 {
            sampled += t.window_mass[c] * t.mean(c, od + 1);
            weight += t.window_mass[c];
            cells += 1;
        }
    }
    let sampled = sampled / weight;
    let in_layer: Vec<f64> = tracks
        .iter()
        .filter(|(x, _)| field.grid.cell_of(*x).is_some_and(layer))
        .map(|(_, d)| *d)
        .collect();
    let tracked = in_layer.iter().sum::<f64>() / in_layer.len() as f64;
    println!(
        "flowing layer: {cells} cells, {} tracks; D_y sampled {sampled:.3e} m²/s, from tracks {tracked:.3e} m²/s ({:+.1} %)",
        in_layer.len(),
        100.0 * (sampled / tracked - 1.0)
    );
    assert!(cells > 50 && in_layer.len() > 1000);
    assert!(
        (sampled / tracked - 1.0).abs() < 0.2,
        "sampled {sampled:e} against tracks {tracked:e}"
    );
}
