//! `addforce/steadystate` against SPEC section 5: the velocity error shrinks by `1 − fvf` per
//! step, the random walk has the stored mean and variance, interpolation is exact for a linear
//! field, and nothing is forced where the steady state has no data (the boundary force is in
//! `tests/boundary_force.rs`).

use glam::{DVec3, UVec3};
use grist::euler::EulerGrid;
use grist::prelude::*;
use grist::steady::{
    AddForceConfig, AddForcePlugin, BoundaryForce, RandomWalk, TargetField,
    force::{Particle, steady_force},
};

mod common;

use common::{forcing as config, uniform_field as uniform};

fn gas(
    n: usize,
    v0: DVec3,
    field: TargetField,
    fvf: f64,
    walk: bool,
    threads: usize,
) -> Simulation {
    gas_with(n, v0, config(field, fvf, walk), threads)
}

fn gas_with(n: usize, v0: DVec3, c: AddForceConfig, threads: usize) -> Simulation {
    common::forced_gas(n, 1e-4, v0, AddForcePlugin(c), 1e-5, threads)
}

fn velocities(sim: &mut Simulation) -> Vec<(u64, DVec3, DVec3)> {
    let world = sim.world_mut();
    let mut v: Vec<_> = world
        .query::<(&ParticleId, &Position, &Velocity)>()
        .iter(world)
        .map(|(i, x, v)| (i.0, x.0, v.0))
        .collect();
    v.sort_by_key(|r| r.0);
    v
}

#[test]
fn velocity_error_shrinks_by_one_minus_fvf_per_step() {
    let u = DVec3::new(0.2, -0.1, 0.05);
    let v0 = DVec3::new(-0.3, 0.4, 0.0);
    for fvf in [1.0, 0.9, 0.5] {
        let mut sim = gas(20, v0, uniform(u, DVec3::ZERO), fvf, false, 1);
        sim.step().unwrap();
        let mut last = (velocities(&mut sim)[0].2 - u).length();
        for _ in 0..5 {
            sim.step().unwrap();
            let e = (velocities(&mut sim)[0].2 - u).length();
            let want = (1.0 - fvf) * last;
            assert!(
                (e - want).abs() <= 1e-9 * (v0 - u).length(),
                "fvf {fvf}: error {e:e}, expected {want:e}"
            );
            last = e;
        }
    }
}

#[test]
fn random_walk_moves_particles_with_the_stored_mean_and_variance() {
    let u = DVec3::new(0.1, -0.2, 0.05);
    let sigma = DVec3::new(0.05, 0.02, 0.1);
    let n = 10_000;
    let mut sim = gas(n, DVec3::ZERO, uniform(u, sigma * sigma), 1.0, true, 2);
    sim.run(2).unwrap();
    let dt = sim.clock().dt;
    let domain = *sim.world().resource::<Domain>();
    let (mut sum, mut sum_sq, mut count) = (DVec3::ZERO, DVec3::ZERO, 0.0);
    let mut before = velocities(&mut sim);
    for _ in 0..5 {
        sim.step().unwrap();
        let after = velocities(&mut sim);
        for (a, b) in before.iter().zip(&after) {
            let s = domain.minimum_image(b.1 - a.1) / dt;
            sum += s;
            sum_sq += s * s;
            count += 1.0;
        }
        before = after;
    }
    let mean = sum / count;
    let var = sum_sq / count - mean * mean;
    for a in 0..3 {
        assert!(
            (mean[a] - u[a]).abs() <= 0.02 * u[a].abs(),
            "mean {mean} vs {u}"
        );
        let s2 = sigma[a] * sigma[a];
        assert!(
            (var[a] - s2).abs() <= 0.02 * s2,
            "variance {var} vs {}",
            sigma * sigma
        );
    }
    assert!(before.iter().all(|r| r.2.is_finite()));
}

#[test]
fn one_and_two_threads_give_the_same_bits_with_random_walk_boundary_and_density() {
    let mut field = uniform(DVec3::new(0.1, 0.0, 0.0), DVec3::splat(1e-3));
    // Half the cells empty, so the boundary force and the density drift both act.
    for k in 0..field.grid.len() {
        if field.grid.coords(k).z >= 3 {
            field.filled[k] = false;
            field.vf[k] = 0.0;
        }
    }
    let mut c = config(field, 0.7, true);
    c.boundary = Some(BoundaryForce {
        limit: 0.1,
        factor: 20.0,
    });
    c.density = Some(grist::steady::DensityCorrection {
        diffusivity: 1e-5,
        time: 1e-4,
    });
    let mut a = gas_with(3000, DVec3::ZERO, c.clone(), 1);
    let mut b = gas_with(3000, DVec3::ZERO, c, 2);
    a.run(50).unwrap();
    b.run(50).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
}

#[test]
fn no_velocity_force_outside_the_grid_or_in_cells_never_filled() {
    let mut field = uniform(DVec3::X, DVec3::ZERO);
    let empty = field.grid.index(UVec3::new(1, 1, 1));
    field.filled[empty] = false;
    let c = config(field.clone(), 1.0, false);
    let inside_empty = field.grid.center(empty);
    let at = |x| Particle {
        id: 7,
        x,
        v: DVec3::ZERO,
        m: 1.0,
    };
    let f = |x| steady_force(&field, &c, (0, 1), at(x), None, 1e-5);
    assert_eq!(f(inside_empty), DVec3::ZERO);
    assert_eq!(f(DVec3::splat(-1.0)), DVec3::ZERO);
    assert!(f(field.grid.center(0)).x > 0.0);
}

#[test]
fn trilinear_interpolation_reproduces_a_linear_velocity_field() {
    let mut field = uniform(DVec3::ZERO, DVec3::ZERO);
    let grad = |x: DVec3| DVec3::new(2.0 * x.y - x.z, 0.5 * x.x, 3.0 * x.z + 0.1);
    for k in 0..field.grid.len() {
        field.vel[k] = grad(field.grid.center(k));
    }
    let mut c = config(field.clone(), 1.0, false);
    c.interpolate = true;
    let (dt, m) = (1e-5, 2.0);
    // Inside the hull of the cell centres the interpolation is exact.
    for x in [
        DVec3::new(0.0013, 0.0047, 0.0071),
        DVec3::new(0.0088, 0.0021, 0.0050),
    ] {
        let p = Particle {
            id: 7,
            x,
            v: DVec3::ZERO,
            m,
        };
        let f = steady_force(&field, &c, (0, 1), p, None, dt);
        let u = f * dt / m;
        let want = grad(x);
        assert!(
            (u - want).length() <= 1e-12 * want.length(),
            "{u} vs {want}"
        );
    }
}

/// Mean distance from the axis of particles spread over a disc of radius 38 mm, before and
/// after 4,000 steps of 0.5 ms (one revolution at 3 rad/s) driven through a rigid rotation
/// about y sampled on cells of 4 mm (fvf = 1, no random walk).
fn rotated_disc(interpolate: bool) -> (f64, f64) {
    let omega = DVec3::new(0.0, 3.0, 0.0);
    let grid = EulerGrid::new(
        DVec3::new(-0.042, 0.0, -0.042),
        DVec3::new(0.042, 0.014, 0.042),
        4e-3,
        "g",
    )
    .unwrap();
    let n = grid.len();
    let centres: Vec<DVec3> = (0..n).map(|k| grid.center(k)).collect();
    let field = TargetField {
        grid,
        filled: vec![true; n],
        vf: vec![0.5; n],
        vel: centres.iter().map(|c| omega.cross(*c)).collect(),
        vel_var: vec![DVec3::ZERO; n],
        tau: Vec::new(),
        reference: None,
    };
    let mut c = config(field, 1.0, false);
    c.interpolate = interpolate;
    let (materials, bead) = common::materials(common::bead(0.5, 0.5));
    let mut rng = CounterRng::new(9, 0, 0, RngStream::User);
    let mut list = Vec::new();
    while list.len() < 2000 {
        let x = DVec3::new(rng.uniform() - 0.5, rng.uniform(), rng.uniform() - 0.5)
            * DVec3::new(0.076, 0.014, 0.076);
        if x.x.hypot(x.z) < 0.038 {
            list.push(ParticleSpec::new(x, 1e-3, bead).with_velocity(omega.cross(x)));
        }
    }
    let mut sim = Simulation::builder()
        .dt(5e-4)
        .domain(Domain::new(
            DVec3::new(-0.042, 0.0, -0.042),
            DVec3::new(0.042, 0.014, 0.042),
            [false, true, false],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(AddForcePlugin(c))
        .build()
        .unwrap();
    let mean_r = |sim: &mut Simulation| {
        let world = sim.world_mut();
        let r: Vec<f64> = world
            .query::<&Position>()
            .iter(world)
            .map(|x| x.0.x.hypot(x.0.z))
            .collect();
        r.iter().sum::<f64>() / r.len() as f64
    };
    let before = mean_r(&mut sim);
    sim.run(4000).unwrap();
    (before, mean_r(&mut sim))
}

#[test]
fn a_sampled_rigid_rotation_carries_particles_round_without_contracting_them() {
    for interpolate in [false, true] {
        let (before, after) = rotated_disc(interpolate);
        let rel = (after - before) / before;
        println!("interpolate {interpolate}: mean radius {before:.6} -> {after:.6} m ({rel:+.2e})");
        assert!(rel.abs() < 0.01, "interpolate {interpolate}: {rel:+.3e}");
    }
}

/// A 10×10×10 lattice of spheres 1 mm apart at rest, the `z < top` part of it.
fn lattice(top: f64) -> Vec<ParticleSpec> {
    let (_, bead) = common::materials(common::bead(0.5, 0.5));
    let mut list = Vec::new();
    for k in 0..10 {
        for j in 0..10 {
            for i in 0..10 {
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * 1e-3;
                if x.z < top {
                    list.push(ParticleSpec::new(x, 4e-4, bead));
                }
            }
        }
    }
    list
}

fn lattice_sim(
    list: Vec<ParticleSpec>,
    plugin: impl SimPlugin + 'static,
) -> Result<Simulation, SimError> {
    let (materials, _) = common::materials(common::bead(0.5, 0.5));
    Simulation::builder()
        .dt(1e-5)
        .domain(Domain::new(DVec3::ZERO, DVec3::splat(0.01), [false; 3]))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(plugin)
        .build()
}

#[test]
fn the_own_averaging_converges_where_the_live_state_matches_state_0_and_not_elsewhere() {
    use grist::euler::{
        CellSize, Deposition, EulerConfig, EulerField, EulerPlugin, Property, SteadyConfig,
        TemporalConfig, VolumeCorrection,
    };
    use grist::steady::OwnAveraging;
    let cells = CellSize::Absolute(2e-3);
    // state_0: the time averages of the full lattice at rest.
    let mut sample = lattice_sim(
        lattice(1.0),
        EulerPlugin(EulerConfig {
            id: "ss".into(),
            nevery: 1,
            cell_size: cells,
            region: None,
            properties: vec![Property::Vf, Property::Vel],
            deposition: Deposition::Center,
            cell_volume_correction: VolumeCorrection::Off,
            temporal: Some(TemporalConfig {
                weighting_factor: 0.1,
                favre: None,
            }),
            steady: None,
            display_proposed_values: false,
            diffusivity_window: None,
            diffusivity_reference: None,
        }),
    )
    .unwrap();
    sample.run(20).unwrap();
    let world = sample.world_mut();
    let f = world.query::<&EulerField>().single(world).unwrap();
    let state = TargetField::from_temporal(
        &f.grid,
        &f.layout,
        f.temporal.as_ref().unwrap(),
        RandomWalk::Off,
    )
    .unwrap();
    let forced = |top: f64, cells: CellSize| {
        let mut c = config(state.clone(), 1.0, false);
        c.averaging = Some(OwnAveraging {
            nevery: 2,
            cell_size: cells,
            properties: vec![Property::Vf, Property::Vel],
            deposition: Deposition::Center,
            cell_volume_correction: VolumeCorrection::Off,
            test: SteadyConfig {
                convergence_ratios: vec![0.9, 0.9],
                variances: vec![2.0, 2.0],
                nconverged: 3,
                window_size: 1,
            },
        });
        let mut sim = lattice_sim(lattice(top), AddForcePlugin(c)).map_err(|e| e.to_string())?;
        let sim = &mut sim;
        let mut converged_at = None;
        for _ in 0..10 {
            sim.step().unwrap();
            let s = sim.world().resource::<GlobalScalars>();
            if converged_at.is_none() && s.get("force.converged") == Some(1.0) {
                converged_at = Some(sim.clock().step);
            }
        }
        let s = sim.world().resource::<GlobalScalars>();
        Ok((converged_at, s.get("force.vf.ratio").unwrap()))
    };
    // The same lattice: every cell equals its mean (σ = 0, deviation 0); converged at the
    // third evaluation (steps 2, 4, 6).
    assert_eq!(forced(1.0, cells), Ok((Some(6), 1.0)));
    // The lower 6 mm only: the top two of five cell layers are empty, against vf > 0 there.
    let (at, ratio) = forced(6e-3, cells).unwrap();
    assert_eq!(at, None);
    assert!((ratio - 0.6).abs() < 1e-12, "vf ratio {ratio}");
    // A grid that differs from state_0's is refused, saying how.
    let e: String = forced(1.0, CellSize::Absolute(2.5e-3)).unwrap_err();
    assert!(
        e.contains("force.cell_size_absolute") && e.contains("spacing") && e.contains("dims"),
        "{e}"
    );
    assert!(!e.contains("origin"), "{e}");
}

/// Fraction of 4,000 particles, placed at random in the lower half of a periodic 1 cm box
/// (vf ≈ 0.5 there), still in that half after 2,000 steps of 1 ms through a steady state at
/// rest with `vf_ss` = 0.1 everywhere; the density correction with diffusivity `d` (m²/s).
fn lower_half_after(d: Option<f64>) -> f64 {
    use grist::steady::DensityCorrection;
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.01), 1e-3, "g").unwrap();
    let n = grid.len();
    let field = TargetField {
        grid,
        filled: vec![true; n],
        vf: vec![0.1; n],
        vel: vec![DVec3::ZERO; n],
        vel_var: vec![DVec3::ZERO; n],
        tau: Vec::new(),
        reference: None,
    };
    let mut c = config(field, 1.0, false);
    c.density = d.map(|diffusivity| DensityCorrection {
        diffusivity,
        time: 0.01,
    });
    let (materials, bead) = common::materials(common::bead(0.5, 0.5));
    let mut rng = CounterRng::new(4, 0, 0, RngStream::User);
    let list = (0..4000)
        .map(|_| {
            let x = DVec3::new(rng.uniform(), rng.uniform(), 0.5 * rng.uniform()) * 0.01;
            ParticleSpec::new(x, 1e-4 * 2.5, bead)
        })
        .collect();
    let mut sim = Simulation::builder()
        .dt(1e-3)
        .domain(Domain::new(DVec3::ZERO, DVec3::splat(0.01), [true; 3]))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(AddForcePlugin(c))
        .build()
        .unwrap();
    sim.run(2000).unwrap();
    let world = sim.world_mut();
    let z: Vec<f64> = world
        .query::<&Position>()
        .iter(world)
        .map(|x| x.0.z)
        .collect();
    z.iter().filter(|z| **z < 0.005).count() as f64 / z.len() as f64
}

#[test]
fn the_density_correction_spreads_an_overpacked_half_towards_the_steady_volume_fraction() {
    // Without it nothing moves the particles (u = 0); with it the lower half's excess flows
    // up: the slowest mode across the box relaxes in about (L/π)²/(D·φ) < 0.1 s (φ = vf/vf_ss
    // ≥ 2.6 here), much less than the 2 s run.
    assert_eq!(lower_half_after(None), 1.0);
    let spread = lower_half_after(Some(1e-4));
    println!("fraction in the lower half after 2 s: {spread:.3} (uniform: 0.5)");
    assert!((spread - 0.5).abs() < 0.05, "{spread}");
}
