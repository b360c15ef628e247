//! `Residence`: residence times. A particle is tagged with the time at which it is first seen
//! inside the `inlet` region and, once tagged, timed when it is first seen inside the
//! `outlet` region; each exit appends a row `id,t_in,t_out,residence_time` (s) to a CSV in
//! the output folder, and the particle may be tagged again. Times are step times, so each is
//! exact to one step `dt`.

use std::{collections::BTreeMap, path::PathBuf};

use bevy_ecs::prelude::*;
use grist_core::{
    GlobalScalars, Group, ParticleId, Position, SimClock, SimError, SimPlugin, SimStatus, SimStep,
    Simulation, StepSystems,
};
use grist_core::{PluginLabel, Region, ranks::Ranks};

use crate::{
    atomic::append_whole,
    dump::{OutputFiles, add_output_system},
};

/// Configuration of one residence-time recorder.
#[derive(Clone, Debug, PartialEq)]
pub struct ResidenceConfig {
    /// Identifier (names the scalars `<id>.exits` and `<id>.mean_residence_time`).
    pub id: String,
    /// Only particles of this group; `None`: all.
    pub group: Option<Group>,
    /// Where particles are tagged.
    pub inlet: Region,
    /// Where tagged particles are timed.
    pub outlet: Region,
    /// The CSV file.
    pub path: PathBuf,
}

impl ResidenceConfig {
    /// Checks the regions; errors name `<at>.inlet` or `<at>.outlet`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        self.inlet.validate(&format!("{at}.inlet"))?;
        self.outlet.validate(&format!("{at}.outlet"))
    }
}

/// One exit: particle id, tagging time and exit time, s.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Exit {
    /// `ParticleId`.
    pub id: u64,
    /// Time it was tagged in the inlet, s.
    pub t_in: f64,
    /// Time it reached the outlet, s.
    pub t_out: f64,
}

/// The state of one recorder, on its own entity.
#[derive(Component, Clone, Debug)]
pub struct ResidenceRecorder {
    /// The configuration.
    pub config: ResidenceConfig,
    /// Tagged particles: id → tagging time, s.
    pub(crate) tagged: BTreeMap<u64, f64>,
    /// Exits not yet written.
    pub(crate) pending: Vec<Exit>,
    /// Exits so far.
    pub exits: u64,
    /// Sum of the residence times so far, s.
    pub(crate) total_time: f64,
    /// Whether the CSV's header is written.
    pub(crate) rows_written: bool,
    scalars: [usize; 2],
}

/// Adds one recorder: tagging and timing in `Measure`, the CSV rows in `Output`.
#[derive(Clone, Debug, PartialEq)]
pub struct ResidencePlugin(pub ResidenceConfig);

impl SimPlugin for ResidencePlugin {
    /// Across processes: every process applies every process's tags and exits
    /// ([`record_residence`]); rank 0 writes the CSV.
    fn across_ranks(&self) -> bool {
        true
    }

    fn label(&self) -> PluginLabel {
        PluginLabel::of::<Self>().with_id(&self.0.id)
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let c = &self.0;
        c.validate(&sim.at())?;
        let world = sim.world_mut();
        let mut scalars = world.resource_mut::<GlobalScalars>();
        let ids = [
            scalars.register(format!("{}.exits", c.id)),
            scalars.register(format!("{}.mean_residence_time", c.id)),
        ];
        let owner = world
            .spawn(ResidenceRecorder {
                config: c.clone(),
                tagged: BTreeMap::new(),
                pending: Vec::new(),
                exits: 0,
                total_time: 0.0,
                rows_written: false,
                scalars: ids,
            })
            .id();
        sim.save_state(
            format!("residence:{}", c.id),
            crate::saved::VERSION,
            crate::saved::ResidenceState { owner },
        )?;
        sim.add_systems_in(
            SimStep,
            StepSystems::Measure,
            (move || owner).pipe(record_residence),
        );
        add_output_system(sim, move |world: &mut World| write_exits(world, owner));
        Ok(())
    }
}

/// The tagging and timing of the recorder `owner`. In a decomposed run every process finds
/// the events of its own particles, and every process applies every process's events, so
/// the tagged set, the exits and their sums are the same everywhere, as on one process.
pub fn record_residence(
    In(owner): In<Entity>,
    clock: Res<SimClock>,
    particles: Query<(&ParticleId, &Position, Option<&Group>)>,
    mut recorders: Query<&mut ResidenceRecorder>,
    mut scalars: ResMut<GlobalScalars>,
    ranks: Option<Res<Ranks>>,
) {
    let Ok(mut r) = recorders.get_mut(owner) else {
        return;
    };
    let r = &mut *r;
    let (mut tags, mut exits) = events(r, &particles);
    if let Some(ranks) = ranks {
        (tags, exits) = gather_events(&ranks, &tags, &exits);
    }
    let t = clock.time();
    for id in tags {
        r.tagged.insert(id, t);
    }
    let start = r.pending.len();
    for id in exits {
        if let Some(t_in) = r.tagged.remove(&id) {
            r.pending.push(Exit { id, t_in, t_out: t });
        }
    }
    // Rows of one step in id order, whatever the order of the query.
    r.pending[start..].sort_by_key(|e| e.id);
    for e in &r.pending[start..] {
        r.exits += 1;
        r.total_time += e.t_out - e.t_in;
    }
    scalars.set(r.scalars[0], r.exits as f64);
    if r.exits > 0 {
        scalars.set(r.scalars[1], r.total_time / r.exits as f64);
    }
}

/// The ids of the particles of `particles` that `r` tags this step (untagged, in the inlet)
/// and that exit (tagged, in the outlet).
fn events(
    r: &ResidenceRecorder,
    particles: &Query<(&ParticleId, &Position, Option<&Group>)>,
) -> (Vec<u64>, Vec<u64>) {
    let (mut tags, mut exits) = (Vec::new(), Vec::new());
    for (id, x, g) in particles {
        if r.config
            .group
            .is_some_and(|want| g.copied().unwrap_or_default() != want)
        {
            continue;
        }
        match r.tagged.contains_key(&id.0) {
            true if r.config.outlet.contains(x.0) => exits.push(id.0),
            false if r.config.inlet.contains(x.0) => tags.push(id.0),
            _ => {}
        }
    }
    (tags, exits)
}

/// Every process's tags and exits (a collective): `[tag count, tags.., exits..]` from each.
fn gather_events(ranks: &Ranks, tags: &[u64], exits: &[u64]) -> (Vec<u64>, Vec<u64>) {
    let mut mine = Vec::with_capacity(1 + tags.len() + exits.len());
    mine.push(tags.len() as u64);
    mine.extend_from_slice(tags);
    mine.extend_from_slice(exits);
    let (mut all_tags, mut all_exits) = (Vec::new(), Vec::new());
    for w in ranks.gather_words(&mine) {
        let n = 1 + w[0] as usize;
        all_tags.extend_from_slice(&w[1..n]);
        all_exits.extend_from_slice(&w[n..]);
    }
    (all_tags, all_exits)
}

/// Appends the pending exits of `owner` (and, the first time, the header) with one write.
fn write_exits(world: &mut World, owner: Entity) {
    if world.resource::<SimStatus>().error.is_some() {
        return;
    }
    let root = grist_core::ranks::writes_once(world);
    let Some(mut r) = world.get_mut::<ResidenceRecorder>(owner) else {
        return;
    };
    if r.rows_written && r.pending.is_empty() {
        return;
    }
    if !root {
        // Rank 0 writes every process's exits.
        r.pending.clear();
        r.rows_written = true;
        return;
    }
    let mut text = String::new();
    if !r.rows_written {
        text.push_str("id,t_in,t_out,residence_time\n");
    }
    for e in &r.pending {
        text.push_str(&format!(
            "{},{:e},{:e},{:e}\n",
            e.id,
            e.t_in,
            e.t_out,
            e.t_out - e.t_in
        ));
    }
    let path = r.config.path.clone();
    match append_whole(&path, !r.rows_written, text.as_bytes()) {
        Ok(()) => {
            r.pending.clear();
            r.rows_written = true;
            world.resource_mut::<OutputFiles>().record(&path);
        }
        Err(e) => world.resource_mut::<SimStatus>().fail(e),
    }
}
