//! A `Mesh` wall's triangles: its STL file read, placed and checked (each triangle, and that
//! the mesh meets the domain). Problems name `walls[k].file`, or the placement keyword that
//! caused them.

use grist_dem::mesh::{TriMesh, placement::Placement};

use crate::compile::Context;

/// The mesh of the `Mesh` wall at `at`, from `file` (relative to the scenario's folder) as
/// `placement` puts it, or `None` with the problem reported.
pub(crate) fn load(
    at: &str,
    file: &str,
    placement: &Placement,
    cx: &mut Context,
) -> Option<TriMesh> {
    cx.check(placement.validate(at))?;
    let path = cx.base_dir.join(file);
    let field = format!("{at}.file");
    let mut triangles = match grist_io::stl::read_stl(&path) {
        Ok(t) => t,
        Err(e) => {
            cx.problem(field, e.to_string());
            return None;
        }
    };
    if let Some(k) = (triangles.iter()).position(|t| t.iter().any(|v| !v.is_finite())) {
        cx.problem(
            field,
            format!("`{}`: triangle {k} has a non-finite vertex", path.display()),
        );
        return None;
    }
    cx.check(placement.apply(&mut triangles, at))?;
    let mesh = match TriMesh::new(triangles) {
        Ok(m) => m,
        Err(e) => {
            cx.problem(field, format!("`{}`: {e}", path.display()));
            return None;
        }
    };
    let (lo, hi) = mesh.bounds();
    let d = cx.domain;
    if cx.domain_ok && (0..3).any(|a| hi[a] < d.lo[a] || lo[a] > d.hi[a]) {
        cx.problem(
            field,
            format!(
                "the mesh lies entirely outside `domain` (as placed by `{at}.scale`, `{at}.rotate` and `{at}.translate`): it spans {:?}..{:?} m, the domain {:?}..{:?} m",
                lo.to_array(),
                hi.to_array(),
                d.lo.to_array(),
                d.hi.to_array()
            ),
        );
        return None;
    }
    Some(mesh)
}
