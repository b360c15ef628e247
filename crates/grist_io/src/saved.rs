//! What the output systems save in a restart file: a residence recorder's state and the CSV
//! it has written (section `residence:<id>`), `thermo.csv` as written (`thermo`), the `.pvd`
//! collections' entries and the list of files written (`outputs`). Restoring rewrites the
//! CSVs as they were into the resumed run's output folder.

use std::{collections::BTreeMap, path::Path};

use bevy_ecs::{entity::Entity, world::World};
use grist_core::{SaveState, SimError, saved::Unfit};
use serde::{Deserialize, Serialize};

use crate::{
    Collections, OutputFiles, ResidenceRecorder, ThermoTable, residence::Exit, write_atomic,
};

/// The layout version of the `residence:<id>`, `thermo` and `outputs` sections.
pub const VERSION: u32 = 1;

fn text_of(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// A residence recorder's state and the CSV it has written.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ResidenceSaved {
    /// Tagged particles and their tagging times, s.
    tagged: BTreeMap<u64, f64>,
    /// Exits not yet written.
    pending: Vec<Exit>,
    /// Exits so far and their summed residence time, s.
    exits: u64,
    /// s.
    total_time: f64,
    /// Whether the header is written.
    rows_written: bool,
    /// The CSV's content so far.
    text: String,
}

/// The [`SaveState`] of the residence recorder on `owner`.
pub(crate) struct ResidenceState {
    pub(crate) owner: Entity,
}

impl SaveState for ResidenceState {
    type Saved = ResidenceSaved;

    fn save(&self, world: &mut World) -> Result<ResidenceSaved, Unfit> {
        let r = world.get::<ResidenceRecorder>(self.owner);
        let r = r.ok_or("the residence recorder is gone")?;
        Ok(ResidenceSaved {
            tagged: r.tagged.clone(),
            pending: r.pending.clone(),
            exits: r.exits,
            total_time: r.total_time,
            rows_written: r.rows_written,
            text: text_of(&r.config.path),
        })
    }

    fn restore(&self, world: &mut World, s: ResidenceSaved) -> Result<(), SimError> {
        let Some(mut r) = world.get_mut::<ResidenceRecorder>(self.owner) else {
            return Ok(());
        };
        r.tagged = s.tagged;
        r.pending = s.pending;
        r.exits = s.exits;
        r.total_time = s.total_time;
        r.rows_written = s.rows_written;
        let path = r.config.path.clone();
        // A decomposed run's CSV is rank 0's to write.
        if !grist_core::ranks::writes_once(world) {
            return Ok(());
        }
        write_atomic(&path, s.text.as_bytes())
    }
}

/// The [`SaveState`] of `thermo.csv`: rows written and the text.
pub(crate) struct ThermoState;

impl SaveState for ThermoState {
    type Saved = (u64, String);

    fn save(&self, world: &mut World) -> Result<(u64, String), Unfit> {
        let t = world
            .get_resource::<ThermoTable>()
            .ok_or("no thermo table")?;
        Ok((t.rows, text_of(&t.path)))
    }

    fn restore(&self, world: &mut World, (rows, text): (u64, String)) -> Result<(), SimError> {
        let Some(mut t) = world.get_resource_mut::<ThermoTable>() else {
            return Ok(());
        };
        t.rows = rows;
        t.last_step = crate::thermo::last_row_step(&text);
        let path = t.path.clone();
        // A decomposed run's table is rank 0's to write.
        if !grist_core::ranks::writes_once(world) {
            return Ok(());
        }
        write_atomic(&path, text.as_bytes())
    }
}

/// Every collection's entries, by index, and the files written.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OutputsSaved {
    collections: Vec<Vec<(f64, String)>>,
    files: Vec<std::path::PathBuf>,
}

/// The [`SaveState`] of [`Collections`] and [`OutputFiles`].
pub(crate) struct OutputsState;

impl SaveState for OutputsState {
    type Saved = OutputsSaved;

    fn save(&self, world: &mut World) -> Result<OutputsSaved, Unfit> {
        Ok(OutputsSaved {
            collections: world
                .get_resource::<Collections>()
                .map(|c| c.0.iter().map(|c| c.entries.clone()).collect())
                .unwrap_or_default(),
            files: world
                .get_resource::<OutputFiles>()
                .map(|f| f.files.clone())
                .unwrap_or_default(),
        })
    }

    fn check(&self, world: &mut World, s: &OutputsSaved) -> Result<(), Unfit> {
        let n = world.get_resource::<Collections>().map_or(0, |c| c.0.len());
        match s.collections.len() == n {
            true => Ok(()),
            false => Err(format!("{} collections for {n}", s.collections.len()).into()),
        }
    }

    fn restore(&self, world: &mut World, s: OutputsSaved) -> Result<(), SimError> {
        if let Some(mut c) = world.get_resource_mut::<Collections>() {
            for (c, entries) in c.0.iter_mut().zip(s.collections) {
                c.entries = entries;
            }
        }
        if let Some(mut f) = world.get_resource_mut::<OutputFiles>() {
            f.files = s.files;
        }
        Ok(())
    }
}
