//! The simulation box and its periodicity.

use bevy_ecs::resource::Resource;
use glam::DVec3;

/// Axis-aligned simulation box `[lo, hi]` (m) with periodicity per axis.
///
/// Along a periodic axis positions are wrapped into `[lo, hi)` and distances use the minimum
/// image; along a non-periodic axis the box only bounds the neighbour cells (particles outside
/// are still simulated and binned into the edge cells).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    /// Lower corner, m.
    pub lo: DVec3,
    /// Upper corner, m.
    pub hi: DVec3,
    /// Periodicity of the x, y and z axes.
    pub periodic: [bool; 3],
}

impl Domain {
    /// A box from `lo` to `hi` with the given periodic axes.
    pub fn new(lo: DVec3, hi: DVec3, periodic: [bool; 3]) -> Self {
        Self { lo, hi, periodic }
    }

    /// Edge lengths `hi - lo`, m.
    pub fn length(&self) -> DVec3 {
        self.hi - self.lo
    }

    /// Box volume, m³.
    pub fn volume(&self) -> f64 {
        let l = self.length();
        l.x * l.y * l.z
    }

    /// The minimum-image form of a separation vector `d` (periodic axes only).
    #[inline]
    pub fn minimum_image(&self, d: DVec3) -> DVec3 {
        self.image().apply(d)
    }

    /// The minimum-image rule as a small value to copy into hot loops.
    pub fn image(&self) -> MinimumImage {
        let l = self.length();
        MinimumImage {
            length: l,
            half: 0.5 * l,
            periodic: self.periodic,
        }
    }

    /// Wraps a position into the box along the periodic axes.
    #[inline]
    pub fn wrap(&self, mut x: DVec3) -> DVec3 {
        let l = self.length();
        for a in 0..3 {
            if self.periodic[a] {
                if x[a] >= self.hi[a] {
                    x[a] -= l[a] * ((x[a] - self.lo[a]) / l[a]).floor();
                    if x[a] >= self.hi[a] {
                        x[a] = self.lo[a];
                    }
                } else if x[a] < self.lo[a] {
                    x[a] += l[a] * ((self.hi[a] - x[a]) / l[a]).floor();
                    if x[a] >= self.hi[a] || x[a] < self.lo[a] {
                        x[a] = x[a].clamp(self.lo[a], self.hi[a] - f64::EPSILON * l[a]);
                    }
                }
            }
        }
        x
    }

    /// Whether `x` lies in `[lo, hi)` along every periodic axis (where `wrap` leaves it).
    #[inline]
    pub fn contains_half_open(&self, x: DVec3) -> bool {
        (0..3).all(|a| !self.periodic[a] || (x[a] >= self.lo[a] && x[a] < self.hi[a]))
    }

    /// Whether `x` lies inside the box (periodic axes always count as inside).
    pub fn contains(&self, x: DVec3) -> bool {
        (0..3).all(|a| self.periodic[a] || (x[a] >= self.lo[a] && x[a] <= self.hi[a]))
    }
}

/// Box lengths and periodicity, precomputed for minimum-image separations in inner loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinimumImage {
    length: DVec3,
    half: DVec3,
    periodic: [bool; 3],
}

impl MinimumImage {
    /// The minimum-image form of a separation vector `d`, valid for `|d| < 1.5·L` per axis.
    #[inline(always)]
    pub fn apply(&self, mut d: DVec3) -> DVec3 {
        for a in 0..3 {
            if self.periodic[a] {
                if d[a] > self.half[a] {
                    d[a] -= self.length[a];
                } else if d[a] < -self.half[a] {
                    d[a] += self.length[a];
                }
            }
        }
        d
    }

    /// The periodic axes as `(axis, half length, length)` (m), for code that applies the
    /// same rule to many separations at once.
    pub fn periodic_axes(&self) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
        (0..3)
            .filter(|&a| self.periodic[a])
            .map(|a| (a, self.half[a], self.length[a]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_minimum_image() {
        let d = Domain::new(DVec3::ZERO, DVec3::ONE, [true, false, true]);
        let w = d.wrap(DVec3::new(1.25, 1.5, -0.25));
        assert!((w - DVec3::new(0.25, 1.5, 0.75)).length() < 1e-15);
        let m = d.minimum_image(DVec3::new(0.9, 0.9, -0.8));
        assert!((m - DVec3::new(-0.1, 0.9, 0.2)).length() < 1e-15);
        let w = d.wrap(DVec3::new(-3.5, 0.0, 7.0));
        assert!((w - DVec3::new(0.5, 0.0, 0.0)).length() < 1e-15);
    }
}
