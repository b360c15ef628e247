//! Walls: planes, boxes, cylinders and triangle meshes, optionally translating, rotating or
//! oscillating ([`motion`]).

pub mod motion;
mod periodic;

use std::{cell::RefCell, sync::Arc};

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3};
pub use grist_core::Axis;
use grist_core::{SimError, check};
pub(crate) use motion::Pose;
pub use motion::{Oscillation, move_walls};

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
        /// The point, in the loaded frame, that the angular velocity and a riggle turn the
        /// mesh about, m.
        center: DVec3,
        /// How far the mesh has turned about `center` since it was loaded: it maps the
        /// loaded frame (where the triangles are binned) to the world.
        #[serde(default)]
        turn: DQuat,
    },
}

/// One wall primitive with its material and motion.
///
/// `velocity` (m/s) moves the geometry; `angular_velocity` (rad/s) turns a mesh about its
/// centre (LIGGGHTS `move/mesh rotate`) and spins the surface of a plane or a cylinder about
/// its reference point (the plane point, the cylinder axis) without moving its geometry: a
/// rotating drum. An `oscillation` adds a wiggle or a riggle ([`motion`]). All enter the
/// tangential contact through the surface velocity `u = v + ω × (p - reference)`.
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
    /// An oscillation on top of the velocity and the angular velocity.
    #[serde(default)]
    pub oscillation: Option<Oscillation>,
    /// The time the wall's position is for, s.
    #[serde(default)]
    time: f64,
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
    /// The triangle touched, for a mesh (zero for another wall).
    pub triangle: u32,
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
            oscillation: None,
            time: 0.0,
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
            oscillation: None,
            time: 0.0,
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
                turn: DQuat::IDENTITY,
            },
            material,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            oscillation: None,
            time: 0.0,
        }
    }

    /// The point a wall's angular velocity turns its surface about (and a mesh's torque is
    /// taken about), m: where a mesh's centre is now.
    pub(crate) fn reference(&self) -> DVec3 {
        match self.shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Cylinder { center, .. } => center,
            WallShape::Mesh { center, offset, .. } => center + offset,
        }
    }

    /// Checks the geometry and motion, each field by itself; errors name the wall's field
    /// (`walls.<id>.point`, `.normal`, `.center`, `.radius`, `.velocity`,
    /// `.angular_velocity`, `.oscillation.period`, ...).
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
        check::finite(&field("angular_velocity"), self.angular_velocity)?;
        let Some(o) = &self.oscillation else {
            return Ok(());
        };
        o.validate(&|name| field(&format!("oscillation.{name}")))?;
        if matches!(o, Oscillation::Riggle { .. }) && !matches!(self.shape, WallShape::Mesh { .. })
        {
            return Err(SimError::config(
                field("oscillation"),
                format!(
                    "`{}` is not a mesh: a riggle turns a wall's geometry, which only a `Mesh` wall has (a plane's or a cylinder's angular velocity spins its surface only); use `Wiggle`, or a `Mesh`",
                    self.id
                ),
            ));
        }
        Ok(())
    }

    /// The contact of a sphere at `x` of radius `r` with this wall, if they overlap (the
    /// nearest, for a mesh, which may have several: [`Wall::touches`] gives them all).
    #[inline(always)]
    pub fn touch(&self, x: DVec3, r: f64) -> Option<WallTouch> {
        let (overlap, normal) = match self.shape {
            WallShape::Mesh { .. } => return self.mesh_touch(x, r),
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
        Some(WallTouch {
            overlap,
            normal,
            surface_velocity: self.surface_velocity(x - r * normal),
            triangle: 0,
        })
    }

    /// [`Wall::touch`] for a mesh: the first of its touches (out of line: the force loop's
    /// planes and cylinders inline the rest of `touch`).
    #[inline(never)]
    fn mesh_touch(&self, x: DVec3, r: f64) -> Option<WallTouch> {
        let mut first = None;
        self.touches_read(x, r, &[DVec3::ZERO; patches::WIDTH], |t, _| {
            first = first.or(Some(*t));
        });
        first
    }

    /// This wall with a mesh's triangles binned for spheres up to radius `r` (m)
    /// ([`TriMesh::fit_to_radius`]); another wall unchanged.
    pub fn fit_to_radius(mut self, r: f64) -> Self {
        if let WallShape::Mesh { mesh, .. } = &mut self.shape {
            *mesh = Arc::new(TriMesh::clone(mesh).fit_to_radius(r));
        }
        self
    }

    /// A mesh wall's triangles where it is now (m), in the loaded order; `None` for another
    /// wall.
    pub fn placed_triangles(&self) -> Option<Vec<[DVec3; 3]>> {
        let (WallShape::Mesh { mesh, .. }, Some(pose)) = (&self.shape, self.pose()) else {
            return None;
        };
        Some(
            mesh.triangles()
                .iter()
                .map(|t| t.map(|v| pose.to_world(v)))
                .collect(),
        )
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
        f: impl FnMut(&WallTouch, &mut DVec3),
    ) {
        self.touches_near(x, r, None, row, f);
    }

    /// [`Wall::touches`], a mesh testing only the triangles of `near` when it is given: a
    /// list that holds every triangle the sphere can reach (the contact kernel's
    /// [`crate::contact`] mesh neighbour lists), in place of the mesh's bins.
    #[inline(always)]
    pub(crate) fn touches_near(
        &self,
        x: DVec3,
        r: f64,
        near: Option<&[u32]>,
        row: &mut [DVec3],
        mut f: impl FnMut(&WallTouch, &mut DVec3),
    ) {
        if let WallShape::Mesh { mesh, .. } = &self.shape {
            return self.mesh_touches(mesh, x, r, near, row, f);
        }
        match self.touch(x, r) {
            Some(t) => f(&t, &mut row[0]),
            None => row[0] = DVec3::ZERO,
        }
    }

    /// [`Wall::touches_near`] for a mesh: the touches found in the mesh's loaded frame, taken
    /// to the world, their histories carried per patch ([`patches::carry`]).
    #[inline(never)]
    fn mesh_touches(
        &self,
        mesh: &TriMesh,
        x: DVec3,
        r: f64,
        near: Option<&[u32]>,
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
        if near.is_some_and(|n| n.is_empty()) {
            // Nothing within reach: every remembered contact has ended.
            row.fill(DVec3::ZERO);
            return;
        }
        let Some(pose) = self.pose() else {
            return;
        };
        let (v, w) = self.rates();
        let reference = self.reference();
        SCRATCH.with_borrow_mut(|(candidates, touches)| {
            let local = pose.to_local(x);
            match near {
                Some(near) => mesh.touches_among(local, r, near, touches),
                None => mesh.touches(local, r, candidates, touches),
            }
            for t in touches.iter_mut() {
                t.point = pose.to_world(t.point);
                t.normal = pose.rotate(t.normal);
            }
            patches::carry(row, touches, r, |t, history| {
                let touch = WallTouch {
                    overlap: t.overlap,
                    normal: t.normal,
                    surface_velocity: v + w.cross(t.point - reference),
                    triangle: t.triangle,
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
