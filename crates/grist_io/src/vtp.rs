//! Mesh dumps: VTK XML poly data (`.vtp`) of mesh walls where they are now, one polygon per
//! triangle with the load the particles put on it (LIGGGHTS `dump mesh/vtk` with `stress`):
//! cell arrays `mesh` (the wall's index among those dumped), `f` (N), `normal`, `pressure` and
//! `shear` (Pa), f64 in base64 binary.

use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{SimClock, SimError, SimPlugin, SimStatus, Simulation, ranks::Ranks};
use grist_dem::{
    ContactConfig, Materials, WallShape, Walls,
    contact::{ContactState, loads::triangle_forces},
};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, PolyDataPiece, Version, VertexNumbers, Vtk,
};

use crate::{
    atomic::{output_error, write_atomic},
    dump::{add_collection, add_output_system, check_folder_name, write_indexed},
};

/// The triangles of some mesh walls and their loads, in wall order then triangle order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshSnapshot {
    /// Vertices, m: three per triangle (x, y, z interleaved), not shared.
    pub points: Vec<f64>,
    /// Per triangle, the index of its wall among those dumped.
    pub mesh: Vec<u32>,
    /// Per triangle, the force the particles put on it, N (interleaved).
    pub force: Vec<f64>,
    /// Per triangle, its unit normal (the right-hand rule on its vertex order).
    pub normal: Vec<f64>,
    /// Per triangle, the normal part of its force over its area, `|f·n| / A`, Pa.
    pub pressure: Vec<f64>,
    /// Per triangle, the tangential part of its force over its area, `|f − (f·n) n| / A`, Pa.
    pub shear: Vec<f64>,
}

impl MeshSnapshot {
    /// The mesh walls number `walls` of `world` (indices into [`Walls`]) with the loads of
    /// the last force phase (zero without a contact system). In a decomposed run this is a
    /// collective: every process adds its particles' loads.
    pub fn gather(world: &World, walls: &[usize]) -> Self {
        let all = world.resource::<Walls>();
        let ranks = world.get_resource::<Ranks>();
        let forces = match (
            world.get_resource::<ContactState>(),
            world.get_resource::<Materials>(),
            world.get_resource::<ContactConfig>(),
        ) {
            (Some(s), Some(m), Some(c)) => triangle_forces(s, all, m, c, ranks),
            _ => Vec::new(),
        };
        let mut out = Self::default();
        for (index, &k) in walls.iter().enumerate() {
            let triangles = all.0[k].placed_triangles().unwrap_or_default();
            for (t, tri) in triangles.iter().enumerate() {
                let f = (forces.get(k).and_then(|f| f.get(t))).map_or(DVec3::ZERO, |f| *f);
                out.push(index as u32, tri, f);
            }
        }
        out
    }

    fn push(&mut self, mesh: u32, tri: &[DVec3; 3], f: DVec3) {
        let cross = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        let (area, n) = (0.5 * cross.length(), cross.normalize_or_zero());
        let fn_ = f.dot(n);
        tri.iter().for_each(|v| self.points.extend(v.to_array()));
        self.mesh.push(mesh);
        self.force.extend(f.to_array());
        self.normal.extend(n.to_array());
        self.pressure.push(fn_.abs() / area);
        self.shear.push((f - fn_ * n).length() / area);
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.mesh.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.mesh.is_empty()
    }

    /// The VTK model of this snapshot.
    pub fn to_vtk(&self, title: &str) -> Vtk {
        let n = self.len() as u64;
        let cell = vec![
            Attribute::scalars("mesh", 1).with_data(self.mesh.clone()),
            Attribute::vectors("f").with_data(self.force.clone()),
            Attribute::vectors("normal").with_data(self.normal.clone()),
            Attribute::scalars("pressure", 1).with_data(self.pressure.clone()),
            Attribute::scalars("shear", 1).with_data(self.shear.clone()),
        ];
        Vtk {
            version: Version::new(),
            title: title.to_owned(),
            byte_order: ByteOrder::LittleEndian,
            file_path: None,
            data: DataSet::inline(PolyDataPiece {
                points: self.points.clone().into(),
                verts: None,
                lines: None,
                polys: Some(VertexNumbers::XML {
                    connectivity: (0..3 * n).collect(),
                    offsets: (1..=n).map(|k| 3 * k).collect(),
                }),
                strips: None,
                data: Attributes {
                    point: vec![],
                    cell,
                },
            }),
        }
    }

    /// Writes this snapshot as a `.vtp` file, atomically.
    pub fn write_vtp(&self, path: &Path, title: &str) -> Result<(), SimError> {
        let mut bytes = Vec::new();
        self.to_vtk(title)
            .write_xml(&mut bytes)
            .map_err(|e| output_error(path, e))?;
        write_atomic(path, &bytes)
    }
}

/// Writes mesh walls with their loads to `<dir>/<name>/<name>_<step>.vtp` every `every` steps
/// (and at step 0), indexed by the collection `<dir>/<name>.pvd` (LIGGGHTS `dump mesh/vtk`).
#[derive(Clone, Debug, PartialEq)]
pub struct DumpMeshPlugin {
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The output folder the files go below.
    pub dir: PathBuf,
    /// Base name of the files and of the collection. Default `mesh`.
    pub name: String,
    /// The ids of the mesh walls to write; empty: every mesh wall.
    pub walls: Vec<String>,
}

impl DumpMeshPlugin {
    /// The indices of the walls to dump among `walls`; errors name `<at>.walls[k]` for an id
    /// that is not a mesh wall's, or `<at>.walls` when there is no mesh wall at all.
    pub fn chosen(&self, walls: &Walls, at: &str) -> Result<Vec<usize>, SimError> {
        let is_mesh = |k: &usize| matches!(walls.0[*k].shape, WallShape::Mesh { .. });
        let meshes: Vec<usize> = (0..walls.0.len()).filter(is_mesh).collect();
        if meshes.is_empty() {
            return Err(SimError::config(
                format!("{at}.walls"),
                "there is no `Mesh` wall to dump",
            ));
        }
        if self.walls.is_empty() {
            return Ok(meshes);
        }
        let find = |(j, id): (usize, &String)| {
            let k = meshes.iter().find(|&&k| walls.0[k].id == *id);
            k.copied().ok_or_else(|| {
                let ids: Vec<&str> = meshes.iter().map(|&k| walls.0[k].id.as_str()).collect();
                SimError::config(
                    format!("{at}.walls[{j}]"),
                    format!("`{id}` is not a mesh wall; the mesh walls are {ids:?}"),
                )
            })
        };
        self.walls.iter().enumerate().map(find).collect()
    }
}

impl SimPlugin for DumpMeshPlugin {
    /// Across processes, every process adds its particles' loads to every triangle's (a
    /// collective, whatever its status) and rank 0 writes the file.
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let at = sim.at();
        if self.every == 0 {
            return Err(SimError::config(format!("{at}.every"), "must be >= 1 step"));
        }
        check_folder_name(&at, &self.name)?;
        let chosen = self.chosen(sim.world_mut().resource::<Walls>(), &at)?;
        let (every, name) = (self.every, self.name.clone());
        let folder = self.dir.join(&self.name);
        let collection = add_collection(sim, self.dir.join(format!("{}.pvd", self.name)));
        let dump = move |world: &mut World| {
            let clock = *world.resource::<SimClock>();
            let ranks = world.get_resource::<Ranks>().cloned();
            let failed = world.resource::<SimStatus>().error.is_some();
            if !clock.step.is_multiple_of(every) || (failed && ranks.is_none()) {
                return;
            }
            let snapshot = MeshSnapshot::gather(world, &chosen);
            if ranks.is_some_and(|r| r.any(failed) || !r.is_root()) {
                return;
            }
            let file = folder.join(format!("{name}_{}.vtp", clock.step));
            let title = format!("grist mesh step {} time {:e} s", clock.step, clock.time());
            write_indexed(world, collection, &file, |_| {
                snapshot.write_vtp(&file, &title)
            });
        };
        add_output_system(sim, dump);
        Ok(())
    }
}
