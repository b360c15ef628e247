//! Restart files: the whole state of a run (SPEC section 6) and the scenario it came from,
//! so that `grist resume` continues exactly as the run that never stopped.
//!
//! What is saved, by owner: every particle with every component, in the order of the
//! particle table; the contact working set whole (slot order, neighbour list with the
//! positions of its build, tangential histories, build count), so that the resumed run
//! rebuilds on the same steps and sums its forces in the same order; the walls; the pour
//! progress and the next particle id; the clock; the global scalars and warnings; each
//! averaging system's current values, time averages and steady-state test; each forcing
//! system's field, density correction and comparison; each mixing and residence recorder;
//! the rows of `thermo.csv` and of the residence CSVs, the `.pvd` collections' entries and
//! the list of files written; the scenario's text and the position in its stages.
//!
//! The file is a versioned, checksummed envelope (magic `GRISTRS\0`) around a RON payload,
//! which holds every `f64` exactly (NaN included); it is written atomically.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

use bevy_ecs::{entity::Entity, world::World};
use glam::DVec3;
use grist_core::{
    Force, GlobalScalars, Group, Mass, Omega, ParticleId, Position, Radius, SimClock, SimError,
    SimStatus, Torque, Velocity,
};
use grist_dem::{
    ContactState, MaterialId, Walls,
    contact::ContactSlot,
    insert::{Insertions, NextParticleId},
};
use grist_euler::{Convergence, EulerField, MixingIndex, Steady, Temporal, diffusivity::Tracks};
use grist_io::{
    Collections, OutputFiles, ResidenceRecorder, ThermoTable,
    residence::Exit,
    state::{open_envelope, seal_envelope},
};
use grist_steady::{
    Fluctuation, SteadyTarget, TargetField, compare::Comparison, density::DensityField,
};
use serde::{Deserialize, Serialize};

/// The magic number of restart files.
pub const MAGIC: [u8; 8] = *b"GRISTRS\0";

/// The layout version this build writes and reads.
pub const VERSION: u32 = 1;

/// One particle, every component.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleRecord {
    /// `ParticleId`.
    pub id: u64,
    /// Position, velocity, angular velocity, force, torque.
    pub x: DVec3,
    /// m/s.
    pub v: DVec3,
    /// rad/s.
    pub w: DVec3,
    /// N.
    pub f: DVec3,
    /// N·m.
    pub t: DVec3,
    /// m.
    pub r: f64,
    /// kg.
    pub m: f64,
    /// Material index.
    pub material: u16,
    /// Group tag.
    pub group: u16,
    /// Contact slot.
    pub slot: u32,
    /// The correlated random walk's normalised fluctuation, if the particle has one.
    #[serde(default)]
    pub fluctuation: Option<DVec3>,
}

/// An averaging system's dynamic state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldRecord {
    /// The system's id.
    pub id: String,
    /// Last evaluation's values, masses, counts.
    pub current: Vec<f64>,
    /// kg.
    pub current_mass: Vec<f64>,
    /// Deposit-weighted counts.
    pub current_count: Vec<f64>,
    /// Time averages.
    pub temporal: Option<Temporal>,
    /// Steady-state test.
    pub steady: Option<Steady>,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Step of the last evaluation.
    pub last_step: Option<u64>,
    /// `Diffusivity`: the open particle windows.
    #[serde(default)]
    pub tracks: Option<Tracks>,
    /// `Diffusivity`: the last evaluation's window masses, kg.
    #[serde(default)]
    pub current_window_mass: Vec<f64>,
}

/// A forcing system's dynamic state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetRecord {
    /// The system's id.
    pub id: String,
    /// The field in use.
    pub field: Option<TargetField>,
    /// The density correction's live field.
    pub density: DensityField,
    /// The live source's evaluation count at the last refresh.
    pub seen: Option<u64>,
    /// The comparison with `state_0`.
    pub convergence: Option<Convergence>,
}

/// A residence recorder's state and the CSV it has written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidenceRecord {
    /// The system's id.
    pub id: String,
    /// Tagged particles and their tagging times, s.
    pub tagged: BTreeMap<u64, f64>,
    /// Exits not yet written.
    pub pending: Vec<Exit>,
    /// Exits so far and their summed residence time, s.
    pub exits: u64,
    /// s.
    pub total_time: f64,
    /// Whether the header is written.
    pub rows_written: bool,
    /// The CSV's content so far.
    pub text: String,
}

/// The state of the world.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WorldState {
    /// Completed steps.
    pub step: u64,
    /// Particles in table order.
    pub particles: Vec<ParticleRecord>,
    /// The contact working set.
    pub contacts: Option<ContactState>,
    /// The walls, as moved so far.
    pub walls: Option<Walls>,
    /// Pour progress per insertion command.
    pub poured: Vec<u64>,
    /// The next unused particle id.
    pub next_id: u64,
    /// Global scalars.
    pub scalars: Vec<(String, f64)>,
    /// Warnings so far.
    pub warnings: Vec<String>,
    /// Averaging systems.
    pub fields: Vec<FieldRecord>,
    /// Forcing systems.
    pub targets: Vec<TargetRecord>,
    /// Mixing systems: id, counts, index.
    pub mixing: Vec<(String, Vec<[u32; 2]>, f64)>,
    /// Residence recorders.
    pub residence: Vec<ResidenceRecord>,
    /// `thermo.csv`: rows written and content.
    pub thermo: Option<(u64, String)>,
    /// Entries of every `.pvd` collection, by index.
    pub collections: Vec<Vec<(f64, String)>>,
    /// Files written, relative to the output folder.
    pub files: Vec<PathBuf>,
}

/// A restart file's content.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Restart {
    /// The scenario file the run was started from.
    pub scenario_file: PathBuf,
    /// Its text.
    pub scenario_text: String,
    /// The output folder the run wrote into.
    pub out_dir: PathBuf,
    /// The stage to continue.
    pub stage: usize,
    /// Steps of it already done.
    pub done: u64,
    /// The state.
    pub world: WorldState,
}

fn text_of(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// Captures the state of `world`.
pub fn capture(world: &mut World) -> WorldState {
    let mut q = world.query::<(
        &ParticleId,
        &Position,
        &Velocity,
        &Omega,
        &Force,
        &Torque,
        &Radius,
        &Mass,
        &MaterialId,
        &Group,
        &ContactSlot,
        Option<&Fluctuation>,
    )>();
    let particles = q
        .iter(world)
        .map(
            |(id, x, v, w, f, t, r, m, mat, g, slot, eta)| ParticleRecord {
                id: id.0,
                x: x.0,
                v: v.0,
                w: w.0,
                f: f.0,
                t: t.0,
                r: r.0,
                m: m.0,
                material: mat.0,
                group: g.0,
                slot: slot.0,
                fluctuation: eta.map(|e| e.0),
            },
        )
        .collect();
    let fields = world
        .query::<&EulerField>()
        .iter(world)
        .map(|f| FieldRecord {
            id: f.config.id.clone(),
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
        .collect();
    let targets = world
        .query::<(&SteadyTarget, Option<&Comparison>)>()
        .iter(world)
        .map(|(t, c)| TargetRecord {
            id: t.config.id.clone(),
            field: t.field.clone(),
            density: t.density.clone(),
            seen: t.seen,
            convergence: c.map(|c| c.convergence.clone()),
        })
        .collect();
    let mixing = world
        .query::<&MixingIndex>()
        .iter(world)
        .map(|m| (m.config.id.clone(), m.counts.clone(), m.lacey))
        .collect();
    let residence = world
        .query::<&ResidenceRecorder>()
        .iter(world)
        .map(|r| ResidenceRecord {
            id: r.config.id.clone(),
            tagged: r.tagged.clone(),
            pending: r.pending.clone(),
            exits: r.exits,
            total_time: r.total_time,
            rows_written: r.rows_written,
            text: text_of(&r.config.path),
        })
        .collect();
    WorldState {
        step: world.resource::<SimClock>().step,
        particles,
        contacts: world.get_resource::<ContactState>().cloned(),
        walls: world.get_resource::<Walls>().cloned(),
        poured: world
            .get_resource::<Insertions>()
            .map(|i| i.poured.clone())
            .unwrap_or_default(),
        next_id: world.get_resource::<NextParticleId>().map_or(0, |n| n.0),
        scalars: world
            .resource::<GlobalScalars>()
            .iter()
            .map(|(n, v)| (n.to_owned(), v))
            .collect(),
        warnings: world.resource::<SimStatus>().warnings.clone(),
        fields,
        targets,
        mixing,
        residence,
        thermo: world
            .get_resource::<ThermoTable>()
            .map(|t| (t.rows, text_of(&t.path))),
        collections: world
            .get_resource::<Collections>()
            .map(|c| c.0.iter().map(|c| c.entries.clone()).collect())
            .unwrap_or_default(),
        files: world
            .get_resource::<OutputFiles>()
            .map(|f| f.files.clone())
            .unwrap_or_default(),
    }
}

/// Sets `world` (built from the same scenario) to the saved state `s`, writing the CSVs it had
/// written so far into the world's output folder.
pub fn apply(world: &mut World, s: &WorldState) -> Result<(), SimError> {
    check(world, s).map_err(|m| SimError::config("restart", m))?;
    world.resource_mut::<SimClock>().step = s.step;
    let old: Vec<Entity> = world
        .query_filtered::<Entity, bevy_ecs::query::With<ParticleId>>()
        .iter(world)
        .collect();
    for e in old {
        world.despawn(e);
    }
    let mut by_slot: Vec<(u32, Entity)> = Vec::with_capacity(s.particles.len());
    for p in &s.particles {
        let e = world
            .spawn((
                ParticleId(p.id),
                Position(p.x),
                Velocity(p.v),
                Omega(p.w),
                Force(p.f),
                Torque(p.t),
                Radius(p.r),
                Mass(p.m),
                MaterialId(p.material),
                Group(p.group),
                ContactSlot(p.slot),
            ))
            .id();
        if let Some(eta) = p.fluctuation {
            world.entity_mut(e).insert(Fluctuation(eta));
        }
        by_slot.push((p.slot, e));
    }
    if let Some(c) = &s.contacts {
        let mut c = c.clone();
        let mut entities = vec![Entity::PLACEHOLDER; c.len()];
        for (slot, e) in by_slot {
            if let Some(x) = entities.get_mut(slot as usize) {
                *x = e;
            }
        }
        c.set_entities(entities);
        world.insert_resource(c);
    }
    if let Some(w) = &s.walls {
        world.insert_resource(w.clone());
    }
    if let Some(mut i) = world.get_resource_mut::<Insertions>() {
        i.poured = s.poured.clone();
    }
    world.insert_resource(NextParticleId(s.next_id));
    {
        let mut g = world.resource_mut::<GlobalScalars>();
        for (name, v) in &s.scalars {
            let k = g.register(name.clone());
            g.set(k, *v);
        }
    }
    world.resource_mut::<SimStatus>().warnings = s.warnings.clone();
    let mut q = world.query::<&mut EulerField>();
    for mut f in q.iter_mut(world) {
        if let Some(r) = s.fields.iter().find(|r| r.id == f.config.id) {
            f.current = r.current.clone();
            f.current_mass = r.current_mass.clone();
            f.current_count = r.current_count.clone();
            f.temporal = r.temporal.clone();
            f.steady = r.steady.clone();
            f.evaluations = r.evaluations;
            f.last_step = r.last_step;
            if r.tracks.is_some() {
                f.tracks = r.tracks.clone();
                f.current_window_mass = r.current_window_mass.clone();
            }
        }
    }
    grist_euler::cells::refresh_cells(world);
    let mut q = world.query::<(&mut SteadyTarget, Option<&mut Comparison>)>();
    for (mut t, c) in q.iter_mut(world) {
        if let Some(r) = s.targets.iter().find(|r| r.id == t.config.id) {
            t.field = r.field.clone();
            t.walk = None;
            t.around = None;
            t.density = r.density.clone();
            t.seen = r.seen;
            if let (Some(mut c), Some(conv)) = (c, &r.convergence) {
                c.convergence = conv.clone();
            }
        }
    }
    let mut q = world.query::<&mut MixingIndex>();
    for mut m in q.iter_mut(world) {
        if let Some((_, counts, lacey)) = s.mixing.iter().find(|r| r.0 == m.config.id) {
            m.counts = counts.clone();
            m.lacey = *lacey;
        }
    }
    let mut q = world.query::<&mut ResidenceRecorder>();
    let mut texts = Vec::new();
    for mut r in q.iter_mut(world) {
        if let Some(saved) = s.residence.iter().find(|x| x.id == r.config.id) {
            r.tagged = saved.tagged.clone();
            r.pending = saved.pending.clone();
            r.exits = saved.exits;
            r.total_time = saved.total_time;
            r.rows_written = saved.rows_written;
            texts.push((r.config.path.clone(), saved.text.clone()));
        }
    }
    if let (Some((rows, text)), Some(mut t)) = (&s.thermo, world.get_resource_mut::<ThermoTable>())
    {
        t.rows = *rows;
        t.last_step = grist_io::thermo::last_row_step(text);
        texts.push((t.path.clone(), text.clone()));
    }
    for (path, text) in texts {
        grist_io::write_atomic(&path, text.as_bytes())?;
    }
    if let Some(mut c) = world.get_resource_mut::<Collections>() {
        for (c, entries) in c.0.iter_mut().zip(&s.collections) {
            c.entries = entries.clone();
        }
    }
    if let Some(mut f) = world.get_resource_mut::<OutputFiles>() {
        f.files = s.files.clone();
    }
    Ok(())
}

/// Whether the saved state `s` fits `world` (built from its scenario): slots and lists in
/// range, arrays of the sizes the systems use. A restart file that passes its checksum but
/// does not fit is refused here, before anything is changed.
pub fn check(world: &mut World, s: &WorldState) -> Result<(), String> {
    if let Some(c) = &s.contacts {
        c.check_consistency()?;
        let n = c.len();
        if s.particles.len() != n && s.particles.iter().all(|p| p.slot != ContactSlot::NEW.0) {
            return Err(format!(
                "{} particles for {n} contact slots",
                s.particles.len()
            ));
        }
        if s.particles
            .iter()
            .any(|p| p.slot != ContactSlot::NEW.0 && p.slot as usize >= n)
        {
            return Err("a particle slot beyond the contact slots".into());
        }
        let nw = world.get_resource::<Walls>().map_or(0, |w| w.0.len());
        if s.walls.as_ref().map_or(nw, |w| w.0.len()) != nw {
            return Err("another number of walls than the scenario's".into());
        }
    }
    let materials = world
        .get_resource::<grist_dem::Materials>()
        .map_or(0, |m| m.len());
    if s.particles.iter().any(|p| p.material as usize >= materials) {
        return Err("a particle of a material the scenario does not define".into());
    }
    let mut q = world.query::<&EulerField>();
    for f in q.iter(world) {
        let Some(r) = s.fields.iter().find(|r| r.id == f.config.id) else {
            continue;
        };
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
        if r.current.len() != cells * width
            || r.current_mass.len() != cells
            || r.current_count.len() != cells
            || (r.tracks.is_some() && r.current_window_mass.len() != cells)
            || !temporal_ok
            || !steady_ok
        {
            return Err(format!("averages of `{}` that do not fit its grid", r.id));
        }
    }
    let mut q = world.query::<&MixingIndex>();
    for m in q.iter(world) {
        if let Some((id, counts, _)) = s.mixing.iter().find(|r| r.0 == m.config.id)
            && counts.len() != m.grid.len()
        {
            return Err(format!("mixing counts of `{id}` that do not fit its grid"));
        }
    }
    let grids: Vec<(String, grist_euler::EulerGrid)> = world
        .query::<&EulerField>()
        .iter(world)
        .map(|f| (f.config.id.clone(), f.grid))
        .collect();
    let mut q = world.query::<&SteadyTarget>();
    for t in q.iter(world) {
        if let Some(r) = s.targets.iter().find(|r| r.id == t.config.id)
            && let Some(f) = &r.field
        {
            let expected = match (&t.field, &t.config.state_0) {
                (Some(built), _) => Some(built.grid),
                (None, grist_steady::StateSource::System(id)) => {
                    grids.iter().find(|g| g.0 == *id).map(|g| g.1)
                }
                (None, grist_steady::StateSource::Field(b)) => Some(b.grid),
            };
            let n = f.grid.len();
            let fits = expected == Some(f.grid)
                && [f.filled.len(), f.vf.len(), f.vel.len(), f.vel_var.len()]
                    .iter()
                    .all(|&l| l == n)
                && f.reference.as_ref().is_none_or(|rf| {
                    let w = rf.layout.width;
                    rf.temporal.width == w
                        && rf.temporal.mass.len() == n
                        && rf.temporal.acc.len() == n * w
                        && rf.temporal.acc_sq.len() == n * w
                        && rf.temporal.favre.len() == w
                });
            if !fits {
                return Err(format!(
                    "a forcing field of `{}` that does not fit its grid",
                    r.id
                ));
            }
        }
    }
    Ok(())
}

/// The bytes of a restart file.
pub fn to_bytes(r: &Restart) -> Result<Vec<u8>, SimError> {
    let text = ron::to_string(r).map_err(|e| SimError::Output {
        path: "restart".into(),
        message: format!("cannot encode the state: {e}"),
    })?;
    Ok(seal_envelope(&MAGIC, VERSION, text.as_bytes()))
}

/// Reads a restart file's bytes; the error says what is wrong with them.
pub fn from_bytes(bytes: &[u8]) -> Result<Restart, String> {
    let payload = open_envelope(bytes, &MAGIC, VERSION, "restart")?;
    let text = std::str::from_utf8(payload).map_err(|_| "corrupt (payload is not text)")?;
    ron::from_str(text).map_err(|e| format!("corrupt ({e})"))
}

/// Reads the restart file `path`.
pub fn read(path: &Path) -> Result<Restart, String> {
    // The RON text is parsed into a state several times its size.
    let bytes = grist_io::read::read_bounded(path, grist_io::read::limit_for(8, u64::MAX))?;
    from_bytes(&bytes).map_err(|e| format!("restart file `{}` is {e}", path.display()))
}

/// The `Restart(every, path)` system: a restart file every `every` steps, replacing the
/// previous one only once the new one is complete (it is written to a temporary name and
/// renamed). The runner writes it after the step, where it knows the position in the stages.
#[derive(bevy_ecs::resource::Resource, Clone, Debug, PartialEq)]
pub struct PeriodicRestart {
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The file.
    pub path: PathBuf,
}

impl grist_core::SimPlugin for PeriodicRestart {
    fn build(&self, sim: &mut grist_core::Simulation) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config("restart.every", "must be >= 1 step"));
        }
        sim.world_mut().insert_resource(self.clone());
        Ok(())
    }
}
