//! The scenario file's schema (SCENARIO.md): what RON deserialises into. Unknown fields are
//! refused, defaults are explicit, and ranges are checked by [`crate::compile`].

use std::fmt;

use glam::DVec3;
use grist_core::{Axis, Region};
use grist_dem::Material;
use serde::{Deserialize, Deserializer, de};

use crate::{kinds::KindName, stage::Stage, systems::SystemDef};

/// A whole scenario: `Scenario(name: ..., dt: ..., ...)`.
///
/// Read it with [`crate::parse_with`]: `systems` is filled by the second pass, which reads each
/// entry as its registered kind.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct Scenario {
    /// Name; the default output folder is `out/<name>`.
    pub name: String,
    /// Seed of every random draw. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Timestep, s (> 0).
    pub dt: f64,
    /// Simulation box.
    pub domain: DomainDef,
    /// Interval of the `thermo.csv` rows, steps (≥ 1); the last step of every run stage has a
    /// row too. Default 1000.
    #[serde(default = "default_thermo_every")]
    pub thermo_every: u64,
    /// Materials by name, in file order.
    pub materials: Named<Material>,
    /// Wall primitives. Default none.
    #[serde(default)]
    pub walls: Vec<WallDef>,
    /// Insertion commands, in order. Default none.
    #[serde(default)]
    pub insert: Vec<InsertDef>,
    /// The systems, in run order within each phase.
    #[serde(skip)]
    pub systems: Vec<SystemDef>,
    /// The first pass's view of `systems`: each entry's kind name.
    #[serde(default, rename = "systems")]
    pub(crate) kind_names: Vec<KindName>,
    /// The stages of the run, executed in order.
    pub stages: Vec<Stage>,
}

fn default_thermo_every() -> u64 {
    1000
}

/// `domain: (lo: (x, y, z), hi: (x, y, z), periodic: (bool, bool, bool))`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainDef {
    /// Lower corner, m.
    pub lo: DVec3,
    /// Upper corner, m.
    pub hi: DVec3,
    /// Periodicity per axis. Default none.
    #[serde(default)]
    pub periodic: (bool, bool, bool),
}

/// A wall primitive.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum WallDef {
    /// `Plane(id, material, point, normal, velocity, angular_velocity, oscillation)`: particles live on the
    /// side the normal points to.
    Plane {
        /// Identifier (unique among walls).
        id: String,
        /// Material name.
        material: String,
        /// A point of the plane, m.
        point: DVec3,
        /// Normal towards the particles (normalised on load; non-zero).
        normal: DVec3,
        /// Translational velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
        /// Angular velocity of the surface about `point`, rad/s. Default zero.
        #[serde(default)]
        angular_velocity: DVec3,
        /// A `Wiggle(amplitude, period)` or, for a mesh, a `Riggle(axis, amplitude_deg,
        /// period)` on top of the steady motion. Default none.
        #[serde(default)]
        oscillation: Option<grist_dem::Oscillation>,
    },
    /// `Box(id, material, lo, hi, velocity, angular_velocity, oscillation)`: six inward-facing planes.
    Box {
        /// Identifier.
        id: String,
        /// Material name.
        material: String,
        /// Lower corner, m.
        lo: DVec3,
        /// Upper corner, m.
        hi: DVec3,
        /// Translational velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
        /// Angular velocity of each face about its corner point, rad/s. Default zero.
        #[serde(default)]
        angular_velocity: DVec3,
        /// A `Wiggle(amplitude, period)` or, for a mesh, a `Riggle(axis, amplitude_deg,
        /// period)` on top of the steady motion. Default none.
        #[serde(default)]
        oscillation: Option<grist_dem::Oscillation>,
    },
    /// `Cylinder(id, material, axis, center: (a, b), radius, inside [true], velocity,
    /// angular_velocity, oscillation)`: `center` holds the two coordinates normal to the axis, in x-y-z order.
    Cylinder {
        /// Identifier.
        id: String,
        /// Material name.
        material: String,
        /// Axis direction.
        axis: Axis,
        /// Axis position in the plane normal to it, m.
        center: (f64, f64),
        /// Radius, m (> 0).
        radius: f64,
        /// Whether particles are inside. Default true.
        #[serde(default = "yes")]
        inside: bool,
        /// Translational velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
        /// Angular velocity of the surface about the axis, rad/s (a rotating drum). Default
        /// zero.
        #[serde(default)]
        angular_velocity: DVec3,
        /// A `Wiggle(amplitude, period)` or, for a mesh, a `Riggle(axis, amplitude_deg,
        /// period)` on top of the steady motion. Default none.
        #[serde(default)]
        oscillation: Option<grist_dem::Oscillation>,
    },
    /// `Mesh(id, material, file, scale [1], rotate, translate, curvature [10], center,
    /// velocity, angular_velocity, oscillation)`: the triangles of an STL file (ASCII or binary), scaled, rotated
    /// about the origin, then translated (LIGGGHTS `fix mesh/surface`).
    Mesh {
        /// Identifier.
        id: String,
        /// Material name.
        material: String,
        /// The STL file, relative to the scenario's folder.
        file: String,
        /// Factor from the file's units to m (0.001 for millimetres). Default 1.
        #[serde(default = "unit")]
        scale: f64,
        /// `(axis: (x, y, z), angle: degrees)`, about the origin after scaling. Default none.
        #[serde(default)]
        rotate: Option<grist_dem::mesh::placement::Rotation>,
        /// Shift after rotating, m. Default zero.
        #[serde(default)]
        translate: DVec3,
        /// The largest angle between two faces of one smooth surface, degrees, in [0, 90)
        /// (LIGGGHTS `curvature`): a sphere in a shallower concave crease gets one contact.
        /// Default 10.
        #[serde(default = "curvature_deg")]
        curvature: f64,
        /// The point (after placing) that `angular_velocity` and a riggle turn the mesh
        /// about, m. Default the origin.
        #[serde(default)]
        center: DVec3,
        /// Translational velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
        /// Angular velocity of the mesh about `center`, rad/s (a mesh drum, a mixer blade):
        /// the triangles turn. Default zero.
        #[serde(default)]
        angular_velocity: DVec3,
        /// A `Wiggle(amplitude, period)` or, for a mesh, a `Riggle(axis, amplitude_deg,
        /// period)` on top of the steady motion. Default none.
        #[serde(default)]
        oscillation: Option<grist_dem::Oscillation>,
    },
}

fn yes() -> bool {
    true
}

fn unit() -> f64 {
    1.0
}

/// A radius distribution, m: `Constant(r)`, `Uniform(lo, hi)`, `Normal(mean, sd, lo, hi)`
/// (redrawn until inside `[lo, hi]`) or `Discrete([(r, weight), ...])`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub enum RadiusDef {
    /// Every particle has this radius.
    Constant(f64),
    /// Uniform in `[lo, hi]`.
    Uniform(f64, f64),
    /// Normal `(mean, sd, lo, hi)`.
    Normal(f64, f64, f64, f64),
    /// `(radius, weight)` pairs.
    Discrete(Vec<(f64, f64)>),
}

/// An insertion command.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum InsertDef {
    /// Random non-overlapping packing at startup, to a `count` or a `volume_fraction`
    /// (exactly one of the two).
    Pack {
        /// Where.
        region: Region,
        /// Number of particles.
        #[serde(default)]
        count: Option<usize>,
        /// Solid volume over region volume, in (0, 0.6].
        #[serde(default)]
        volume_fraction: Option<f64>,
        /// Radius distribution.
        radius: RadiusDef,
        /// Material name.
        material: String,
        /// Group name. Default none (the group "all").
        #[serde(default)]
        group: Option<String>,
        /// Initial velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
        /// Random draws per requested particle (LIGGGHTS `maxattempt`). Default 200.
        #[serde(default = "default_attempts")]
        max_attempts: usize,
    },
    /// A simple cubic lattice filling `region`, at startup.
    Lattice {
        /// Where.
        region: Region,
        /// Lattice spacing, m (at least the largest diameter).
        spacing: f64,
        /// Radius distribution.
        radius: RadiusDef,
        /// Material name.
        material: String,
        /// Group name. Default none.
        #[serde(default)]
        group: Option<String>,
        /// Initial velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
    },
    /// Pours `rate` particles per second into `region` until time `until`.
    Pour {
        /// Where.
        region: Region,
        /// Particles per second (> 0).
        rate: f64,
        /// End time, s (> 0).
        until: f64,
        /// Radius distribution.
        radius: RadiusDef,
        /// Material name.
        material: String,
        /// Group name. Default none.
        #[serde(default)]
        group: Option<String>,
        /// Initial velocity, m/s. Default zero.
        #[serde(default)]
        velocity: DVec3,
    },
    /// Particles from a CSV file with header `x,y,z,vx,vy,vz,radius` and optional columns
    /// `id,omega_x,omega_y,omega_z,group` (a group column holds group names).
    FromFile {
        /// The CSV file, relative to the scenario's folder.
        path: String,
        /// Material name.
        material: String,
        /// Group name for rows without a `group` column. Default none.
        #[serde(default)]
        group: Option<String>,
    },
}

fn default_attempts() -> usize {
    200
}

/// A map from names to values that keeps file order and refuses a repeated name.
#[derive(Clone, Debug, PartialEq)]
pub struct Named<V>(pub Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Named<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> de::Visitor<'de> for Visit<V> {
            type Value = Named<V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a map { \"name\": value, ... }")
            }
            fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out: Vec<(String, V)> = Vec::new();
                while let Some(name) = map.next_key::<String>()? {
                    if out.iter().any(|(n, _)| *n == name) {
                        return Err(de::Error::custom(format!("duplicate name `{name}`")));
                    }
                    let value = map.next_value()?;
                    out.push((name, value));
                }
                Ok(Named(out))
            }
        }
        d.deserialize_map(Visit(std::marker::PhantomData))
    }
}

fn curvature_deg() -> f64 {
    grist_dem::mesh::CURVATURE_DEG
}
