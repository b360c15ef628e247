//! The `DumpParticles` output system and the bookkeeping shared by every output system.

use std::path::{Path, PathBuf};

use bevy_ecs::{prelude::*, schedule::ScheduleLabel};
use grist_core::{
    SimClock, SimError, SimPlugin, SimStatus, SimStep, Simulation, StepSystems, ranks::Ranks,
};

use crate::{pvd::Collections, vtu::ParticleSnapshot};

/// Runs the output systems once on the initial state (step 0), after the simulation is built
/// and before the first step; `grist check` never runs it, so it writes nothing.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct InitialOutput;

/// Every file the output systems have written, relative to the output folder (for
/// `summary.json`).
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct OutputFiles {
    /// The output folder.
    pub root: PathBuf,
    /// Paths relative to `root`, in first-write order, without repetitions.
    pub files: Vec<PathBuf>,
}

impl OutputFiles {
    /// Records that `path` (absolute or relative to the root) was written.
    pub fn record(&mut self, path: &std::path::Path) {
        let rel = path.strip_prefix(&self.root).unwrap_or(path).to_path_buf();
        if !self.files.contains(&rel) {
            self.files.push(rel);
        }
    }
}

/// Adds `systems` to the [`StepSystems::Output`] phase of both [`SimStep`] and
/// [`InitialOutput`] (creating the latter on first use, with the single-threaded executor).
pub fn add_output_system<M>(
    sim: &mut Simulation,
    system: impl IntoScheduleConfigs<bevy_ecs::system::ScheduleSystem, M> + Clone,
) {
    let world = sim.world_mut();
    world.init_resource::<OutputFiles>();
    world
        .get_resource_or_init::<grist_core::StateRegistry>()
        .register_once("outputs", crate::saved::VERSION, crate::saved::OutputsState);
    if !world
        .resource::<Schedules>()
        .contains(InitialOutput.intern())
    {
        let mut s = Schedule::new(InitialOutput);
        s.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
        world.add_schedule(s);
    }
    sim.add_systems_in(SimStep, StepSystems::Output, system.clone())
        .add_systems_in(InitialOutput, StepSystems::Output, system);
}

/// Writes one dataset with `write`, adds it to collection number `collection` of
/// [`Collections`] at the current time and records both files in [`OutputFiles`]; a failure
/// stops the run with the error naming the path.
pub fn write_indexed(
    world: &mut World,
    collection: usize,
    file: &Path,
    write: impl FnOnce(&mut World) -> Result<(), SimError>,
) {
    let time = world.resource::<SimClock>().time();
    let result = write(world).and_then(|()| {
        let mut all = world.resource_mut::<Collections>();
        let pvd = &mut all.0[collection];
        pvd.push(time, file).map(|()| pvd.path.clone())
    });
    match result {
        Ok(pvd) => {
            let mut files = world.resource_mut::<OutputFiles>();
            files.record(file);
            files.record(&pvd);
        }
        Err(e) => world.resource_mut::<SimStatus>().fail(e),
    }
}

/// Registers a collection written to `path` and returns its index.
pub fn add_collection(sim: &mut Simulation, path: PathBuf) -> usize {
    sim.world_mut()
        .get_resource_or_init::<Collections>()
        .add(path)
}

/// Writes every particle to `<dir>/<name>/<name>_<step>.vtu` every `every` steps (and at step
/// 0), indexed by the collection `<dir>/<name>.pvd`.
#[derive(Clone, Debug, PartialEq)]
pub struct DumpParticlesPlugin {
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The output folder the files go below.
    pub dir: PathBuf,
    /// Base name of the files and of the collection. Default `particles`.
    pub name: String,
}

impl DumpParticlesPlugin {
    /// Checks the interval and the name; errors name `<at>.every` or `<at>.path`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config(format!("{at}.every"), "must be >= 1 step"));
        }
        check_folder_name(at, &self.name)
    }
}

/// Checks that `name` is a plain file or folder name inside the output folder; the error
/// names `<at>.path`.
pub fn check_folder_name(at: &str, name: &str) -> Result<(), SimError> {
    if name.is_empty() || name.contains(['/', '\\']) || name == ".." {
        return Err(SimError::config(
            format!("{at}.path"),
            format!("must be a plain name inside the output folder, got `{name}`"),
        ));
    }
    Ok(())
}

/// A decomposed run's dump: each process writes its particles as the piece
/// `<base>_<rank>.vtu` in `folder`; once every piece is written (a collective), rank 0 writes
/// `<base>.pvtu` over them and adds it to the collection. Every process takes part whatever its
/// status, so that the collective is met.
fn dump_pieces(
    world: &mut World,
    ranks: &Ranks,
    collection: usize,
    folder: &Path,
    base: &str,
    title: &str,
) {
    let piece = |r: usize| format!("{base}_{r}.vtu");
    let mine = folder.join(piece(ranks.rank()));
    let mut ok = world.resource::<SimStatus>().error.is_none();
    if ok && let Err(e) = ParticleSnapshot::gather(world).write_vtu(&mine, title) {
        world.resource_mut::<SimStatus>().fail(e);
        ok = false;
    }
    if ranks.any(!ok) || !ranks.is_root() {
        return;
    }
    let pieces: Vec<String> = (0..ranks.size()).map(piece).collect();
    let file = folder.join(format!("{base}.pvtu"));
    write_indexed(world, collection, &file, |_| {
        crate::pvtu::write_pvtu(&file, &pieces)
    });
    let mut files = world.resource_mut::<OutputFiles>();
    for p in &pieces {
        files.record(&folder.join(p));
    }
}

impl SimPlugin for DumpParticlesPlugin {
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        self.validate("dump_particles")?;
        let every = self.every;
        let folder = self.dir.join(&self.name);
        let name = self.name.clone();
        let collection = add_collection(sim, self.dir.join(format!("{}.pvd", self.name)));
        let dump = move |world: &mut World| {
            let clock = *world.resource::<SimClock>();
            let ranks = world.get_resource::<Ranks>().cloned();
            let failed = world.resource::<SimStatus>().error.is_some();
            if !clock.step.is_multiple_of(every) || (failed && ranks.is_none()) {
                return;
            }
            let title = format!(
                "grist particles step {} time {:e} s",
                clock.step,
                clock.time()
            );
            let base = format!("{name}_{}", clock.step);
            match ranks {
                Some(ranks) => dump_pieces(world, &ranks, collection, &folder, &base, &title),
                None => {
                    let file = folder.join(format!("{base}.vtu"));
                    write_indexed(world, collection, &file, |world| {
                        ParticleSnapshot::gather(world).write_vtu(&file, &title)
                    });
                }
            }
        };
        add_output_system(sim, dump);
        Ok(())
    }
}
