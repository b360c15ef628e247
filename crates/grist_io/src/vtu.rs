//! Particle dumps: VTK XML unstructured grids (`.vtu`), one vertex cell per particle, with the
//! arrays of SPEC section 6 (`id`, `radius`, `mass`, `v`, `omega`, `f`, `group`), f64 in
//! base64 binary (full precision).

use std::path::Path;

use bevy_ecs::prelude::*;
use grist_core::{Force, Group, Mass, Omega, ParticleId, Position, Radius, SimError, Velocity};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

use crate::atomic::{output_error, write_atomic};

/// Every particle's dumped state, in id order (structure of arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleSnapshot {
    /// `ParticleId`s, ascending.
    pub id: Vec<u64>,
    /// Centres, m (x, y, z interleaved).
    pub position: Vec<f64>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// Velocities, m/s (interleaved).
    pub velocity: Vec<f64>,
    /// Angular velocities, rad/s (interleaved).
    pub omega: Vec<f64>,
    /// Forces of the last force phase, N (interleaved).
    pub force: Vec<f64>,
    /// Group tags.
    pub group: Vec<u16>,
}

impl ParticleSnapshot {
    /// Reads every particle of `world`.
    pub fn gather(world: &mut World) -> Self {
        let mut rows: Vec<_> = world
            .query::<(
                &ParticleId,
                &Position,
                &Radius,
                &Mass,
                &Velocity,
                &Omega,
                &Force,
                Option<&Group>,
            )>()
            .iter(world)
            .map(|(id, x, r, m, v, w, f, g)| {
                (
                    id.0,
                    x.0,
                    r.0,
                    m.0,
                    v.0,
                    w.0,
                    f.0,
                    g.copied().unwrap_or_default(),
                )
            })
            .collect();
        rows.sort_unstable_by_key(|r| r.0);
        let mut s = Self::default();
        for (id, x, r, m, v, w, f, g) in rows {
            s.id.push(id);
            s.position.extend_from_slice(&x.to_array());
            s.radius.push(r);
            s.mass.push(m);
            s.velocity.extend_from_slice(&v.to_array());
            s.omega.extend_from_slice(&w.to_array());
            s.force.extend_from_slice(&f.to_array());
            s.group.push(g.0);
        }
        s
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// The VTK model of this snapshot.
    pub fn to_vtk(&self, title: &str) -> Vtk {
        let n = self.len() as u64;
        let point = vec![
            Attribute::scalars("id", 1).with_data(self.id.clone()),
            Attribute::scalars("radius", 1).with_data(self.radius.clone()),
            Attribute::scalars("mass", 1).with_data(self.mass.clone()),
            Attribute::vectors("v").with_data(self.velocity.clone()),
            Attribute::vectors("omega").with_data(self.omega.clone()),
            Attribute::vectors("f").with_data(self.force.clone()),
            Attribute::scalars("group", 1).with_data(self.group.clone()),
        ];
        Vtk {
            version: Version::new(),
            title: title.to_owned(),
            byte_order: ByteOrder::LittleEndian,
            file_path: None,
            data: DataSet::inline(UnstructuredGridPiece {
                points: self.position.clone().into(),
                cells: Cells {
                    cell_verts: VertexNumbers::XML {
                        connectivity: (0..n).collect(),
                        offsets: (1..=n).collect(),
                    },
                    types: vec![CellType::Vertex; n as usize],
                },
                data: Attributes {
                    point,
                    cell: vec![],
                },
            }),
        }
    }

    /// Writes this snapshot as a `.vtu` file, atomically.
    pub fn write_vtu(&self, path: &Path, title: &str) -> Result<(), SimError> {
        let mut bytes = Vec::new();
        self.to_vtk(title)
            .write_xml(&mut bytes)
            .map_err(|e| output_error(path, e))?;
        write_atomic(path, &bytes)
    }
}
