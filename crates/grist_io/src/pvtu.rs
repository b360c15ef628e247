//! The `.pvtu` file that ties the pieces of a decomposed run's particle dump together (one
//! `.vtu` per process), so that ParaView and VTK's `vtkXMLPUnstructuredGridReader` open them
//! as one data set. It declares the arrays of [`crate::vtu::ParticleSnapshot::to_vtk`].

use std::path::Path;

use grist_core::SimError;

use crate::atomic::write_atomic;

/// The point arrays of a particle dump: name, VTK type, components.
const ARRAYS: [(&str, &str, u32); 7] = [
    ("id", "UInt64", 1),
    ("radius", "Float64", 1),
    ("mass", "Float64", 1),
    ("v", "Float64", 3),
    ("omega", "Float64", 3),
    ("f", "Float64", 3),
    ("group", "UInt16", 1),
];

/// The text of a `.pvtu` over the piece files `pieces` (paths relative to the `.pvtu`).
pub fn pvtu_text(pieces: &[String]) -> String {
    let mut t = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <PUnstructuredGrid GhostLevel=\"0\">\n    <PPointData>\n",
    );
    for (name, kind, n) in ARRAYS {
        t.push_str(&format!(
            "      <PDataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{n}\"/>\n"
        ));
    }
    t.push_str("    </PPointData>\n    <PPoints>\n      <PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n    </PPoints>\n");
    for p in pieces {
        t.push_str(&format!("    <Piece Source=\"{p}\"/>\n"));
    }
    t.push_str("  </PUnstructuredGrid>\n</VTKFile>\n");
    t
}

/// Writes the `.pvtu` at `path` over `pieces`, atomically.
pub fn write_pvtu(path: &Path, pieces: &[String]) -> Result<(), SimError> {
    write_atomic(path, pvtu_text(pieces).as_bytes())
}
