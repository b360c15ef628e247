//! The `DumpMesh` kind: VTK poly-data dumps (`.vtp`) of the mesh walls with their loads.

use std::sync::Arc;

use grist_core::SimPlugin;
use grist_io::DumpMeshPlugin;
use serde::Deserialize;

use super::SystemKind;
use crate::compile::Context;

/// `DumpMesh(every, path [mesh], walls [every mesh wall])`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DumpMeshDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// Folder (and collection) name below the output folder. Default `mesh`.
    #[serde(default = "default_mesh_path")]
    pub path: String,
    /// The ids of the `Mesh` walls to write. Default every mesh wall.
    #[serde(default)]
    pub walls: Vec<String>,
}

fn default_mesh_path() -> String {
    "mesh".into()
}

impl SystemKind for DumpMeshDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        if self.every == 0 {
            cx.problem(format!("{at}.every"), "must be >= 1 step");
            return None;
        }
        cx.check(grist_io::dump::check_folder_name(at, &self.path))?;
        cx.claim_output(at, &self.path)?;
        Some(Arc::new(DumpMeshPlugin {
            every: self.every,
            dir: cx.out_dir.clone(),
            name: self.path.clone(),
            walls: self.walls.clone(),
        }))
    }
}
