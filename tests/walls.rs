//! Moving and curved walls, the Hooke model and rolling resistance.

mod common;

use common::*;
use grist::prelude::*;

const R: f64 = 5e-4;

fn single(
    wall: Wall,
    p: ParticleSpec,
    material: Material,
    contact: ContactConfig,
    gravity: DVec3,
    dt: f64,
) -> Simulation {
    let (mats, _) = materials(material);
    Simulation::builder()
        .dt(dt)
        .domain(Domain::new(
            DVec3::splat(-0.5),
            DVec3::splat(0.5),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![wall],
            insert: vec![Insert::Particles(vec![p])],
        })
        .plugin(ContactPlugin(contact))
        .plugin(GravityPlugin { g: gravity })
        .build()
        .unwrap()
}

/// A sphere at rest dropped on a conveyor (a plane translating along itself at `u`) ends
/// rolling without slip at 2/7 of the belt speed: the wall's surface velocity enters the
/// tangential force. Within 2 %.
#[test]
fn conveyor_plane_drives_sphere_to_two_sevenths() {
    let id = MaterialId(0);
    let u = 0.1;
    let belt = Wall::plane("belt", DVec3::ZERO, DVec3::Z, id).moving(DVec3::new(u, 0.0, 0.0));
    let mut sim = single(
        belt,
        ParticleSpec::new(DVec3::new(0.0, 0.0, R), R, id),
        bead(0.5, 0.5),
        ContactConfig::default(),
        DVec3::new(0.0, 0.0, -9.81),
        2e-6,
    );
    sim.run(30_000).unwrap();
    let (_, v, w) = particle(&mut sim, 0);
    eprintln!("conveyor: v/u = {:.5} (2/7 = {:.5})", v.x / u, 2.0 / 7.0);
    assert!(rel(v.x / u, 2.0 / 7.0) < 0.02, "v = {v}");
    // No slip: contact point moves with the belt, v_x - ω_y·r = u.
    assert!(
        rel(v.x - w.y * R, u) < 0.02,
        "slip: {} vs {u}",
        v.x - w.y * R
    );
}

/// Impact on the outside of a cylinder and on the inside of a drum: rebound ratio within 1 %
/// of e along the radius.
#[test]
fn cylinder_impacts_restitute() {
    let id = MaterialId(0);
    for inside in [false, true] {
        let (x0, v0) = if inside {
            (
                DVec3::new(0.0099 - R - 1e-5, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
            )
        } else {
            (
                DVec3::new(0.01 + R + 1e-5, 0.0, 0.0),
                DVec3::new(-1.0, 0.0, 0.0),
            )
        };
        let radius = if inside { 0.0099 } else { 0.01 };
        let mut sim = single(
            Wall::cylinder("c", Axis::Z, DVec3::ZERO, radius, inside, id),
            ParticleSpec::new(x0, R, id).with_velocity(v0),
            bead(0.5, 0.5),
            ContactConfig::default(),
            DVec3::ZERO,
            1e-7,
        );
        sim.run(4000).unwrap();
        let (_, v, _) = particle(&mut sim, 0);
        let ratio = -v.x / v0.x;
        eprintln!("cylinder inside={inside}: rebound ratio {ratio:.5}");
        assert!(rel(ratio, 0.5) < 0.01, "inside = {inside}: {ratio}");
    }
}

/// The Hooke (linear spring-dashpot) model restitutes e on a plane within 1 %.
#[test]
fn hooke_impact_restitution() {
    let id = MaterialId(0);
    for e in [0.3, 0.7] {
        let mut sim = single(
            Wall::plane("floor", DVec3::ZERO, DVec3::Z, id),
            ParticleSpec::new(DVec3::new(0.0, 0.0, 6e-4), R, id)
                .with_velocity(DVec3::new(0.0, 0.0, -1.0)),
            bead(e, 0.5),
            ContactConfig {
                model: ContactModel::Hooke {
                    characteristic_velocity: 1.0,
                },
                skin: 2e-4,
                ..ContactConfig::default()
            },
            DVec3::ZERO,
            1e-7,
        );
        sim.run(4000).unwrap();
        let (_, v, _) = particle(&mut sim, 0);
        eprintln!("hooke e = {e}: rebound ratio {:.5}", v.z);
        assert!(rel(v.z, e) < 0.01, "e = {e}: {}", v.z);
    }
}

/// With constant-directional-torque rolling friction `μ_r` a sphere rolling on a plane
/// decelerates at `5/7·μ_r·g`; within 3 %.
#[test]
fn rolling_friction_decelerates_at_five_sevenths_mu_r_g() {
    let id = MaterialId(0);
    let mut m = bead(0.5, 0.5);
    m.rolling_friction = 0.05;
    let g = 9.81;
    let v0 = 0.1;
    let mut sim = single(
        Wall::plane("floor", DVec3::ZERO, DVec3::Z, id),
        ParticleSpec::new(DVec3::new(0.0, 0.0, R), R, id),
        m,
        ContactConfig::default(),
        DVec3::new(0.0, 0.0, -g),
        2e-6,
    );
    sim.run(10_000).unwrap();
    {
        let world = sim.world_mut();
        let mut q = world.query::<(&mut Velocity, &mut Omega)>();
        for (mut v, mut w) in q.iter_mut(world) {
            v.0 = DVec3::new(v0, 0.0, 0.0);
            w.0 = DVec3::new(0.0, v0 / R, 0.0);
        }
    }
    sim.run(5_000).unwrap();
    let (_, va, _) = particle(&mut sim, 0);
    let t = 0.05;
    sim.run((t / 2e-6) as u64).unwrap();
    let (_, vb, _) = particle(&mut sim, 0);
    let decel = (va.x - vb.x) / t;
    let expected = 5.0 / 7.0 * 0.05 * g;
    eprintln!("rolling friction: deceleration {decel:.5} m/s², expected {expected:.5}");
    assert!(rel(decel, expected) < 0.03, "{decel} vs {expected}");
}

/// A sphere bouncing elastically (e = 1, μ = 0) inside a box wall stays inside and keeps its
/// speed to 1e-6 (relative) after many wall impacts on all six faces.
#[test]
fn elastic_sphere_stays_in_box() {
    let id = MaterialId(0);
    let (mats, _) = materials(bead(1.0, 0.0));
    let lo = DVec3::splat(-2e-3);
    let hi = DVec3::splat(2e-3);
    let v0 = DVec3::new(0.7, -0.5, 0.4);
    let mut sim = Simulation::builder()
        .dt(1e-7)
        .domain(Domain::new(
            DVec3::splat(-0.01),
            DVec3::splat(0.01),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: Wall::cuboid("box", lo, hi, id),
            insert: vec![Insert::Particles(vec![
                ParticleSpec::new(DVec3::ZERO, R, id).with_velocity(v0),
            ])],
        })
        .plugin(ContactPlugin::default())
        .build()
        .unwrap();
    let mut inside = true;
    for _ in 0..200 {
        sim.run(1000).unwrap();
        let (x, _, _) = particle(&mut sim, 0);
        inside &= (0..3).all(|a| x[a] > lo[a] && x[a] < hi[a]);
    }
    let (_, v, _) = particle(&mut sim, 0);
    // 0.02 s at ~0.5 m/s per axis over 3.0 mm of free path: a dozen impacts per axis.
    assert!(inside, "left the box");
    assert!(
        rel(v.length(), v0.length()) < 1e-6,
        "speed {} vs {}",
        v.length(),
        v0.length()
    );
    assert!(
        v.x.signum() != 0.0 && (v.x.abs() - 0.7).abs() < 1e-6,
        "v = {v}"
    );
}
