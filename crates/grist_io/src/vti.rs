//! Euler dumps (`dump euler/vtk/custom`): VTK XML image data (`.vti`) with one cell array per
//! property (temporal systems: the mean, and the variance as `<name>_var`) plus `count`, in
//! base64 f64 (full precision), indexed by a `.pvd` collection.

use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use grist_core::{SimClock, SimError, SimPlugin, SimStatus, Simulation};
use grist_euler::{EulerField, Property};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, Extent, ImageDataPiece, Piece, Version, Vtk,
};

use crate::{
    atomic::{output_error, write_atomic},
    dump::{add_collection, add_output_system, check_folder_name, write_indexed},
};

/// The VTK model of a field's current output: its grid as image data with cell arrays.
pub fn field_vtk(field: &EulerField, title: &str) -> Vtk {
    let g = &field.grid;
    let cells = g.len();
    let l = &field.layout;
    let mut arrays = Vec::new();
    for (p, &o) in l.properties.iter().zip(&l.offsets) {
        let nc = p.components();
        let mean: Vec<f64> = (0..cells)
            .flat_map(|c| (0..nc).map(move |a| (c, a)))
            .map(|(c, a)| field.value(c, o + a))
            .collect();
        let attr = if nc == 3 {
            Attribute::vectors(p.name())
        } else {
            Attribute::scalars(p.name(), nc as u32)
        };
        arrays.push(attr.with_data(mean));
        if let Some(t) = &field.temporal {
            let var: Vec<f64> = (0..cells)
                .flat_map(|c| (0..nc).map(move |a| (c, a)))
                .map(|(c, a)| t.variance(c, o + a))
                .collect();
            arrays.push(Attribute::scalars(format!("{}_var", p.name()), nc as u32).with_data(var));
        }
    }
    if !l.has(Property::Count) {
        arrays.push(Attribute::scalars("count", 1).with_data(field.current_count.clone()));
    }
    let n = g.n.as_ivec3();
    let extent = Extent::Ranges([0..=n.x, 0..=n.y, 0..=n.z]);
    Vtk {
        version: Version::new(),
        title: title.to_owned(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::ImageData {
            extent: extent.clone(),
            origin: g.lo.as_vec3().to_array(),
            spacing: g.h.as_vec3().to_array(),
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes {
                    point: vec![],
                    cell: arrays,
                },
            }))],
        },
    }
}

/// Writes `field` as a `.vti` file, atomically.
pub fn write_vti(field: &EulerField, path: &Path, title: &str) -> Result<(), SimError> {
    let mut bytes = Vec::new();
    field_vtk(field, title)
        .write_xml(&mut bytes)
        .map_err(|e| output_error(path, e))?;
    write_atomic(path, &bytes)
}

/// Writes the averaging system `source` to `<dir>/<name>/<source>_<step>.vti` every `every`
/// steps (once it has evaluated), indexed by `<dir>/<source>.pvd`.
#[derive(Clone, Debug, PartialEq)]
pub struct DumpEulerPlugin {
    /// The averaging system's id.
    pub source: String,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The output folder.
    pub dir: PathBuf,
    /// Sub-folder of the `.vti` files. Default `euler`.
    pub name: String,
}

impl DumpEulerPlugin {
    /// Checks the interval and the folder name; errors name `<at>.every` or `<at>.path`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config(format!("{at}.every"), "must be >= 1 step"));
        }
        check_folder_name(at, &self.name)
    }
}

impl SimPlugin for DumpEulerPlugin {
    /// Across processes, every process holds the same cells; rank 0 writes them.
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        self.validate("dump_euler")?;
        let (every, source) = (self.every, self.source.clone());
        let folder = self.dir.join(&self.name);
        let collection = add_collection(sim, self.dir.join(format!("{}.pvd", self.source)));
        add_output_system(sim, move |world: &mut World| {
            let clock = *world.resource::<SimClock>();
            if !clock.step.is_multiple_of(every) || world.resource::<SimStatus>().error.is_some() {
                return;
            }
            if !grist_core::ranks::writes_once(world) {
                return;
            }
            let file = folder.join(format!("{source}_{}.vti", clock.step));
            let mut q = world.query::<&EulerField>();
            if !q
                .iter(world)
                .any(|f| f.config.id == source && f.evaluations > 0)
            {
                return;
            }
            let title = format!("grist euler {source} step {}", clock.step);
            write_indexed(world, collection, &file, |world| {
                let mut q = world.query::<&EulerField>();
                match q.iter(world).find(|f| f.config.id == source) {
                    Some(field) => write_vti(field, &file, &title),
                    None => Ok(()),
                }
            });
        });
        Ok(())
    }
}
