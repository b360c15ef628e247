//! Walls in periodic domains: a wall may not cut a periodic axis, since a particle across the
//! boundary would not see it.

use glam::DVec3;
use grist_core::{Domain, SimError};

use super::{Oscillation, Wall, WallShape};

impl Wall {
    /// Checks that the wall does not cut a periodic axis of `domain` (as LAMMPS refuses walls
    /// in periodic dimensions): a plane's normal has no component along one, and a
    /// cylinder across one stays inside the domain along it. Errors name `walls.<id>.normal`
    /// or `walls.<id>.radius` and the axis.
    pub fn check_periodic(&self, domain: &Domain) -> Result<(), SimError> {
        self.check_periodic_as(domain, &|name| format!("walls.{}.{name}", self.id))
    }

    /// [`Wall::check_periodic`], errors naming the field `name` as `field(name)` gives it.
    pub fn check_periodic_as(
        &self,
        domain: &Domain,
        field: &dyn Fn(&str) -> String,
    ) -> Result<(), SimError> {
        const NAMES: [&str; 3] = ["x", "y", "z"];
        for a in (0..3).filter(|&a| domain.periodic[a]) {
            match self.shape {
                WallShape::Plane { normal, .. } if normal[a].abs() > 1e-12 => {
                    return Err(SimError::config(
                        field("normal"),
                        format!(
                            "`{}` faces along the periodic {} axis (normal {:?}): a wall cannot cut a periodic axis (as in LAMMPS); make the axis non-periodic or drop the wall",
                            self.id,
                            NAMES[a],
                            normal.to_array()
                        ),
                    ));
                }
                WallShape::Cylinder {
                    axis,
                    center,
                    radius,
                    ..
                } if axis.index() != a
                    && (center[a] - radius < domain.lo[a] || center[a] + radius > domain.hi[a]) =>
                {
                    return Err(SimError::config(
                        field("radius"),
                        format!(
                            "the cylinder (axis {:?}, spanning {}..{} m along {}) crosses the periodic {} boundaries at {} and {} m: a wall cannot cross a periodic axis; make its axis the periodic one or keep it inside the domain",
                            axis,
                            center[a] - radius,
                            center[a] + radius,
                            NAMES[a],
                            NAMES[a],
                            domain.lo[a],
                            domain.hi[a]
                        ),
                    ));
                }
                WallShape::Mesh { .. } => {
                    let (lo, hi) = self.mesh_span(a);
                    if lo <= domain.lo[a] || hi >= domain.hi[a] {
                        return Err(SimError::config(
                            field("file"),
                            format!(
                                "the mesh `{}` (as placed by `{}` and `{}`, and as it moves) spans {lo}..{hi} m along the periodic {} axis, reaching its boundaries at {} and {} m: a particle across the boundary would not see it; make the axis non-periodic or keep the mesh inside",
                                self.id,
                                field("scale"),
                                field("translate"),
                                NAMES[a],
                                domain.lo[a],
                                domain.hi[a]
                            ),
                        ));
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The span (m) along axis `a` that a mesh wall's triangles may cover as it oscillates
    /// and turns: its placed extent, or, if it turns about an axis other than `a`, the ball
    /// about its centre that holds its vertices; widened by a wiggle's amplitude.
    fn mesh_span(&self, a: usize) -> (f64, f64) {
        let WallShape::Mesh {
            mesh,
            offset,
            center,
            turn,
        } = &self.shape
        else {
            return (f64::NAN, f64::NAN);
        };
        let wiggle = match self.oscillation {
            Some(Oscillation::Wiggle { amplitude, .. }) => amplitude[a].abs(),
            _ => 0.0,
        };
        let riggle = match self.oscillation {
            Some(Oscillation::Riggle { axis, .. }) => axis,
            _ => DVec3::ZERO,
        };
        // A turn about the axis `a` itself keeps every vertex's coordinate along `a`.
        let off_axis = |w: &DVec3| (0..3).any(|b| b != a && w[b] != 0.0);
        let axes = [self.angular_velocity, riggle, turn.xyz()];
        let (lo, hi) = if axes.iter().any(off_axis) {
            let reach = mesh.radius_about(*center);
            (center[a] - reach, center[a] + reach)
        } else {
            let (lo, hi) = mesh.bounds();
            (lo[a], hi[a])
        };
        (lo + offset[a] - wiggle, hi + offset[a] + wiggle)
    }
}
