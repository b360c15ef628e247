//! Bad input and broken states are reported, never panicked on.

mod common;

use common::*;
use grist::euler::{CellSize, EulerConfig, EulerPlugin, Property};
use grist::prelude::*;

fn one_particle(dt: f64, m: Material) -> Result<Simulation, SimError> {
    let (mats, id) = materials(m);
    Simulation::builder()
        .dt(dt)
        .domain(Domain::new(
            DVec3::splat(-1e-2),
            DVec3::splat(1e-2),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Particles(vec![ParticleSpec::new(
                DVec3::ZERO,
                5e-4,
                id,
            )])],
        })
        .plugin(ContactPlugin::default())
        .build()
}

/// Changes every particle's position and velocity between two steps, by `spoil(x, v)`.
fn spoil(sim: &mut Simulation, spoil: impl Fn(&mut DVec3, &mut DVec3)) {
    let world = sim.world_mut();
    let mut q = world.query::<(&mut Position, &mut Velocity)>();
    for (mut x, mut v) in q.iter_mut(world) {
        spoil(&mut x.0, &mut v.0);
    }
}

/// A non-finite velocity stops the run with an error naming the particle id and the step.
#[test]
fn non_finite_velocity_names_particle_and_step() {
    let mut sim = one_particle(1e-6, bead(0.5, 0.5)).unwrap();
    sim.run(5).unwrap();
    spoil(&mut sim, |_, v| v.x = f64::NAN);
    let err = sim.step().unwrap_err();
    assert_eq!(
        err,
        SimError::NonFinite {
            id: 0,
            step: 6,
            quantity: "position"
        }
    );
    assert!(err.to_string().contains("particle 0") && err.to_string().contains("step 6"));
    // The run stays stopped.
    assert!(sim.step().is_err());
}

/// A position set to -∞ between steps (along an axis that is not periodic, where the drift's
/// test has no box to compare with) stops the next step, naming the position.
#[test]
fn infinite_position_names_particle_and_step() {
    let mut sim = one_particle(1e-6, bead(0.5, 0.5)).unwrap();
    sim.run(3).unwrap();
    spoil(&mut sim, |x, _| x.y = f64::NEG_INFINITY);
    let err = sim.step().unwrap_err();
    assert_eq!(
        err,
        SimError::NonFinite {
            id: 0,
            step: 4,
            quantity: "position"
        }
    );
}

/// dt above the Rayleigh time is refused; above 20 % of it, warned about.
#[test]
fn rayleigh_time_check() {
    // r = 0.5 mm, ρ = 2500, Y = 1e7, ν = 0.3: T_R = 4.33e-5 s.
    let t_r = bead(0.5, 0.5).rayleigh_time(5e-4);
    assert!(rel(t_r, 4.33e-5) < 0.01, "{t_r}");
    match one_particle(1.1 * t_r, bead(0.5, 0.5)) {
        Err(SimError::TimestepTooLarge { material, .. }) => assert_eq!(material, "bead"),
        other => panic!("expected a timestep error, got {:?}", other.err()),
    }
    let sim = one_particle(0.5 * t_r, bead(0.5, 0.5)).unwrap();
    assert!(sim.warnings().iter().any(|w| w.contains("Rayleigh")));
    let sim = one_particle(0.1 * t_r, bead(0.5, 0.5)).unwrap();
    assert!(sim.warnings().is_empty());
}

/// Out-of-range material properties name the material and field.
#[test]
fn bad_material_names_field() {
    let mut m = bead(0.5, 0.5);
    m.restitution = 0.0;
    let err = one_particle(1e-6, m).err().unwrap();
    assert!(
        matches!(&err, SimError::Config { field, .. } if field == "materials.bead.restitution"),
        "{err}"
    );
    let mut m = bead(0.5, 0.5);
    m.poisson_ratio = 0.7;
    let err = one_particle(1e-6, m).err().unwrap();
    assert!(
        matches!(&err, SimError::Config { field, .. } if field == "materials.bead.poisson_ratio"),
        "{err}"
    );
}

/// A periodic axis shorter than twice the contact range is refused, naming the domain.
#[test]
fn periodic_box_too_small_is_refused() {
    let (mats, id) = materials(bead(0.5, 0.5));
    let err = Simulation::builder()
        .dt(1e-6)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(2e-3, 1e-2, 1e-2),
            [true, false, false],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Particles(vec![ParticleSpec::new(
                DVec3::splat(1e-3),
                5e-4,
                id,
            )])],
        })
        .plugin(ContactPlugin::default())
        .build()
        .err()
        .unwrap();
    assert!(
        matches!(&err, SimError::Config { field, .. } if field == "domain"),
        "{err}"
    );
}

/// Invalid insertion parameters name the command and field.
#[test]
fn bad_insertion_names_field() {
    let (mats, id) = materials(bead(0.5, 0.5));
    let err = Simulation::builder()
        .dt(1e-6)
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Pack {
                region: Region::Sphere {
                    center: DVec3::splat(0.5),
                    radius: 0.1,
                },
                target: PackTarget::VolumeFraction(0.9),
                template: Template::new(RadiusDistribution::Constant(1e-3), id),
                max_attempts: 10,
            }],
        })
        .build()
        .err()
        .unwrap();
    assert!(
        matches!(&err, SimError::Config { field, .. } if field == "insert[0].volume_fraction"),
        "{err}"
    );
}

/// A library user's plugin reports its keywords under its id (the scenario's under
/// `systems[k]`, `tests/scenarios/bad`), both from the plugin itself.
#[test]
fn a_plugin_built_from_code_names_its_keywords_under_its_id() {
    let (materials, _) = materials(bead(0.5, 0.5));
    let err = Simulation::builder()
        .dt(1e-6)
        .domain(Domain::new(DVec3::ZERO, DVec3::splat(0.01), [false; 3]))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![],
        })
        .plugin(EulerPlugin(EulerConfig::new(
            "cells",
            1,
            CellSize::Relative(2.0),
            vec![Property::Vf],
        )))
        .build()
        .err()
        .expect("no particles to take the cell size from");
    assert!(
        matches!(&err, SimError::Config { field, .. } if field == "cells.cell_size_relative"),
        "{err}"
    );
}
