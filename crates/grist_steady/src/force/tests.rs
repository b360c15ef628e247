//! The forcing's unit tests: its keyword checks and its force on a uniform field.

use super::*;
use glam::DVec3;
use grist_core::{CounterRng, Omega, Torque};

/// A uniform steady state over a 10 mm box: velocity `u`, volume fraction 0.5, cells of
/// 2 mm.
fn uniform(u: DVec3) -> TargetField {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.01), 2e-3, "g").unwrap();
    let n = grid.len();
    TargetField {
        grid,
        filled: vec![true; n],
        vf: vec![0.5; n],
        vel: vec![u; n],
        vel_var: vec![DVec3::splat(1e-4); n],
        tau: Vec::new(),
        reference: None,
    }
}

fn config(field: TargetField, fvf: f64) -> AddForceConfig {
    AddForceConfig {
        id: "force".into(),
        group: None,
        region: None,
        state_0: StateSource::Field(Box::new(field)),
        force_vel_factor: fvf,
        random_walk: RandomWalk::Off,
        interpolate: false,
        boundary: None,
        averaging: None,
        density: None,
    }
}

/// One step of the forcing alone on beads of random velocities: each gets the force of
/// the reference, `F = fvf·m·(u − v)/dt`, which removes the fraction `fvf` of its
/// velocity error in one step (to round-off), and the same bits on 1 and 2 threads.
#[test]
fn the_force_removes_the_fraction_fvf_of_the_velocity_error() {
    let (u, dt, fvf) = (DVec3::new(0.1, -0.05, 0.02), 1e-4, 0.3);
    let run = |threads: usize| {
        let mut sim = Simulation::builder()
            .dt(dt)
            .threads(threads)
            .domain(Domain::new(DVec3::ZERO, DVec3::splat(0.01), [true; 3]))
            .plugin(AddForcePlugin(config(uniform(u), fvf)))
            .build()
            .unwrap();
        let mut rng = CounterRng::new(5, 0, 0, RngStream::User);
        let mut r = move || rng.uniform();
        for id in 0..200u64 {
            let x = DVec3::new(r(), r(), r()) * 0.01;
            let v = DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5);
            sim.world_mut().spawn((
                ParticleId(id),
                Position(x),
                Velocity(v),
                Omega(DVec3::ZERO),
                Force(DVec3::ZERO),
                Torque(DVec3::ZERO),
                Radius(2e-4),
                Mass(1e-6 * (1.0 + r())),
            ));
        }
        sim.step().unwrap();
        let world = sim.world_mut();
        let mut q = world.query::<(&ParticleId, &Velocity, &Mass, &Force)>();
        let mut out: Vec<_> = q
            .iter(world)
            .map(|(id, v, m, f)| (id.0, v.0, m.0, f.0))
            .collect();
        out.sort_by_key(|p| p.0);
        out
    };
    let one = run(1);
    for &(id, v, m, f) in &one {
        let want = fvf * m * (u - v) / dt;
        assert!(
            (f - want).length() <= 1e-12 * want.length(),
            "{id}: {f} against {want}"
        );
        // The velocity error after the kick: (1 − fvf) of what it was.
        let after = v + f * dt / m;
        let err = (after - u).length() - (1.0 - fvf) * (v - u).length();
        assert!(err.abs() < 1e-12, "{id}: {err}");
    }
    let bits = |o: &[(u64, DVec3, f64, DVec3)]| {
        o.iter()
            .map(|p| p.3.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&one), bits(&run(2)));
}

/// The keywords are checked where they are given: `fvf` outside [0, 1], a non-finite
/// boundary factor and a negative density diffusivity each name their keyword.
#[test]
fn out_of_range_keywords_name_their_path() {
    let field = uniform(DVec3::ZERO);
    let mut c = config(field, 1.5);
    let path = |c: &AddForceConfig| match c.validate("systems[3]") {
        Err(SimError::Config { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    assert_eq!(path(&c), "systems[3].force_vel_factor");
    c.force_vel_factor = 1.0;
    c.boundary = Some(BoundaryForce {
        limit: 0.3,
        factor: f64::NAN,
    });
    assert_eq!(path(&c), "systems[3].force_boundary_vf[1]");
    c.boundary = None;
    c.density = Some(DensityCorrection {
        diffusivity: -1.0,
        time: 0.1,
    });
    assert_eq!(path(&c), "systems[3].force_density_vf[0]");
    c.density = None;
    assert_eq!(c.validate("systems[3]"), Ok(()));
}
