//! Regions of space (boxes, cylinders and spheres) and the coordinate axes: shapes that
//! insertion, walls, averaging and forcing share, so they live in the core.

use glam::DVec3;

use crate::{CounterRng, SimError, check};

/// A coordinate axis (`X`, `Y` or `Z` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The unit vector along this axis.
    pub fn unit(self) -> DVec3 {
        DVec3::AXES[self.index()]
    }
}

/// A region of space (where particles are inserted, averaged, forced or counted): in a scenario `Box(lo, hi)`,
/// `Cylinder(axis, center: (a, b), radius, lo, hi)` or `Sphere(center, radius)`.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub enum Region {
    /// The box `[lo, hi]`, m.
    Box {
        /// Lower corner, m.
        lo: DVec3,
        /// Upper corner, m.
        hi: DVec3,
    },
    /// A cylinder along `axis`, centred at `center` (the two other coordinates, in x-y-z
    /// order), of radius `radius`, from `lo` to `hi` along the axis; m.
    Cylinder {
        /// Axis direction.
        axis: Axis,
        /// Centre in the plane normal to the axis (the remaining two coordinates), m.
        center: (f64, f64),
        /// Radius, m.
        radius: f64,
        /// Start along the axis, m.
        lo: f64,
        /// End along the axis, m.
        hi: f64,
    },
    /// A ball, m.
    Sphere {
        /// Centre, m.
        center: DVec3,
        /// Radius, m.
        radius: f64,
    },
}

fn other_axes(axis: Axis) -> (usize, usize) {
    axis.others()
}

impl Axis {
    /// The indices of the two other axes, in order (`X` → `(1, 2)`): the coordinates a
    /// cylinder's `center` gives.
    pub fn others(self) -> (usize, usize) {
        match self {
            Axis::X => (1, 2),
            Axis::Y => (0, 2),
            Axis::Z => (0, 1),
        }
    }
}

impl Region {
    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        match *self {
            Region::Box { lo, hi } => {
                let l = (hi - lo).max(DVec3::ZERO);
                l.x * l.y * l.z
            }
            Region::Cylinder { radius, lo, hi, .. } => {
                std::f64::consts::PI * radius * radius * (hi - lo).max(0.0)
            }
            Region::Sphere { radius, .. } => 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
        }
    }

    /// Radius of the largest ball the region holds, m: half the smallest edge of a box, the
    /// smaller of the radius and half the length of a cylinder, the radius of a sphere.
    pub fn max_ball_radius(&self) -> f64 {
        match *self {
            Region::Box { lo, hi } => 0.5 * (hi - lo).min_element(),
            Region::Cylinder { radius, lo, hi, .. } => radius.min(0.5 * (hi - lo)),
            Region::Sphere { radius, .. } => radius,
        }
    }

    /// Whether the point `x` lies inside.
    pub fn contains(&self, x: DVec3) -> bool {
        self.contains_ball(x, 0.0)
    }

    /// Whether the ball of radius `r` at `x` lies entirely inside.
    pub fn contains_ball(&self, x: DVec3, r: f64) -> bool {
        match *self {
            Region::Box { lo, hi } => (0..3).all(|a| x[a] - r >= lo[a] && x[a] + r <= hi[a]),
            Region::Cylinder {
                axis,
                center,
                radius,
                lo,
                hi,
            } => {
                let (a, b) = other_axes(axis);
                let (da, db) = (x[a] - center.0, x[b] - center.1);
                let s = x[axis.index()];
                (da * da + db * db).sqrt() + r <= radius && s - r >= lo && s + r <= hi
            }
            Region::Sphere { center, radius } => (x - center).length() + r <= radius,
        }
    }

    /// Axis-aligned bounding box `(lo, hi)`, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match *self {
            Region::Box { lo, hi } => (lo, hi),
            Region::Cylinder {
                axis,
                center,
                radius,
                lo,
                hi,
            } => {
                let (a, b) = other_axes(axis);
                let (mut l, mut h) = (DVec3::ZERO, DVec3::ZERO);
                l[a] = center.0 - radius;
                h[a] = center.0 + radius;
                l[b] = center.1 - radius;
                h[b] = center.1 + radius;
                l[axis.index()] = lo;
                h[axis.index()] = hi;
                (l, h)
            }
            Region::Sphere { center, radius } => {
                (center - DVec3::splat(radius), center + DVec3::splat(radius))
            }
        }
    }

    /// A uniformly distributed centre for a ball of radius `r` entirely inside, by rejection
    /// from the bounding box shrunk by `r`; `None` when the ball cannot fit.
    pub fn sample_ball(&self, rng: &mut CounterRng, r: f64) -> Option<DVec3> {
        let (lo, hi) = self.bounds();
        let (lo, hi) = (lo + DVec3::splat(r), hi - DVec3::splat(r));
        if (0..3).any(|a| hi[a] < lo[a]) {
            return None;
        }
        for _ in 0..64 {
            let u = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let x = lo + u * (hi - lo);
            if self.contains_ball(x, r) {
                return Some(x);
            }
        }
        None
    }

    /// Checks the geometry, each field by itself; errors name `field.lo`, `field.hi`,
    /// `field.center` or `field.radius`.
    pub fn validate(&self, field: &str) -> Result<(), SimError> {
        let at = |name: &str| format!("{field}.{name}");
        match *self {
            Region::Box { lo, hi } => check::bounds(field, lo, hi),
            Region::Cylinder {
                radius,
                lo,
                hi,
                center,
                ..
            } => {
                check::finite_scalar(&at("center[0]"), center.0)?;
                check::finite_scalar(&at("center[1]"), center.1)?;
                check::positive(&at("radius"), radius, "m")?;
                check::finite_scalar(&at("lo"), lo)?;
                check::finite_scalar(&at("hi"), hi)?;
                if !(hi > lo && (hi - lo).is_finite()) {
                    return Err(SimError::config(
                        at("hi"),
                        format!(
                            "must exceed `{field}.lo` by a finite length (m), got lo = {lo}, hi = {hi}"
                        ),
                    ));
                }
                Ok(())
            }
            Region::Sphere { center, radius } => {
                check::finite(&at("center"), center)?;
                check::positive(&at("radius"), radius, "m")
            }
        }
    }
}
