//! Normal impacts: restitution, momentum and Hertz contact duration.

mod common;

use common::*;
use grist::prelude::*;

const R: f64 = 5e-4;

fn plane_impact(e: f64) -> f64 {
    // As ../shared/peers/liggghts/in.impact: d = 1 mm at z = 0.6 mm, 1 m/s down, dt = 1e-7 s,
    // no gravity, 4000 steps.
    let (mats, bead_id) = materials(bead(e, 0.5));
    let mut sim = Simulation::builder()
        .dt(1e-7)
        .domain(Domain::new(
            DVec3::new(-5e-3, -5e-3, 0.0),
            DVec3::new(5e-3, 5e-3, 1e-2),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead_id)],
            insert: vec![Insert::Particles(vec![
                ParticleSpec::new(DVec3::new(0.0, 0.0, 6e-4), R, bead_id)
                    .with_velocity(DVec3::new(0.0, 0.0, -1.0)),
            ])],
        })
        .plugin(ContactPlugin::default())
        .build()
        .unwrap();
    sim.run(4000).unwrap();
    let (x, v, _) = particle(&mut sim, 0);
    assert!(x.z > R, "the sphere has left the plane");
    v.z / 1.0
}

/// Rebound/impact speed ratio on a plane within 1 % of e (LIGGGHTS 3.8: 0.2999, 0.4999, 0.9000).
#[test]
fn plane_impact_restitution_within_1_percent() {
    for e in [0.3, 0.5, 0.9] {
        let ratio = plane_impact(e);
        eprintln!("plane impact e = {e}: rebound ratio {ratio:.5}");
        assert!(rel(ratio, e) < 0.01, "e = {e}: rebound ratio {ratio}");
    }
}

struct HeadOn {
    ratio: f64,
    momentum_error: f64,
    contact_steps: u64,
}

fn head_on(e: f64, v: f64, dt: f64) -> HeadOn {
    let (mats, bead_id) = materials(bead(e, 0.5));
    let gap = 1e-5;
    let mut sim = Simulation::builder()
        .dt(dt)
        .domain(Domain::new(
            DVec3::splat(-5e-3),
            DVec3::splat(5e-3),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![],
            insert: vec![Insert::Particles(vec![
                ParticleSpec::new(DVec3::new(-R - gap, 0.0, 0.0), R, bead_id)
                    .with_velocity(DVec3::new(0.5 * v, 0.0, 0.0)),
                ParticleSpec::new(DVec3::new(R + gap, 0.0, 0.0), R, bead_id)
                    .with_velocity(DVec3::new(-0.5 * v, 0.0, 0.0)),
            ])],
        })
        .plugin(ContactPlugin::default())
        .build()
        .unwrap();
    let p0 = grist::dem::measure::momentum(sim.world_mut());
    let m = Mass::sphere(R, 2500.0).0;
    let scale = m * v;
    let (mut contact_steps, mut worst) = (0, 0.0f64);
    for _ in 0..20_000 {
        sim.step().unwrap();
        let p = grist::dem::measure::momentum(sim.world_mut());
        worst = worst.max((p - p0).length() / scale);
        if !grist::dem::contact::pairs_in_contact(sim.world()).is_empty() {
            contact_steps += 1;
        }
    }
    let (_, va, _) = particle(&mut sim, 0);
    let (_, vb, _) = particle(&mut sim, 1);
    HeadOn {
        ratio: (vb.x - va.x) / v,
        momentum_error: worst,
        contact_steps,
    }
}

/// Two equal spheres colliding head-on: relative rebound speed within 1 % of e, and total
/// momentum conserved to 1e-12 of `m·v` at every step.
#[test]
fn head_on_restitution_and_momentum() {
    for e in [0.3, 0.5, 0.9] {
        let h = head_on(e, 1.0, 1e-7);
        eprintln!(
            "head-on e = {e}: ratio {:.5}, momentum error {:e}",
            h.ratio, h.momentum_error
        );
        assert!(rel(h.ratio, e) < 0.01, "e = {e}: ratio {}", h.ratio);
        assert!(
            h.momentum_error < 1e-12,
            "momentum drift {}",
            h.momentum_error
        );
    }
}

/// Elastic Hertz contact lasts `2.87·(m*²/(R*·Y*²·v))^{1/5}` (Johnson), within 3 %.
#[test]
fn hertz_contact_duration_within_3_percent() {
    let dt = 1e-8;
    let v = 1.0;
    let h = head_on(1.0, v, dt);
    let m = Mass::sphere(R, 2500.0).0;
    let m_star = 0.5 * m;
    let r_star = 0.5 * R;
    let y_star = 1e7 / (2.0 * (1.0 - 0.09));
    let analytic = 2.87 * (m_star * m_star / (r_star * y_star * y_star * v)).powf(0.2);
    let measured = h.contact_steps as f64 * dt;
    eprintln!("contact duration {measured:e} s, analytic {analytic:e} s");
    assert!(
        rel(measured, analytic) < 0.03,
        "duration {measured:e} vs {analytic:e}"
    );
    assert!(
        rel(h.ratio, 1.0) < 1e-3,
        "elastic rebound ratio {}",
        h.ratio
    );
}
