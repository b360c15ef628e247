//! ParaView collection files (`.pvd`): an index of dumps by time, opened as a time series.

use std::path::{Path, PathBuf};

use bevy_ecs::resource::Resource;
use grist_core::SimError;

use crate::atomic::write_atomic;

/// A `.pvd` collection: `(time, file relative to the collection)` entries.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Collection {
    /// The `.pvd` file.
    pub path: PathBuf,
    /// `(simulated time in s, dataset path relative to the `.pvd` folder)`, in write order.
    pub entries: Vec<(f64, String)>,
}

impl Collection {
    /// An empty collection written to `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    /// Adds `file` at `time` (s) and rewrites the collection atomically.
    pub fn push(&mut self, time: f64, file: &Path) -> Result<(), SimError> {
        let base = self.path.parent().unwrap_or(Path::new(""));
        let rel = file.strip_prefix(base).unwrap_or(file);
        self.entries
            .push((time, rel.to_string_lossy().replace('\\', "/")));
        write_atomic(&self.path, self.to_xml().as_bytes())
    }

    /// The XML text.
    pub fn to_xml(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            s.push_str(&format!(
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                xml_escape(f)
            ));
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}

/// Every collection the output systems write, in the world (so that a run's state holds the
/// entries written so far); a dump system addresses its own by the index
/// [`Collections::add`] returned.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct Collections(pub Vec<Collection>);

impl Collections {
    /// Registers a new, empty collection written to `path`; returns its index.
    pub fn add(&mut self, path: impl Into<PathBuf>) -> usize {
        self.0.push(Collection::new(path));
        self.0.len() - 1
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
