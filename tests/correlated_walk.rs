//! The correlated random walk of `addforce/steadystate` (`random_walk: Correlated`) against
//! the Ornstein–Uhlenbeck process it implements: free particles in a uniform state of given `σ`
//! and `τ` and no mean flow spread with the analytic mean square displacement at any time
//! step, and their fluctuation keeps the variance `σ²`.

use glam::DVec3;
use grist::prelude::*;
use grist::steady::{
    AddForceConfig, AddForcePlugin, Fluctuation, RandomWalk, StateSource, TargetField,
    fluctuation::mean_square_displacement,
};

mod common;

/// A uniform state over the 10 mm box: no mean flow, velocity variance `σ²` and correlation
/// time `τ` in every component.
fn uniform(sigma: f64, tau: f64) -> TargetField {
    let field = common::uniform_field(DVec3::ZERO, DVec3::splat(sigma * sigma));
    TargetField {
        tau: vec![DVec3::splat(tau); field.grid.len()],
        ..field
    }
}

fn walk(field: TargetField) -> AddForceConfig {
    AddForceConfig {
        id: "walk".into(),
        group: None,
        region: None,
        state_0: StateSource::Field(Box::new(field)),
        force_vel_factor: 1.0,
        random_walk: RandomWalk::Correlated,
        interpolate: false,
        boundary: None,
        averaging: None,
        density: None,
    }
}

fn gas(n: usize, c: AddForceConfig, dt: f64, threads: usize) -> Simulation {
    common::forced_gas(n, 1e-5, DVec3::ZERO, AddForcePlugin(c), dt, threads)
}

/// Positions and normalised fluctuations, by id.
fn state(sim: &mut Simulation) -> Vec<(u64, DVec3, DVec3)> {
    let world = sim.world_mut();
    let mut v: Vec<_> = world
        .query::<(&ParticleId, &Position, &Fluctuation)>()
        .iter(world)
        .map(|(i, x, f)| (i.0, x.0, f.0))
        .collect();
    v.sort_by_key(|r| r.0);
    v
}

/// 40,000 particles (a variance of 40,000 samples is good to 0.7 %), `σ = 0.05 m/s`,
/// `τ = 2 ms`, for 20 τ: at `dt = τ/20`, `τ` and `5τ` the mean square displacement per
/// component follows `2σ²τ[t − τ(1 − e^{−t/τ})]` within 3 % at four times, and the
/// fluctuation's variance is `σ²` within 3 %. The displacement of a step
/// is applied by the next step's drift (velocity Verlet), so the curve starts after step 1.
#[test]
fn free_particles_spread_as_the_ornstein_uhlenbeck_process_at_any_time_step() {
    let (sigma, tau, n) = (0.05, 2e-3, 40_000);
    for dt in [tau / 20.0, tau, 5.0 * tau] {
        let mut sim = gas(n, walk(uniform(sigma, tau)), dt, 1);
        sim.step().unwrap();
        let start = state(&mut sim);
        assert_eq!(start.len(), n, "every particle carries a fluctuation");
        let mut last: Vec<DVec3> = start.iter().map(|s| s.1).collect();
        let mut moved = vec![DVec3::ZERO; n];
        let domain = *sim.world_mut().resource::<Domain>();
        let steps = (20.0 * tau / dt).round() as usize;
        for k in 1..=steps {
            sim.step().unwrap();
            let now = state(&mut sim);
            for (i, s) in now.iter().enumerate() {
                moved[i] += domain.minimum_image(s.1 - last[i]);
                last[i] = s.1;
            }
            if k % (steps / 4).max(1) != 0 {
                continue;
            }
            let t = k as f64 * dt;
            let exact = mean_square_displacement(sigma, tau, t);
            for a in 0..3 {
                let msd = moved.iter().map(|d| d[a] * d[a]).sum::<f64>() / n as f64;
                let var = now.iter().map(|s| s.2[a] * s.2[a]).sum::<f64>() / n as f64;
                println!(
                    "dt = {dt:.1e} s, t = {t:.4} s, axis {a}: MSD {:+.4} against the curve, variance {:+.4} against σ²",
                    msd / exact - 1.0,
                    var - 1.0
                );
                assert!(
                    (msd / exact - 1.0).abs() < 0.03,
                    "dt {dt:e}, t {t:e}, axis {a}: {msd:e} vs {exact:e}"
                );
                assert!(
                    (var - 1.0).abs() < 0.03,
                    "dt {dt:e}, axis {a}: variance {var}"
                );
            }
        }
    }
}

/// Where the state has no sampled `τ` the walk is off and the fluctuation is kept as it was;
/// one and two threads give the same bits.
#[test]
fn no_walk_where_tau_was_not_sampled_and_the_same_bits_on_two_threads() {
    let mut field = uniform(0.05, 2e-3);
    for t in field.tau.iter_mut() {
        t.y = 0.0;
    }
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut sim = gas(2_000, walk(field.clone()), 1e-3, threads);
        sim.step().unwrap();
        let before = state(&mut sim);
        sim.run(10).unwrap();
        let after = state(&mut sim);
        for (b, a) in before.iter().zip(&after) {
            assert_eq!(b.2.y, a.2.y, "the y fluctuation is kept");
            assert!((b.1.y - a.1.y).abs() < 1e-15, "no y displacement");
            assert_ne!(b.2.x, a.2.x, "the x fluctuation moves");
        }
        runs.push(after);
    }
    assert_eq!(runs[0], runs[1], "1 and 2 threads differ");
}

/// With `interpolate: true` the walk takes `σ` and `τ` interpolated at the particle and builds
/// its update there: in a uniform state it spreads as the same process (within 3 % at `τ`).
#[test]
fn the_interpolated_walk_spreads_as_the_same_process() {
    let (sigma, tau, n) = (0.05, 2e-3, 40_000);
    let mut c = walk(uniform(sigma, tau));
    c.interpolate = true;
    let dt = tau;
    let mut sim = gas(n, c, dt, 2);
    sim.step().unwrap();
    let start = state(&mut sim);
    let mut last: Vec<DVec3> = start.iter().map(|s| s.1).collect();
    let mut moved = vec![DVec3::ZERO; n];
    let domain = *sim.world_mut().resource::<Domain>();
    let steps = 20;
    for _ in 0..steps {
        sim.step().unwrap();
        for (i, s) in state(&mut sim).iter().enumerate() {
            moved[i] += domain.minimum_image(s.1 - last[i]);
            last[i] = s.1;
        }
    }
    let exact = mean_square_displacement(sigma, tau, steps as f64 * dt);
    for a in 0..3 {
        let msd = moved.iter().map(|d| d[a] * d[a]).sum::<f64>() / n as f64;
        println!(
            "interpolated, axis {a}: MSD {:+.4} against the curve",
            msd / exact - 1.0
        );
        assert!(
            (msd / exact - 1.0).abs() < 0.03,
            "axis {a}: {msd:e} vs {exact:e}"
        );
    }
}
