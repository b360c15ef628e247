//! Shared set-up for the physics tests.
#![allow(dead_code)]

use grist::euler::EulerGrid;
use grist::prelude::*;
use grist::steady::{AddForceConfig, RandomWalk, StateSource, TargetField};

/// The peer benchmark's grain: d = 1 mm glass-like beads, Y = 1e7 Pa, ν = 0.3.
pub fn bead(restitution: f64, friction: f64) -> Material {
    Material {
        density: 2500.0,
        youngs_modulus: 1e7,
        poisson_ratio: 0.3,
        restitution,
        friction,
        rolling_friction: 0.0,
    }
}

/// A materials table with one material `bead`.
pub fn materials(m: Material) -> (Materials, MaterialId) {
    let mut t = Materials::default();
    let id = t.add("bead", m);
    (t, id)
}

/// Relative difference `|a - b| / |b|`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The state of particle `id`: (position, velocity, angular velocity).
pub fn particle(sim: &mut Simulation, id: u64) -> (DVec3, DVec3, DVec3) {
    let world = sim.world_mut();
    let mut q = world.query::<(&ParticleId, &Position, &Velocity, &Omega)>();
    q.iter(world)
        .find(|r| r.0.0 == id)
        .map(|(_, x, v, w)| (x.0, v.0, w.0))
        .expect("particle exists")
}

/// A random packing of `template` grains in the box `[lo, hi]` (m) to `target`, with the
/// usual 1000 tries a grain.
pub fn pack_box(lo: DVec3, hi: DVec3, target: PackTarget, template: Template) -> Insert {
    Insert::Pack {
        region: Region::Box { lo, hi },
        target,
        template,
        max_attempts: 1000,
    }
}

/// A box `l` × `l` × 40 mm (m) periodic in x and y, with a floor at z = 0, packed with
/// `target` grains of `template` between 0.5 mm and `top` (m), all of `bead(0.5, 0.5)`
/// (material 0), at steps of 5 µs. Contacts and gravity are the caller's.
pub fn floored_box(l: f64, top: f64, target: PackTarget, template: Template) -> SimulationBuilder {
    let (mats, bead_id) = materials(bead(0.5, 0.5));
    Simulation::builder()
        .dt(5e-6)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(l, l, 0.04),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead_id)],
            insert: vec![pack_box(
                DVec3::new(0.0, 0.0, 5e-4),
                DVec3::new(l, l, top),
                target,
                template,
            )],
        })
}

/// Earth gravity along −z.
pub fn earth_gravity() -> GravityPlugin {
    GravityPlugin {
        g: DVec3::new(0.0, 0.0, -9.81),
    }
}

/// A contact-free gas for the forcing tests: `n` beads of radius `r` (m) placed at random
/// in the periodic 10 mm box, moving at `v0` (m/s), driven by the plugin `force`, with
/// steps of `dt` (s) on `threads` threads.
pub fn forced_gas(
    n: usize,
    r: f64,
    v0: DVec3,
    force: impl SimPlugin + 'static,
    dt: f64,
    threads: usize,
) -> Simulation {
    let (materials, bead) = materials(self::bead(0.5, 0.5));
    let mut rng = CounterRng::new(3, 0, 0, RngStream::User);
    let list = (0..n)
        .map(|_| {
            let x = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.01;
            ParticleSpec::new(x, r, bead).with_velocity(v0)
        })
        .collect();
    Simulation::builder()
        .dt(dt)
        .seed(17)
        .threads(threads)
        .domain(Domain::new(DVec3::ZERO, DVec3::splat(0.01), [true; 3]))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(force)
        .build()
        .unwrap()
}

/// A uniform steady state over the 10 mm box on cells of 2 mm: mean velocity `u` (m/s),
/// velocity variance `var` (m²/s²), volume fraction 0.5.
pub fn uniform_field(u: DVec3, var: DVec3) -> TargetField {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.01), 2e-3, "g").unwrap();
    let n = grid.len();
    TargetField {
        grid,
        filled: vec![true; n],
        vf: vec![0.5; n],
        vel: vec![u; n],
        vel_var: vec![var; n],
        tau: Vec::new(),
        reference: None,
    }
}

/// A forcing system `force` on `field` with `fvf` and the white walk on or off, nothing else.
pub fn forcing(field: TargetField, fvf: f64, random_walk: bool) -> AddForceConfig {
    AddForceConfig {
        id: "force".into(),
        group: None,
        region: None,
        state_0: StateSource::Field(Box::new(field)),
        force_vel_factor: fvf,
        random_walk: if random_walk {
            RandomWalk::White
        } else {
            RandomWalk::Off
        },
        interpolate: false,
        boundary: None,
        averaging: None,
        density: None,
    }
}
