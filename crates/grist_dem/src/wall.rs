//! Walls: planes, boxes, cylinders and triangle meshes, optionally translating or rotating.

use std::{cell::RefCell, sync::Arc};

use bevy_ecs::prelude::*;
use glam::DVec3;
pub use grist_core::Axis;
use grist_core::{Domain, SimClock, SimError, check};

use crate::material::MaterialId;
use crate::mesh::{MeshTouch, TriMesh, patches};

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
    /// A triangle mesh (LIGGGHTS `fix mesh/surface`); a sphere touches each flat or convex
    /// patch of it once ([`crate::mesh`]).
    Mesh {
        /// The triangles as loaded, m. Not saved in a restart file: a resumed run takes them
        /// from its scenario again ([`Walls::keep_geometry_of`]).
        #[serde(skip)]
        mesh: Arc<TriMesh>,
        /// How far the mesh has moved since it was loaded (its velocity times the time), m.
        offset: DVec3,
        /// The point the angular velocity turns the surface about, m.
        center: DVec3,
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

    /// A mesh wall of `mesh` (m) whose angular velocity turns about `center` (m).
    pub fn mesh(id: &str, mesh: TriMesh, center: DVec3, material: MaterialId) -> Self {
        Self {
            id: id.to_owned(),
            shape: WallShape::Mesh {
                mesh: Arc::new(mesh),
                offset: DVec3::ZERO,
                center,
            },
            material,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
        }
    }

    /// The point a wall's angular velocity turns its surface about (and a mesh's torque is
    /// taken about), m.
    pub(crate) fn reference(&self) -> DVec3 {
        match self.shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Cylinder { center, .. } => center,
            WallShape::Mesh { center, offset, .. } => center + offset,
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
            WallShape::Mesh { center, mesh, .. } => {
                check::finite(&field("center"), *center)?;
                if mesh.is_empty() {
                    return Err(SimError::config(field("file"), "holds no triangles"));
                }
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
                WallShape::Mesh {
                    ref mesh, offset, ..
                } => {
                    let (lo, hi) = mesh.bounds();
                    let (lo, hi) = (lo[a] + offset[a], hi[a] + offset[a]);
                    if lo <= domain.lo[a] || hi >= domain.hi[a] {
                        return Err(SimError::config(
                            field("file"),
                            format!(
                                "the mesh `{}` (as placed by `{}` and `{}`) spans {lo}..{hi} m along the periodic {} axis, reaching its boundaries at {} and {} m: a particle across the boundary would not see it; make the axis non-periodic or keep the mesh inside",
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

    /// The contact of a sphere at `x` of radius `r` with this wall, if they overlap (the
    /// nearest, for a mesh, which may have several: [`Wall::touches`] gives them all).
    #[inline]
    pub fn touch(&self, x: DVec3, r: f64) -> Option<WallTouch> {
        let (overlap, normal) = match self.shape {
            WallShape::Mesh { .. } => {
                let mut first = None;
                self.touches_read(x, r, &[DVec3::ZERO; patches::WIDTH], |t, _| {
                    first = first.or(Some(*t));
                });
                return first;
            }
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

    /// How many tangential histories (m) a particle keeps for this wall: one for a
    /// primitive. They are the wall's columns of the particle's row of wall histories.
    pub fn history_width(&self) -> usize {
        match self.shape {
            WallShape::Mesh { .. } => patches::WIDTH,
            _ => 1,
        }
    }

    /// Calls `f` with each contact of a sphere at `x` of radius `r` (m) with this wall and
    /// its tangential history from `row` (this wall's [`Wall::history_width`] columns of the
    /// particle's wall histories), which `f` updates; the history of a contact that ended is
    /// cleared.
    #[inline]
    pub fn touches(
        &self,
        x: DVec3,
        r: f64,
        row: &mut [DVec3],
        mut f: impl FnMut(&WallTouch, &mut DVec3),
    ) {
        if let WallShape::Mesh { mesh, offset, .. } = &self.shape {
            return self.mesh_touches(mesh, *offset, x, r, row, f);
        }
        match self.touch(x, r) {
            Some(t) => f(&t, &mut row[0]),
            None => row[0] = DVec3::ZERO,
        }
    }

    /// [`Wall::touches`] for a mesh moved by `offset`, m: the touches in the mesh's own
    /// frame, their histories carried per patch ([`patches::carry`]).
    fn mesh_touches(
        &self,
        mesh: &TriMesh,
        offset: DVec3,
        x: DVec3,
        r: f64,
        row: &mut [DVec3],
        mut f: impl FnMut(&WallTouch, &mut DVec3),
    ) {
        thread_local! {
            // The candidate triangles and the touches of one sphere, reused (no allocation
            // in the force loop once they are large enough).
            static SCRATCH: RefCell<(Vec<u32>, Vec<MeshTouch>)> = const {
                RefCell::new((Vec::new(), Vec::new()))
            };
        }
        SCRATCH.with_borrow_mut(|(candidates, touches)| {
            mesh.touches(x - offset, r, candidates, touches);
            patches::carry(row, touches, offset, r, |t, point, history| {
                let touch = WallTouch {
                    overlap: t.overlap,
                    normal: t.normal,
                    surface_velocity: self.velocity
                        + self.angular_velocity.cross(point - self.reference()),
                };
                f(&touch, history);
            });
        });
    }

    /// As [`Wall::touches`], reading the histories of `row` without changing them (the
    /// virial and the elastic energy after a force step).
    pub fn touches_read(
        &self,
        x: DVec3,
        r: f64,
        row: &[DVec3],
        mut f: impl FnMut(&WallTouch, DVec3),
    ) {
        let mut copy = [DVec3::ZERO; MAX_HISTORY_WIDTH];
        let copy = &mut copy[..row.len()];
        copy.copy_from_slice(row);
        self.touches(x, r, copy, |t, h| f(t, *h));
    }

    fn advance(&mut self, dt: f64) {
        let d = self.velocity * dt;
        match &mut self.shape {
            WallShape::Plane { point, .. } => *point += d,
            WallShape::Cylinder { center, .. } => *center += d,
            WallShape::Mesh { offset, .. } => *offset += d,
        }
    }
}

/// The largest [`Wall::history_width`] of any wall (a mesh's).
pub const MAX_HISTORY_WIDTH: usize = patches::WIDTH;

/// Every wall primitive of the simulation, in a fixed order (contact history is kept per
/// particle and primitive index).
#[derive(Resource, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Walls(pub Vec<Wall>);

impl Walls {
    /// The width of a particle's row of wall histories: every wall's
    /// [`Wall::history_width`], in wall order.
    pub fn columns(&self) -> usize {
        self.0.iter().map(Wall::history_width).sum()
    }

    /// These walls as read from a restart file, with the triangles of `built`'s meshes (a
    /// restart file keeps a mesh's motion, not its triangles).
    pub fn keep_geometry_of(mut self, built: &Walls) -> Self {
        for (w, b) in self.0.iter_mut().zip(&built.0) {
            if let (WallShape::Mesh { mesh, .. }, WallShape::Mesh { mesh: from, .. }) =
                (&mut w.shape, &b.shape)
            {
                *mesh = from.clone();
            }
        }
        self
    }

    /// Calls `f` with each wall (its index and itself), each of its contacts with a sphere
    /// at `x` of radius `r` (m) and that contact's history in the particle's `row` of wall
    /// histories, read only (zero where the row is shorter than [`Walls::columns`]: no
    /// history yet).
    pub fn each_touch(
        &self,
        x: DVec3,
        r: f64,
        row: &[DVec3],
        mut f: impl FnMut(usize, &Wall, &WallTouch, DVec3),
    ) {
        let mut at = 0;
        for (k, wall) in self.0.iter().enumerate() {
            let width = wall.history_width();
            let zeros = [DVec3::ZERO; MAX_HISTORY_WIDTH];
            let own = row.get(at..at + width).unwrap_or(&zeros[..width]);
            wall.touches_read(x, r, own, |t, h| f(k, wall, t, h));
            at += width;
        }
    }
}

/// Moves translating walls by `velocity·dt` (post-integrate phase).
pub fn move_walls(mut walls: ResMut<Walls>, clock: Res<SimClock>) {
    if walls.0.iter().any(|w| w.velocity != DVec3::ZERO) {
        for w in &mut walls.0 {
            w.advance(clock.dt);
        }
    }
}
