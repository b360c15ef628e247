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

    /// Reads every particle of every process of a decomposed run onto every process, in id
    /// order (a collective; 16 words a particle): the one-process snapshot.
    pub fn gather_whole(world: &mut World, ranks: &grist_core::ranks::Ranks) -> Self {
        let mine = Self::gather(world);
        let mut words = Vec::with_capacity(mine.id.len() * 16);
        for (k, id) in mine.id.iter().enumerate() {
            words.push(*id);
            let three = |a: &[f64]| [a[3 * k], a[3 * k + 1], a[3 * k + 2]];
            let reals = (three(&mine.position).into_iter())
                .chain([mine.radius[k], mine.mass[k]])
                .chain(three(&mine.velocity))
                .chain(three(&mine.omega))
                .chain(three(&mine.force));
            words.extend(reals.map(f64::to_bits));
            words.push(u64::from(mine.group[k]));
        }
        let mut rows: Vec<Vec<u64>> = (ranks.gather_words(&words).iter())
            .flat_map(|w| w.chunks_exact(16).map(<[u64]>::to_vec).collect::<Vec<_>>())
            .collect();
        rows.sort_unstable_by_key(|w| w[0]);
        let mut s = Self::default();
        for w in rows {
            let f = |k: usize| f64::from_bits(w[k]);
            s.id.push(w[0]);
            s.position.extend([f(1), f(2), f(3)]);
            s.radius.push(f(4));
            s.mass.push(f(5));
            s.velocity.extend([f(6), f(7), f(8)]);
            s.omega.extend([f(9), f(10), f(11)]);
            s.force.extend([f(12), f(13), f(14)]);
            s.group.push(w[15] as u16);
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
        if self.is_empty() {
            bytes = with_zero_counts(&bytes);
        }
        write_atomic(path, &bytes)
    }
}

/// An empty piece with its counts: vtkio leaves out `NumberOfPoints="0"` and
/// `NumberOfCells="0"`, and VTK's reader refuses a piece without them (a process whose brick
/// holds no particle writes such a piece, as does a run whose particles have all left).
fn with_zero_counts(xml: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(xml);
    text.replacen(
        "<Piece>",
        r#"<Piece NumberOfPoints="0" NumberOfCells="0">"#,
        1,
    )
    .into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_dump_states_its_zero_counts() {
        let dir = std::env::temp_dir().join(format!("grist_vtu_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("empty.vtu");
        ParticleSnapshot::default()
            .write_vtu(&path, "empty")
            .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains(r#"<Piece NumberOfPoints="0" NumberOfCells="0">"#),
            "{text}"
        );
        let back = Vtk::import(&path).unwrap();
        let DataSet::UnstructuredGrid { pieces, .. } = back.data else {
            panic!("not an unstructured grid");
        };
        assert_eq!(pieces.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
