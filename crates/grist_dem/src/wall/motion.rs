//! How walls move: a constant velocity, a constant angular velocity, and an oscillation on
//! top of them (LIGGGHTS `fix move/mesh linear`, `rotate`, `wiggle` and `riggle`).
//!
//! A wall's position is advanced once per step ([`move_walls`]) by the displacement of its
//! motion over the step, so that a restart file, which keeps the position, resumes it to the
//! bit. A mesh turns: its triangles stay in their loaded frame and its accumulated rotation
//! ([`WallShape::Mesh`]'s `turn`) maps that frame to the world, so the triangle bins are never
//! rebuilt. A plane or a cylinder does not turn: its angular velocity spins its surface only
//! (a cylinder is its own image under a turn about its axis).

use std::f64::consts::TAU;

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3};
use grist_core::{SimClock, SimError, check};

use super::{Wall, WallShape, Walls};

/// An oscillation of a wall about where its steady motion puts it, `sin(2π t / period)` in
/// time `t` (s) from the start of the run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Oscillation {
    /// `Wiggle(amplitude, period)`: a shift by `amplitude·sin(2π t / period)` (m), as
    /// LIGGGHTS `move/mesh wiggle` (a shaken box, a vibrated floor).
    Wiggle {
        /// Largest shift, m.
        amplitude: DVec3,
        /// Period, s (> 0).
        period: f64,
    },
    /// `Riggle(axis, amplitude_deg, period)`: a turn about `axis` through the wall's centre
    /// by `amplitude_deg·sin(2π t / period)` degrees, as LIGGGHTS `move/mesh riggle` (a
    /// rocking blade). Mesh walls only.
    Riggle {
        /// Axis direction (any length but zero).
        axis: DVec3,
        /// Largest angle, degrees.
        amplitude_deg: f64,
        /// Period, s (> 0).
        period: f64,
    },
}

impl Oscillation {
    /// Checks the fields, errors naming them as `field` gives them
    /// (`walls[2].oscillation.period`).
    pub fn validate(&self, field: &dyn Fn(&str) -> String) -> Result<(), SimError> {
        match *self {
            Oscillation::Wiggle { amplitude, period } => {
                check::finite(&field("amplitude"), amplitude)?;
                check::positive(&field("period"), period, "s")
            }
            Oscillation::Riggle {
                axis,
                amplitude_deg,
                period,
            } => {
                check::finite(&field("axis"), axis)?;
                if axis.length() == 0.0 {
                    return Err(SimError::config(field("axis"), "must not be zero"));
                }
                check::finite_scalar(&field("amplitude_deg"), amplitude_deg)?;
                check::positive(&field("period"), period, "s")
            }
        }
    }

    /// The shift (m) and the turn (rad, about [`Oscillation::axis`]) at time `t` (s).
    fn at(&self, t: f64) -> (DVec3, f64) {
        match *self {
            Oscillation::Wiggle { amplitude, period } => {
                (amplitude * (TAU * t / period).sin(), 0.0)
            }
            Oscillation::Riggle {
                amplitude_deg,
                period,
                ..
            } => (
                DVec3::ZERO,
                amplitude_deg.to_radians() * (TAU * t / period).sin(),
            ),
        }
    }

    /// The velocity (m/s) and the angular velocity (rad/s) at time `t` (s).
    pub fn rates(&self, t: f64) -> (DVec3, DVec3) {
        match *self {
            Oscillation::Wiggle { amplitude, period } => {
                let w = TAU / period;
                (amplitude * w * (w * t).cos(), DVec3::ZERO)
            }
            Oscillation::Riggle {
                axis,
                amplitude_deg,
                period,
            } => {
                let w = TAU / period;
                let rate = amplitude_deg.to_radians() * w * (w * t).cos();
                (DVec3::ZERO, axis.normalize() * rate)
            }
        }
    }

    /// The unit axis a riggle turns about (zero for a wiggle).
    fn axis(&self) -> DVec3 {
        match *self {
            Oscillation::Wiggle { .. } => DVec3::ZERO,
            Oscillation::Riggle { axis, .. } => axis.normalize(),
        }
    }
}

/// Where a mesh wall is now: the map between its loaded frame (where its triangles are
/// binned) and the world, `world = turn·(local − center) + center + offset` (m).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pose {
    offset: DVec3,
    center: DVec3,
    turn: DQuat,
}

impl Pose {
    /// The pose of a mesh that has moved by `offset` (m) and turned by `turn` about its
    /// loaded `center` (m).
    pub(crate) fn new(offset: DVec3, center: DVec3, turn: DQuat) -> Self {
        Self {
            offset,
            center,
            turn,
        }
    }

    /// The world point (m) of the loaded-frame point `v`; a shift alone when unturned.
    #[inline]
    pub(crate) fn to_world(self, v: DVec3) -> DVec3 {
        if self.turn == DQuat::IDENTITY {
            v + self.offset
        } else {
            self.turn * (v - self.center) + self.center + self.offset
        }
    }

    /// The loaded-frame point (m) of the world point `x`; a shift alone when unturned.
    #[inline]
    pub(crate) fn to_local(self, x: DVec3) -> DVec3 {
        if self.turn == DQuat::IDENTITY {
            x - self.offset
        } else {
            self.turn.inverse() * (x - self.offset - self.center) + self.center
        }
    }

    /// A bound on how far (m) any point within `radius` (m) of the centre has moved from
    /// where pose `from` put it: the shift plus the chord of the turn between them.
    pub(crate) fn moved_since(self, from: Pose, radius: f64) -> f64 {
        let chord = 2.0 * (from.turn.inverse() * self.turn).xyz().length();
        (self.offset - from.offset).length() + chord * radius
    }

    /// The world direction of the loaded-frame direction `n`.
    #[inline]
    pub(crate) fn rotate(self, n: DVec3) -> DVec3 {
        if self.turn == DQuat::IDENTITY {
            n
        } else {
            self.turn * n
        }
    }
}

impl Wall {
    /// Where a mesh wall is now (`None` for a primitive).
    pub(crate) fn pose(&self) -> Option<Pose> {
        match self.shape {
            WallShape::Mesh {
                offset,
                center,
                turn,
                ..
            } => Some(Pose::new(offset, center, turn)),
            _ => None,
        }
    }

    /// With an oscillation on top of its velocity and angular velocity.
    pub fn oscillating(mut self, oscillation: Oscillation) -> Self {
        self.oscillation = Some(oscillation);
        self
    }

    /// The wall's velocity (m/s) and angular velocity (rad/s) now: the constant ones plus
    /// the oscillation's.
    pub fn rates(&self) -> (DVec3, DVec3) {
        match &self.oscillation {
            None => (self.velocity, self.angular_velocity),
            Some(o) => {
                let (v, w) = o.rates(self.time);
                (self.velocity + v, self.angular_velocity + w)
            }
        }
    }

    /// The velocity of the wall's surface at `p` (m), m/s: `v + ω × (p − reference)`.
    #[inline]
    pub fn surface_velocity(&self, p: DVec3) -> DVec3 {
        let (v, w) = self.rates();
        v + w.cross(p - self.reference())
    }

    /// Moves the wall from its time to `t` (s): shifts it by its velocity times `dt` (s)
    /// plus the change of its oscillation's shift, and turns a mesh by its angular velocity
    /// times `dt` and the change of its riggle.
    pub(super) fn advance_to(&mut self, t: f64, dt: f64) {
        let (mut d, mut turn) = (self.velocity * dt, DQuat::IDENTITY);
        if let Some(o) = &self.oscillation {
            let ((s0, a0), (s1, a1)) = (o.at(self.time), o.at(t));
            d += s1 - s0;
            turn = DQuat::from_axis_angle(o.axis(), a1 - a0);
        }
        self.time = t;
        let spin = self.angular_velocity * dt;
        match &mut self.shape {
            WallShape::Plane { point, .. } => *point += d,
            WallShape::Cylinder { center, .. } => *center += d,
            WallShape::Mesh {
                offset, turn: q, ..
            } => {
                *offset += d;
                if spin != DVec3::ZERO || turn != DQuat::IDENTITY {
                    *q = (turn * DQuat::from_scaled_axis(spin) * *q).normalize();
                }
            }
        }
    }
}

/// Moves every wall to the end of the step (post-integrate phase): its velocity and
/// oscillation shift it, and a mesh's angular velocity and riggle turn it.
pub fn move_walls(mut walls: ResMut<Walls>, clock: Res<SimClock>) {
    let (t, dt) = (clock.time(), clock.dt);
    for w in &mut walls.0 {
        w.advance_to(t, dt);
    }
}

#[cfg(test)]
mod tests;
