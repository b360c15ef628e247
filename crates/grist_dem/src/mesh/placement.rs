//! Where a mesh goes when it is loaded: scaled (CAD in millimetres takes `scale: 0.001`),
//! rotated about the origin, then translated, as LIGGGHTS `fix mesh/surface ... scale ...
//! rotate ... move ...` places its file.

use glam::{DMat3, DVec3};
use grist_core::{SimError, check};

/// A rotation by `angle` degrees about `axis` (through the origin, right-handed).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotation {
    /// The axis (any non-zero length).
    pub axis: DVec3,
    /// The angle, degrees.
    pub angle: f64,
}

/// Scale, then rotation, then translation, applied to a mesh's vertices at load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Factor from the file's units to metres (> 0).
    pub scale: f64,
    /// Rotation about the origin, after scaling.
    pub rotate: Option<Rotation>,
    /// Translation after rotating, m.
    pub translate: DVec3,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            scale: 1.0,
            rotate: None,
            translate: DVec3::ZERO,
        }
    }
}

impl Placement {
    /// Checks each field by itself; errors name `<at>.scale`, `<at>.rotate.axis`,
    /// `<at>.rotate.angle` and `<at>.translate`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        check::positive(&format!("{at}.scale"), self.scale, "(file units to m)")?;
        if let Some(r) = self.rotate {
            let axis = format!("{at}.rotate.axis");
            check::finite(&axis, r.axis)?;
            if r.axis.length() == 0.0 || !r.axis.length().is_finite() {
                return Err(SimError::config(axis, "must be a non-zero vector"));
            }
            check::finite_scalar(&format!("{at}.rotate.angle"), r.angle)?;
        }
        check::finite(&format!("{at}.translate"), self.translate)
    }

    /// Places `triangles` (file units in, metres out). A vertex that the scale makes
    /// infinite is refused under `<at>.scale`; a shift so large that a triangle loses its
    /// shape in double precision (an edge changes by more than a millionth), under
    /// `<at>.translate`.
    pub fn apply(&self, triangles: &mut [[DVec3; 3]], at: &str) -> Result<(), SimError> {
        let turn = self.rotate.map_or(DMat3::IDENTITY, |r| {
            DMat3::from_axis_angle(r.axis.normalize(), r.angle.to_radians())
        });
        let edges = |t: &[DVec3; 3]| [0, 1, 2].map(|k| (t[(k + 1) % 3] - t[k]).length());
        for (k, t) in triangles.iter_mut().enumerate() {
            let scaled = t.map(|v| turn * (v * self.scale));
            if let Some(v) = scaled.iter().find(|v| !v.is_finite()) {
                return Err(SimError::config(
                    format!("{at}.scale"),
                    format!(
                        "{} takes a vertex of triangle {k} to {v}, beyond the doubles",
                        self.scale
                    ),
                ));
            }
            let placed = scaled.map(|v| v + self.translate);
            let (before, after) = (edges(&scaled), edges(&placed));
            let longest = before.iter().copied().fold(0.0, f64::max);
            if (0..3)
                .any(|e| (after[e] - before[e]).abs() > 1e-6 * longest || !after[e].is_finite())
            {
                return Err(SimError::config(
                    format!("{at}.translate"),
                    format!(
                        "{} shifts triangle {k} so far from the origin that it loses its shape in double precision",
                        self.translate
                    ),
                ));
            }
            *t = placed;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Millimetres to metres, a quarter turn about z, then a shift: a vertex at (1, 0, 0) mm
    /// goes to (0, 0.001, 0) m + the shift.
    #[test]
    fn scale_then_rotate_then_translate() {
        let p = Placement {
            scale: 1e-3,
            rotate: Some(Rotation {
                axis: DVec3::new(0.0, 0.0, 2.0),
                angle: 90.0,
            }),
            translate: DVec3::new(0.1, 0.0, 0.0),
        };
        let mut t = [[DVec3::X, DVec3::Y, DVec3::Z]];
        p.apply(&mut t, "walls[0]").unwrap();
        let want = [
            DVec3::new(0.1, 1e-3, 0.0),
            DVec3::new(0.1 - 1e-3, 0.0, 0.0),
            DVec3::new(0.1, 0.0, 1e-3),
        ];
        for (v, w) in t[0].iter().zip(want) {
            assert!((*v - w).length() < 1e-15, "{v} against {w}");
        }
        assert!(p.validate("walls[0]").is_ok());
        let bad = Placement { scale: 0.0, ..p };
        assert!(
            bad.validate("walls[0]")
                .unwrap_err()
                .to_string()
                .contains("walls[0].scale")
        );
        let huge = Placement { scale: 1e308, ..p };
        let e = huge.apply(&mut [[DVec3::X * 10.0, DVec3::Y, DVec3::Z]], "walls[0]");
        assert!(e.unwrap_err().to_string().contains("walls[0].scale"));
    }
}
