//! Restart files: the whole state of a run (SPEC section 6) and the scenario it came from,
//! so that `grist resume` continues exactly as the run that never stopped.
//!
//! The file is an envelope around what the plugins save. The envelope holds the scenario's
//! text and the position in its stages, the clock, every particle's core components in the
//! order of the particle table, the global scalars and the warnings; then one versioned
//! section per key of the [`StateRegistry`](grist_core::StateRegistry), in the order the
//! plugins registered them (the DEM core's, each system's by its id, the outputs'). Each
//! plugin saves, checks and restores its own section ([`grist_core::SaveState`]); this
//! module names no other crate's types.
//!
//! The file is a versioned, checksummed envelope (magic `GRISTRS\0`) around a RON payload,
//! which holds every `f64` exactly (NaN included); it is written atomically.

use std::path::{Path, PathBuf};

use bevy_ecs::{entity::Entity, world::World};
use glam::DVec3;
use grist_core::{
    Force, GlobalScalars, Group, Mass, Omega, ParticleId, Position, Radius, Section, SimClock,
    SimError, SimStatus, Torque, Velocity,
    saved::{Restored, StateError, apply_sections, check_sections, save_sections},
};
use grist_io::{
    problem::{FileProblem, ReadError},
    state::{open_envelope, seal_envelope},
};
use serde::{Deserialize, Serialize};

/// The magic number of restart files.
pub const MAGIC: [u8; 8] = *b"GRISTRS\0";

/// The layout version this build writes and reads (2: the plugins' state in sections).
pub const VERSION: u32 = 2;

/// One particle's core components.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleRecord {
    /// `ParticleId`.
    pub id: u64,
    /// Position, m.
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
    /// Group tag.
    pub group: u16,
}

/// The state of the world.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WorldState {
    /// Completed steps.
    pub step: u64,
    /// Particles in id order.
    pub particles: Vec<ParticleRecord>,
    /// Global scalars.
    pub scalars: Vec<(String, f64)>,
    /// Warnings so far.
    pub warnings: Vec<String>,
    /// What each plugin saved, in registration order.
    pub sections: Vec<Section>,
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

/// Captures the state of `world`.
pub fn capture(world: &mut World) -> Result<WorldState, SimError> {
    let mut q = world.query::<(
        &ParticleId,
        &Position,
        &Velocity,
        &Omega,
        &Force,
        &Torque,
        &Radius,
        &Mass,
        &Group,
    )>();
    let particles = q
        .iter(world)
        .map(|(id, x, v, w, f, t, r, m, g)| ParticleRecord {
            id: id.0,
            x: x.0,
            v: v.0,
            w: w.0,
            f: f.0,
            t: t.0,
            r: r.0,
            m: m.0,
            group: g.0,
        })
        .collect();
    let particles = match world.get_resource::<grist_core::ranks::Ranks>() {
        Some(ranks) => gather_records(ranks, particles),
        None => by_id(particles),
    };
    Ok(WorldState {
        step: world.resource::<SimClock>().step,
        particles,
        scalars: world
            .resource::<GlobalScalars>()
            .iter()
            .map(|(n, v)| (n.to_owned(), v))
            .collect(),
        warnings: world.resource::<SimStatus>().warnings.clone(),
        sections: save_sections(world)?,
    })
}

/// `records` in id order: a file does not depend on the order the entities are stored in,
/// which the contact plugin's sorting changes ([`grist_dem::contact::sort`]).
fn by_id(mut records: Vec<ParticleRecord>) -> Vec<ParticleRecord> {
    records.sort_unstable_by_key(|p| p.id);
    records
}

/// Every process's particle records, in id order (a collective of a decomposed run).
fn gather_records(
    ranks: &grist_core::ranks::Ranks,
    mine: Vec<ParticleRecord>,
) -> Vec<ParticleRecord> {
    let words: Vec<u64> = (mine.iter())
        .flat_map(|p| {
            let vs = [p.x, p.v, p.w, p.f, p.t].map(|v| v.to_array().map(f64::to_bits));
            (std::iter::once(p.id).chain(vs.into_iter().flatten())).chain([
                p.r.to_bits(),
                p.m.to_bits(),
                u64::from(p.group),
            ])
        })
        .collect();
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    let v = |w: &[u64]| {
        DVec3::new(
            f64::from_bits(w[0]),
            f64::from_bits(w[1]),
            f64::from_bits(w[2]),
        )
    };
    let all: Vec<ParticleRecord> = (ranks.all_gather(&bytes).iter())
        .flat_map(|b| {
            (grist_core::ranks::words_of(b).chunks_exact(19))
                .map(|w| ParticleRecord {
                    id: w[0],
                    x: v(&w[1..4]),
                    v: v(&w[4..7]),
                    w: v(&w[7..10]),
                    f: v(&w[10..13]),
                    t: v(&w[13..16]),
                    r: f64::from_bits(w[16]),
                    m: f64::from_bits(w[17]),
                    group: w[18] as u16,
                })
                .collect::<Vec<_>>()
        })
        .collect();
    by_id(all)
}

/// Whether the saved state `s` fits `world` (built from its scenario): every plugin's
/// section is there, of its version, and fits what the plugin built. A restart file that
/// passes its checksum but does not fit is refused here, before anything is changed; the
/// decoded sections are what [`apply`] applies.
pub fn check(world: &mut World, s: &WorldState) -> Result<Restored, StateError> {
    let mut seen = std::collections::HashSet::with_capacity(s.particles.len());
    if let Some(p) = s.particles.iter().find(|p| !seen.insert(p.id)) {
        return Err(StateError::DuplicateParticle(p.id));
    }
    check_sections(world, &s.sections)
}

/// Sets `world` (built from the same scenario) to the saved state `s`, whose sections
/// [`check`] decoded into `restored`; the plugins rewrite the CSVs they had written into the
/// world's output folder.
pub fn apply(world: &mut World, s: &WorldState, restored: Restored) -> Result<(), SimError> {
    world.resource_mut::<SimClock>().step = s.step;
    let old: Vec<Entity> = world
        .query_filtered::<Entity, bevy_ecs::query::With<ParticleId>>()
        .iter(world)
        .collect();
    for e in old {
        world.despawn(e);
    }
    // One at a time, in table order: the plugins add their components in the same order.
    for p in &s.particles {
        world.spawn((
            ParticleId(p.id),
            Position(p.x),
            Velocity(p.v),
            Omega(p.w),
            Force(p.f),
            Torque(p.t),
            Radius(p.r),
            Mass(p.m),
            Group(p.group),
        ));
    }
    {
        let mut g = world.resource_mut::<GlobalScalars>();
        for (name, v) in &s.scalars {
            let k = g.register(name.clone());
            g.set(k, *v);
        }
    }
    world.resource_mut::<SimStatus>().warnings = s.warnings.clone();
    apply_sections(world, restored)
}

/// [`check`] then [`apply`]: sets `world` to `s`, or refuses (changing nothing) a state that
/// does not fit it.
pub fn restore(world: &mut World, s: &WorldState) -> Result<(), SimError> {
    let restored = check(world, s).map_err(|e| SimError::config("restart", e.to_string()))?;
    apply(world, s, restored)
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
pub fn from_bytes(bytes: &[u8]) -> Result<Restart, FileProblem> {
    let payload = open_envelope(bytes, &MAGIC, VERSION, "restart")?;
    let text =
        std::str::from_utf8(payload).map_err(|_| FileProblem::corrupt("payload is not text"))?;
    ron::from_str(text).map_err(|e| FileProblem::corrupt(e.to_string()))
}

/// A restart file that cannot be read, or whose bytes are wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ReadRestartError {
    /// The file cannot be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Its bytes are not a good restart file.
    #[error("restart file `{path}` is {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        problem: FileProblem,
    },
}

/// Reads the restart file `path`.
pub fn read(path: &Path) -> Result<Restart, ReadRestartError> {
    // The RON text is parsed into a state several times its size.
    let bytes = grist_io::read::read_bounded(path, grist_io::read::limit_for(8, u64::MAX))?;
    from_bytes(&bytes).map_err(|problem| ReadRestartError::Invalid {
        path: path.display().to_string(),
        problem,
    })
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
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut grist_core::Simulation) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config("restart.every", "must be >= 1 step"));
        }
        sim.world_mut().insert_resource(self.clone());
        Ok(())
    }
}
