//! Cell averages against exact values (SPEC section 2): volume fractions of a lattice, a
//! uniform velocity (no variance, no granular temperature), a rigid rotation, the mass
//! weighting of `vel`; cells as entities.

use glam::{DVec3, UVec3};
use grist::euler::{
    CellSize, Deposition, EulerConfig, EulerGrid, EulerPlugin, Layout, Property, Sample,
    accumulate::Accumulator, cells::CellVf,
};
use grist::prelude::*;

mod common;

const ALL: [Property; Property::ALL.len()] = Property::ALL;

fn lattice_sim(deposition: Deposition) -> Simulation {
    let (materials, glass) = common::materials(common::bead(0.5, 0.5));
    let r = 4e-4;
    let mut list = Vec::new();
    for k in 0..10 {
        for j in 0..10 {
            for i in 0..10 {
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * 1e-3;
                list.push(ParticleSpec::new(x, r, glass));
            }
        }
    }
    Simulation::builder()
        .dt(1e-6)
        .domain(Domain::new(DVec3::ZERO, DVec3::splat(0.01), [false; 3]))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(EulerPlugin(EulerConfig {
            deposition,
            ..EulerConfig::new("cells", 1, CellSize::Absolute(2e-3), ALL.to_vec())
        }))
        .build()
        .unwrap()
}

#[test]
fn lattice_volume_fraction_is_exact_in_every_cell_for_both_depositions() {
    let r: f64 = 4e-4;
    let vol = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let exact = 8.0 * vol / 8e-9;
    for deposition in [Deposition::Center, Deposition::Trilinear] {
        let mut sim = lattice_sim(deposition);
        sim.step().unwrap();
        let world = sim.world_mut();
        let vfs: Vec<f64> = world.query::<&CellVf>().iter(world).map(|v| v.0).collect();
        assert_eq!(vfs.len(), 125);
        for vf in &vfs {
            assert!(
                (vf - exact).abs() <= 1e-12 * exact,
                "{deposition:?}: {vf} vs {exact}"
            );
        }
        let total: f64 = vfs.iter().map(|v| v * 8e-9).sum();
        let rel = (total - 1000.0 * vol).abs() / (1000.0 * vol);
        assert!(rel < 1e-12, "{deposition:?}: Σ vf·V off by {rel:e}");
        println!("{deposition:?}: vf = {exact:.15} in all 125 cells; Σ vf·V error {rel:.1e}");
    }
}

fn random_samples(n: usize, v: impl Fn(DVec3) -> DVec3) -> Vec<Sample> {
    let mut rng = CounterRng::new(5, 0, 0, RngStream::Insertion);
    (0..n)
        .map(|k| {
            let x = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.01;
            let r = 2e-4 + 2e-4 * rng.uniform();
            Sample {
                id: k as u64,
                x,
                v: v(x),
                w: DVec3::ZERO,
                r,
                m: 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
            }
        })
        .collect()
}

fn average(samples: &[Sample], deposition: Deposition) -> (EulerGrid, Layout, Vec<f64>) {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.01), 2.5e-3, "g").unwrap();
    let layout = Layout::new(&ALL).unwrap();
    let mut out = vec![0.0; grid.len() * layout.width];
    Accumulator::default().average(
        &grid,
        samples,
        &[],
        deposition,
        &vec![1.0; grid.len()],
        &layout,
        &mut out,
    );
    (grid, layout, out)
}

#[test]
fn uniform_velocity_is_reproduced_with_zero_variance() {
    let u = DVec3::new(0.3, -1.2, 0.05);
    let s = random_samples(3000, |_| u);
    let (grid, l, out) = average(&s, Deposition::Center);
    let (ov, om, oc, ot) = (
        l.offset(Property::Vel).unwrap(),
        l.offset(Property::VelMsq).unwrap(),
        l.offset(Property::Count).unwrap(),
        l.offset(Property::GranularTemperature).unwrap(),
    );
    let mut filled = 0;
    for c in 0..grid.len() {
        let row = &out[c * l.width..(c + 1) * l.width];
        if row[oc] == 0.0 {
            continue;
        }
        filled += 1;
        for a in 0..3 {
            assert!(
                (row[ov + a] - u[a]).abs() <= 1e-14 * u[a].abs(),
                "{} vs {}",
                row[ov + a],
                u[a]
            );
            let var = row[om + a] - row[ov + a] * row[ov + a];
            assert!(var.abs() <= 1e-14 * u[a] * u[a], "variance {var:e}");
        }
        // No fluctuation, so no granular temperature (to round-off of |u|²).
        assert!(
            row[ot].abs() <= 1e-14 * u.length_squared(),
            "T = {:e}",
            row[ot]
        );
    }
    assert_eq!(filled, grid.len());
}

#[test]
fn rigid_rotation_gives_omega_cross_the_cell_mass_centre() {
    let omega = DVec3::new(0.0, 3.0, 1.0);
    let centre = DVec3::splat(0.005);
    let s = random_samples(3000, |x| omega.cross(x - centre));
    for deposition in [Deposition::Center, Deposition::Trilinear] {
        let (grid, l, out) = average(&s, deposition);
        let ov = l.offset(Property::Vel).unwrap();
        let om = l.offset(Property::Mass).unwrap();
        // The mass centre of each cell, with the same deposition weights.
        let mut mx = vec![DVec3::ZERO; grid.len()];
        let cx: Vec<Sample> = s.iter().map(|p| Sample { v: p.x, ..*p }).collect();
        let (_, _, pos) = average(&cx, deposition);
        for c in 0..grid.len() {
            mx[c] = DVec3::from_slice(&pos[c * l.width + ov..c * l.width + ov + 3]);
            let row = &out[c * l.width..(c + 1) * l.width];
            if row[om] == 0.0 {
                continue;
            }
            let want = omega.cross(mx[c] - centre);
            let got = DVec3::from_slice(&row[ov..ov + 3]);
            assert!(
                (got - want).length() <= 1e-12 * want.length().max(1e-3),
                "{deposition:?} cell {c}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn cell_velocity_is_mass_weighted() {
    let light = Sample {
        id: 1,
        x: DVec3::splat(0.001),
        v: DVec3::new(1.0, 0.0, 0.0),
        r: 1e-4,
        m: 1.0,
        ..Default::default()
    };
    let heavy = Sample {
        id: 2,
        x: DVec3::splat(0.0012),
        v: DVec3::new(-1.0, 0.0, 0.0),
        m: 3.0,
        ..light
    };
    let (grid, l, out) = average(&[light, heavy], Deposition::Center);
    let c = grid.cell_of(light.x).unwrap();
    assert_eq!(grid.cell_of(heavy.x), Some(c));
    let vx = out[c * l.width + l.offset(Property::Vel).unwrap()];
    assert_eq!(vx, (1.0 - 3.0) / 4.0, "Favre, not the plain mean 0");
    assert_eq!(grid.coords(c), UVec3::ZERO);
}

#[test]
fn cell_sums_do_not_depend_on_particle_order() {
    let s = random_samples(3000, |x| DVec3::new(x.y, -x.x, 0.3) * 50.0);
    let mut reversed = s.clone();
    reversed.reverse();
    let mut interleaved: Vec<Sample> = s.iter().step_by(2).copied().collect();
    interleaved.extend(s.iter().skip(1).step_by(2).copied());
    for deposition in [Deposition::Center, Deposition::Trilinear] {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (_, _, a) = average(&s, deposition);
        let (_, _, b) = average(&reversed, deposition);
        assert_eq!(bits(&a), bits(&b), "{deposition:?}: reversed order");
        // One accumulator reused across evaluations (its kept order goes stale).
        let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.01), 2.5e-3, "g").unwrap();
        let layout = Layout::new(&ALL).unwrap();
        let mut acc = Accumulator::default();
        let mut out = vec![0.0; grid.len() * layout.width];
        let ones = vec![1.0; grid.len()];
        for input in [&s, &interleaved, &reversed, &s] {
            acc.average(&grid, input, &[], deposition, &ones, &layout, &mut out);
            assert_eq!(bits(&out), bits(&a), "{deposition:?}: reused accumulator");
        }
    }
}
