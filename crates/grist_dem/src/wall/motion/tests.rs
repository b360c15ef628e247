//! Wall motion against its closed form: a wiggle's shift and velocity, a turning mesh against
//! the same triangles turned beforehand, and a riggle back where it started after a period.

use std::f64::consts::TAU;

use glam::{DQuat, DVec3};

use super::*;
use crate::{material::MaterialId, mesh::TriMesh};

/// A square of two triangles in the plane `z = 0`, `[-0.1, 0.1]²` m, turned by `q` about the
/// origin.
fn square(q: DQuat) -> TriMesh {
    let c = [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)]
        .map(|(x, y)| q * DVec3::new(x, y, 0.0));
    TriMesh::new(vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]).unwrap()
}

/// Steps `wall` by `dt` (s) from step `from` to step `to`.
fn run(wall: &mut Wall, from: u64, to: u64, dt: f64) {
    for step in from + 1..=to {
        wall.advance_to(step as f64 * dt, dt);
    }
}

/// A wiggling plane is where `amplitude·sin(2πt/T)` puts it, to round-off, and its surface
/// moves at the derivative.
#[test]
fn a_wiggle_shifts_the_wall_by_its_sine() {
    let (amplitude, period, dt) = (DVec3::new(0.0, 0.0, 2e-3), 0.01, 1e-5);
    let mut wall = Wall::plane("floor", DVec3::ZERO, DVec3::Z, MaterialId(0))
        .oscillating(Oscillation::Wiggle { amplitude, period });
    for n in [1, 137, 250, 777] {
        let mut w = wall.clone();
        run(&mut w, 0, n, dt);
        let t = n as f64 * dt;
        let WallShape::Plane { point, .. } = w.shape else {
            unreachable!()
        };
        assert!((point - amplitude * (TAU * t / period).sin()).length() < 1e-15);
        let expect = amplitude * TAU / period * (TAU * t / period).cos();
        assert!((w.surface_velocity(DVec3::ZERO) - expect).length() < 1e-12);
    }
    run(&mut wall, 0, 1000, dt);
    let WallShape::Plane { point, .. } = wall.shape else {
        unreachable!()
    };
    assert!(point.length() < 1e-15, "one period: back at the start");
}

/// A mesh turned by its angular velocity for a while touches a sphere as the same triangles
/// turned beforehand do (to 1e-12 m), with the surface velocity `ω × (p − centre)`.
#[test]
fn a_turning_mesh_touches_as_the_turned_triangles_do() {
    let (w, dt, n) = (DVec3::new(3.0, -1.0, 2.0), 1e-4, 1234);
    let center = DVec3::new(0.01, 0.0, -0.02);
    let mut moving = Wall::mesh("m", square(DQuat::IDENTITY), center, MaterialId(0)).rotating(w);
    run(&mut moving, 0, n, dt);
    let q = DQuat::from_scaled_axis(w * (n as f64 * dt));
    let turned = TriMesh::new(
        (square(DQuat::IDENTITY).triangles().iter())
            .map(|t| t.map(|v| q * (v - center) + center))
            .collect(),
    )
    .unwrap();
    let still = Wall::mesh("s", turned, center, MaterialId(0));
    let mut hits = 0;
    for k in 0..200 {
        let s = (k as f64 * 0.37).sin_cos();
        let x = q * DVec3::new(0.08 * s.0, 0.08 * s.1, 0.0) + q * DVec3::Z * 4e-3 * s.0;
        let (a, b) = (moving.touch(x, 5e-3), still.touch(x, 5e-3));
        assert_eq!(a.is_some(), b.is_some(), "sphere {k}");
        if let (Some(a), Some(b)) = (a, b) {
            hits += 1;
            assert!((a.overlap - b.overlap).abs() < 1e-12, "sphere {k}");
            assert!((a.normal - b.normal).length() < 1e-12, "sphere {k}");
            let p = x - (5e-3 - a.overlap) * a.normal;
            assert!((a.surface_velocity - w.cross(p - center)).length() < 1e-9);
        }
    }
    assert!(hits > 100, "{hits} of 200 spheres touched");
}

/// A riggle turns the mesh and back: after a whole period it is where it started, and its
/// angular velocity at time zero is the amplitude times `2π / period`, about its axis.
#[test]
fn a_riggle_turns_back_after_a_period() {
    let (axis, amplitude_deg, period, dt) = (DVec3::new(1.0, 1.0, 0.0), 10.0, 0.02, 1e-5);
    let riggle = Oscillation::Riggle {
        axis,
        amplitude_deg,
        period,
    };
    let mut wall =
        Wall::mesh("m", square(DQuat::IDENTITY), DVec3::ZERO, MaterialId(0)).oscillating(riggle);
    let rate = amplitude_deg.to_radians() * TAU / period;
    assert!((wall.rates().1 - axis.normalize() * rate).length() < 1e-12);
    run(&mut wall, 0, 500, dt);
    let WallShape::Mesh { turn, .. } = wall.shape else {
        unreachable!()
    };
    let (got, angle) = turn.to_axis_angle();
    assert!(
        (angle - amplitude_deg.to_radians()).abs() < 1e-12,
        "a quarter period: the top"
    );
    assert!((got - axis.normalize()).length() < 1e-12);
    run(&mut wall, 500, 2000, dt);
    let WallShape::Mesh { turn, .. } = wall.shape else {
        unreachable!()
    };
    assert!(turn.angle_between(DQuat::IDENTITY) < 1e-12, "{turn:?}");
}
