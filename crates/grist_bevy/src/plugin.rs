//! [`GristPlugin`]: builds a simulation on the App's world and steps it from a host schedule.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use bevy_app::{App, FixedUpdate, Plugin};
use bevy_ecs::{
    intern::Interned,
    resource::Resource,
    schedule::{IntoScheduleConfigs, ScheduleLabel},
    world::World,
};
use grist_core::{SimError, SimulationBuilder};
use grist_scenario::ScenarioError;

/// How many steps the driver takes per run of its host schedule, and whether it is paused.
/// Change it at run time to pause or speed up the simulation.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct GristDriver {
    /// Timesteps per run of the host schedule.
    pub steps_per_tick: u32,
    /// While true the driver takes no step.
    pub paused: bool,
}

/// Where the simulation comes from.
#[derive(Clone)]
enum Source {
    /// A builder made in code, by a function (a plugin is built once per App).
    Code(Arc<dyn Fn() -> SimulationBuilder + Send + Sync>),
    /// A scenario file, checked when the plugin was made.
    Scenario {
        file: PathBuf,
        text: String,
        out_dir: Option<PathBuf>,
    },
}

/// Builds a Grist simulation on the App's world: the same plugins, in the same order, as
/// `grist run` would build for the scenario (or as the builder holds), and a driver system
/// that steps it from a host schedule.
///
/// A scenario's stages (`Run`, `RunUntil`, `SaveState`, ...) are not run: the App drives
/// time. Its output systems write into the scenario's output folder (default
/// `out/<name>`), created when the plugin is built, with the step-0 output `grist run`
/// writes.
#[derive(Clone)]
pub struct GristPlugin {
    source: Source,
    threads: usize,
    steps_per_tick: u32,
    schedule: Option<Interned<dyn ScheduleLabel>>,
}

impl GristPlugin {
    /// A plugin for the simulation `builder` returns (called once, when the App builds the
    /// plugin).
    pub fn new(builder: impl Fn() -> SimulationBuilder + Send + Sync + 'static) -> Self {
        Self {
            source: Source::Code(Arc::new(builder)),
            threads: 1,
            steps_per_tick: 1,
            schedule: Some(FixedUpdate.intern()),
        }
    }

    /// A plugin for the scenario `file`, read and checked now: a bad scenario is this
    /// error, with the file, line and column, never a panic later.
    pub fn scenario(file: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let file = file.as_ref();
        let loaded = grist_scenario::load(file, None)?;
        let text = std::fs::read_to_string(&loaded.file)
            .map_err(|e| ScenarioError::single(file, None, format!("cannot read: {e}")))?;
        Ok(Self {
            source: Source::Scenario {
                file: file.to_path_buf(),
                text,
                out_dir: None,
            },
            threads: 1,
            steps_per_tick: 1,
            schedule: Some(FixedUpdate.intern()),
        })
    }

    /// The output folder of a scenario's output systems (default `out/<name>`).
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        if let Source::Scenario { out_dir, .. } = &mut self.source {
            *out_dir = Some(dir.into());
        }
        self
    }

    /// Threads of the inner loops (the result does not depend on it). Default 1.
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// Timesteps per run of the host schedule. Default 1.
    pub fn steps_per_tick(mut self, steps: u32) -> Self {
        self.steps_per_tick = steps;
        self
    }

    /// The host schedule the driver runs in. Default `FixedUpdate`.
    pub fn in_schedule(mut self, label: impl ScheduleLabel) -> Self {
        self.schedule = Some(label.intern());
        self
    }

    /// No driver: the tool steps the simulation itself with [`crate::step`].
    pub fn without_driver(mut self) -> Self {
        self.schedule = None;
        self
    }

    /// Builds the simulation on `world`, as [`Plugin::build`] does, returning the error.
    pub fn build_on(&self, world: &mut World) -> Result<(), BuildError> {
        match &self.source {
            Source::Code(make) => make().threads(self.threads).build_on(world)?,
            Source::Scenario {
                file,
                text,
                out_dir,
            } => {
                let loaded = grist_scenario::load_str(file, text, out_dir.as_deref())?;
                let out = loaded.plan.out_dir.clone();
                loaded
                    .builder(self.threads)
                    .build_on(world)
                    .map_err(|e| loaded.locate(e))?;
                std::fs::create_dir_all(&out)
                    .map_err(|e| grist_io::atomic::output_error(&out, e))?;
                if let Some(mut files) = world.get_resource_mut::<grist_io::OutputFiles>() {
                    files.root = out;
                }
                // The step-0 output, as `grist run` writes it.
                if world
                    .resource::<bevy_ecs::schedule::Schedules>()
                    .contains(grist_io::InitialOutput)
                {
                    world.run_schedule(grist_io::InitialOutput);
                }
                if let Some(e) = crate::error(world) {
                    return Err(e.clone().into());
                }
            }
        }
        Ok(())
    }
}

/// Why [`GristPlugin::build_on`] failed.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scenario does not build (located in its file).
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The simulation does not build.
    #[error("{0}")]
    Sim(#[from] SimError),
}

impl Plugin for GristPlugin {
    /// Builds the simulation; a failure is printed and kept in `SimStatus`, where
    /// [`crate::error`] finds it, and the driver then takes no step.
    fn build(&self, app: &mut App) {
        if let Err(e) = self.build_on(app.world_mut()) {
            eprintln!("grist: {e}");
            let message = e.to_string();
            app.world_mut()
                .get_resource_or_init::<grist_core::SimStatus>()
                .fail(SimError::config("grist", message));
        }
        if let Some(label) = self.schedule {
            app.insert_resource(GristDriver {
                steps_per_tick: self.steps_per_tick,
                paused: false,
            });
            app.add_systems(label, drive.in_set(GristSystems));
        }
    }
}

/// The set of the driver system, to order a tool's systems before or after it.
#[derive(bevy_ecs::schedule::SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GristSystems;

/// The driver: takes [`GristDriver::steps_per_tick`] timesteps unless paused or stopped by an
/// error.
pub fn drive(world: &mut World) {
    let Some(driver) = world.get_resource::<GristDriver>().copied() else {
        return;
    };
    if driver.paused {
        return;
    }
    for _ in 0..driver.steps_per_tick {
        if crate::step(world).is_err() {
            break;
        }
    }
}
