//! What the averaging and mixing systems save in a restart file: an averaging system's
//! current values, time averages, steady-state test and particle windows (section
//! `euler:<id>`), a mixing system's counts and index (section `mixing:<id>`).

use bevy_ecs::{entity::Entity, world::World};
use grist_core::{SaveState, SimError, saved::Unfit};
use serde::{Deserialize, Serialize};

use crate::{EulerField, MixingIndex, Steady, Temporal, diffusivity::Tracks};

/// The layout version of the `euler:<id>` sections.
pub const FIELD_VERSION: u32 = 1;

/// The layout version of the `mixing:<id>` sections.
pub const MIXING_VERSION: u32 = 1;

/// An averaging system's dynamic state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FieldSaved {
    current: Vec<f64>,
    current_mass: Vec<f64>,
    current_count: Vec<f64>,
    temporal: Option<Temporal>,
    steady: Option<Steady>,
    evaluations: u64,
    last_step: Option<u64>,
    tracks: Option<Tracks>,
    current_window_mass: Vec<f64>,
}

/// The [`SaveState`] of the averaging system whose field is on `owner`.
pub(crate) struct FieldState {
    pub(crate) owner: Entity,
}

impl FieldState {
    fn field<'w>(&self, world: &'w World) -> Result<&'w EulerField, Unfit> {
        world
            .get::<EulerField>(self.owner)
            .ok_or(Unfit::from("the averaging system is gone"))
    }
}

impl SaveState for FieldState {
    type Saved = FieldSaved;

    fn save(&self, world: &mut World) -> Result<FieldSaved, Unfit> {
        let f = self.field(world)?;
        Ok(FieldSaved {
            current: f.current.clone(),
            current_mass: f.current_mass.clone(),
            current_count: f.current_count.clone(),
            temporal: f.temporal.clone(),
            steady: f.steady.clone(),
            evaluations: f.evaluations,
            last_step: f.last_step,
            tracks: f.tracks.clone(),
            current_window_mass: f.current_window_mass.clone(),
        })
    }

    fn check(&self, world: &mut World, r: &FieldSaved) -> Result<(), Unfit> {
        let f = self.field(world)?;
        let (cells, width) = (f.grid.len(), f.layout.width);
        let temporal_ok = r.temporal.as_ref().is_none_or(|t| {
            t.width == width
                && t.acc.len() == cells * width
                && t.acc_sq.len() == cells * width
                && t.mass.len() == cells
                && t.favre.len() == width
                && (t.window_mass.is_empty() || t.window_mass.len() == cells)
        });
        let steady_ok = r.steady.as_ref().is_none_or(|st| {
            st.previous.len() == cells * width
                && st.half_msd.len() == cells * width
                && st.differences.len() == cells * width
        });
        let fits = r.current.len() == cells * width
            && r.current_mass.len() == cells
            && r.current_count.len() == cells
            && (r.tracks.is_none() || r.current_window_mass.len() == cells)
            && temporal_ok
            && steady_ok;
        match fits {
            true => Ok(()),
            false => Err(format!("averages that do not fit the grid of `{}`", f.config.id).into()),
        }
    }

    fn restore(&self, world: &mut World, r: FieldSaved) -> Result<(), SimError> {
        if let Some(mut f) = world.get_mut::<EulerField>(self.owner) {
            f.current = r.current;
            f.current_mass = r.current_mass;
            f.current_count = r.current_count;
            f.temporal = r.temporal;
            f.steady = r.steady;
            f.evaluations = r.evaluations;
            f.last_step = r.last_step;
            if r.tracks.is_some() {
                f.tracks = r.tracks;
                f.current_window_mass = r.current_window_mass;
            }
        }
        crate::cells::refresh_cells(world);
        Ok(())
    }
}

/// A mixing system's counts and index.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MixingSaved {
    counts: Vec<[u32; 2]>,
    lacey: f64,
}

/// The [`SaveState`] of the mixing system on `owner`.
pub(crate) struct MixingState {
    pub(crate) owner: Entity,
}

impl SaveState for MixingState {
    type Saved = MixingSaved;

    fn save(&self, world: &mut World) -> Result<MixingSaved, Unfit> {
        let m = world.get::<MixingIndex>(self.owner);
        let m = m.ok_or("the mixing system is gone")?;
        Ok(MixingSaved {
            counts: m.counts.clone(),
            lacey: m.lacey,
        })
    }

    fn check(&self, world: &mut World, s: &MixingSaved) -> Result<(), Unfit> {
        match world.get::<MixingIndex>(self.owner) {
            Some(m) if m.counts.len() == s.counts.len() => Ok(()),
            Some(m) => Err(format!(
                "mixing counts that do not fit the grid of `{}`",
                m.config.id
            )
            .into()),
            None => Err("the mixing system is gone".into()),
        }
    }

    fn restore(&self, world: &mut World, s: MixingSaved) -> Result<(), SimError> {
        if let Some(mut m) = world.get_mut::<MixingIndex>(self.owner) {
            m.counts = s.counts;
            m.lacey = s.lacey;
        }
        Ok(())
    }
}
