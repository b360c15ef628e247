//! Walls: planes, boxes and cylinders, optionally translating or rotating.

use bevy_ecs::prelude::*;
use glam::DVec3;
pub use grist_core::Axis;
use grist_core::{Domain, SimClock, SimError, check};

use crate::material::MaterialId;

/// The shape of a wall primitive.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum WallShape {
    /// An infinite plane through `point` (m); particles live on the side `normal` points to.
    Plane {
        /// A point of the plane, m.
        point: DVec3,
        /// Unit normal towards the particles.
        normal: DVec3,
    },
    /// An infinite cylinder along `axis` through `center` (m) of radius `radius` (m);
    /// particles live inside it (`inside = true`) or outside it.
    Cylinder {
        /// Axis direction.
        axis: Axis,
        /// A point of the axis, m.
        center: DVec3,
        /// Radius, m.
        radius: f64,
        /// Whether particles are inside.
        inside: bool,
    },
}

/// One wall primitive with its material and motion.
///
/// `velocity` (m/s) moves the geometry; `angular_velocity` (rad/s) spins the surface about the
/// wall's reference point (the cylinder axis, or the plane point) without moving its geometry:
/// a rotating drum. Both enter the tangential contact through the surface velocity
/// `u = velocity + angular_velocity × (p - reference)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// Identifier (a box's six faces share it, with suffixes `.xlo` … `.zhi`).
    pub id: String,
    /// Geometry.
    pub shape: WallShape,
    /// Material.
    pub material: MaterialId,
    /// Translational velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity about the reference point, rad/s.
    pub angular_velocity: DVec3,
}

/// The contact of a sphere with a wall.
#[derive(Clone, Copy, Debug)]
pub struct WallTouch {
    /// Overlap, m.
    pub overlap: f64,
    /// Unit normal from the wall to the particle centre.
    pub normal: DVec3,
    /// Surface velocity of the wall at the contact point, m/s.
    pub surface_velocity: DVec3,
}

impl Wall {
    /// A plane wall.
    pub fn plane(id: &str, point: DVec3, normal: DVec3, material: MaterialId) -> Self {
        Self {
            id: id.to_owned(),
            shape: WallShape::Plane {
                point,
                normal: normal.normalize(),
            },
            material,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
        }
    }

    /// A cylinder wall.
    pub fn cylinder(
        id: &str,
        axis: Axis,
        center: DVec3,
        radius: f64,
        inside: bool,
        material: MaterialId,
    ) -> Self {
        Self {
            id: id.to_owned(),
            shape: WallShape::Cylinder {
                axis,
                center,
                radius,
                inside,
            },
            material,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
        }
    }

    /// The six inward-facing planes of the box `[lo, hi]` (particles inside).
    pub fn cuboid(id: &str, lo: DVec3, hi: DVec3, material: MaterialId) -> Vec<Self> {
        let names = ["xlo", "xhi", "ylo", "yhi", "zlo", "zhi"];
        (0..6)
            .map(|f| {
                let a = f / 2;
                let (point, sign) = if f % 2 == 0 { (lo, 1.0) } else { (hi, -1.0) };
                Self::plane(
                    &format!("{id}.{}", names[f]),
                    point,
                    DVec3::AXES[a] * sign,
                    material,
                )
            })
            .collect()
    }

    /// With translational velocity `v` (m/s).
    pub fn moving(mut self, v: DVec3) -> Self {
        self.velocity = v;
        self
    }

    /// With angular velocity `w` (rad/s) about the reference point.
    pub fn rotating(mut self, w: DVec3) -> Self {
        self.angular_velocity = w;
        self
    }

    fn reference(&self) -> DVec3 {
        match self.shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Cylinder { center, .. } => center,
        }
    }

    /// Checks the geometry and motion, each field by itself; errors name the wall's field
    /// (`walls.<id>.point`, `.normal`, `.center`, `.radius`, `.velocity`,
    /// `.angular_velocity`).
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_as(&|name| format!("walls.{}.{name}", self.id))
    }

    /// [`Wall::validate`], errors naming the field `name` as `field(name)` gives it (a
    /// scenario's `walls[2].radius`).
    pub fn validate_as(&self, field: &dyn Fn(&str) -> String) -> Result<(), SimError> {
        match &self.shape {
            WallShape::Plane { point, normal } => {
                check::finite(&field("point"), *point)?;
                if !(normal.is_finite() && (normal.length() - 1.0).abs() < 1e-9) {
                    return Err(SimError::config(
                        field("normal"),
                        format!(
                            "must be a finite non-zero vector, got {:?}",
                            normal.to_array()
                        ),
                    ));
                }
            }
            WallShape::Cylinder { center, radius, .. } => {
                check::finite(&field("center"), *center)?;
                check::positive(&field("radius"), *radius, "m")?;
            }
        }
        check::finite(&field("velocity"), self.velocity)?;
        check::finite(&field("angular_velocity"), self.angular_velocity)
    }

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
                _ => {}
            }
        }
        Ok(())
    }

    /// The contact of a sphere at `x` of radius `r` with this wall, if they overlap.
    #[inline]
    pub fn touch(&self, x: DVec3, r: f64) -> Option<WallTouch> {
        let (overlap, normal) = match self.shape {
            WallShape::Plane { point, normal } => (r - (x - point).dot(normal), normal),
            WallShape::Cylinder {
                axis,
                center,
                radius,
                inside,
            } => {
                let mut rho = x - center;
                rho[axis.index()] = 0.0;
                let d = rho.length();
                if d == 0.0 {
                    return None;
                }
                let radial = rho / d;
                if inside {
                    (r - (radius - d), -radial)
                } else {
                    (r - (d - radius), radial)
                }
            }
        };
        if overlap <= 0.0 {
            return None;
        }
        let p = x - r * normal;
        Some(WallTouch {
            overlap,
            normal,
            surface_velocity: self.velocity + self.angular_velocity.cross(p - self.reference()),
        })
    }

    fn advance(&mut self, dt: f64) {
        let d = self.velocity * dt;
        match &mut self.shape {
            WallShape::Plane { point, .. } => *point += d,
            WallShape::Cylinder { center, .. } => *center += d,
        }
    }
}

/// Every wall primitive of the simulation, in a fixed order (contact history is kept per
/// particle and primitive index).
#[derive(Resource, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Walls(pub Vec<Wall>);

/// Moves translating walls by `velocity·dt` (post-integrate phase).
pub fn move_walls(mut walls: ResMut<Walls>, clock: Res<SimClock>) {
    if walls.0.iter().any(|w| w.velocity != DVec3::ZERO) {
        for w in &mut walls.0 {
            w.advance(clock.dt);
        }
    }
}
