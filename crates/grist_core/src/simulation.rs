//! The [`Simulation`] driver: owns the `World` and its schedules.

use std::collections::HashMap;

use bevy_ecs::{
    intern::Interned,
    prelude::*,
    schedule::{ScheduleConfigs, ScheduleLabel},
    system::ScheduleSystem,
};
use glam::DVec3;

use crate::{
    domain::Domain,
    error::{SimError, SimStatus},
    parallel::Threads,
    ranks::Ranks,
    report::{BuiltSchedule, PluginLabel, ScheduledSlot, built_schedule},
    scalars::GlobalScalars,
    schedule::{
        SimClock, SimStartup, SimStep, StepSystems, new_startup_schedule, new_step_schedule,
    },
};

mod census;
pub use census::{local_particle_count, particle_count, state_hash};

/// The scenario seed every random draw is keyed by.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimSeed(pub u64);

/// A unit of behaviour: registers resources and systems on a simulation being built.
///
/// A plugin puts its systems into a phase with [`Simulation::add_systems_in`]; within one
/// phase (one set), systems of plugins added later run later: the order of the plugin list is
/// the run order, as the order of `fix` commands is in a LAMMPS input script.
pub trait SimPlugin {
    /// Adds this plugin's resources and systems; a configuration error names its field.
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError>;

    /// The plugin's kind and id in the schedule report ([`Simulation::schedule`]); by
    /// default named after its type, without an id.
    fn label(&self) -> PluginLabel {
        PluginLabel::of::<Self>()
    }

    /// Whether the plugin works in a run decomposed over processes ([`Ranks`]): its systems
    /// see only the particles a process owns and reduce what they publish across processes.
    /// A plugin that does not is refused in such a run, by its label. Default: `false`.
    fn across_ranks(&self) -> bool {
        false
    }
}

impl<P: SimPlugin + ?Sized> SimPlugin for std::sync::Arc<P> {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        (**self).build(sim)
    }

    fn label(&self) -> PluginLabel {
        (**self).label()
    }

    fn across_ranks(&self) -> bool {
        (**self).across_ranks()
    }
}

/// Builds a [`Simulation`] from code: timestep, domain, seed, threads and plugins.
pub struct SimulationBuilder {
    dt: f64,
    domain: Domain,
    seed: u64,
    threads: usize,
    ranks: Option<Ranks>,
    resuming: bool,
    plugins: Vec<Box<dyn SimPlugin>>,
}

impl SimulationBuilder {
    /// Timestep, s.
    pub fn dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    /// Simulation box.
    pub fn domain(mut self, domain: Domain) -> Self {
        self.domain = domain;
        self
    }

    /// Seed of every random draw.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Threads of the inner loops (results do not depend on it).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// Decomposes the domain over the processes of `ranks` (a distributed run, issue 19):
    /// each process owns the particles in its brick. Plugins that do not work across
    /// processes ([`SimPlugin::across_ranks`]) are refused.
    pub fn ranks(mut self, ranks: Ranks) -> Self {
        self.ranks = Some(ranks);
        self
    }

    /// Builds a simulation whose state a restart file will replace: [`Resuming`] is present
    /// while the plugins build and the startup runs, so that the initial insertion creates no
    /// particles the restore would throw away (at 3·10⁶ beads, a two-minute `Pack`).
    ///
    /// [`Resuming`]: crate::saved::Resuming
    pub fn resuming(mut self) -> Self {
        self.resuming = true;
        self
    }

    /// Adds a plugin; plugins build in the order they are added.
    pub fn plugin(mut self, plugin: impl SimPlugin + 'static) -> Self {
        self.plugins.push(Box::new(plugin));
        self
    }

    /// Builds every plugin, the schedules, and runs [`SimStartup`].
    pub fn build(self) -> Result<Simulation, SimError> {
        let mut sim = Simulation::new(World::new());
        self.build_plugins(&mut sim)?;
        Ok(sim)
    }

    /// As [`SimulationBuilder::build`], on an existing `world` (a host application's: its
    /// resources and schedules stay, the simulation adds its own); step it with
    /// [`step_world`]. On an error the world keeps what was built before it and the error in
    /// [`SimStatus`], so [`step_world`] refuses to step.
    pub fn build_on(self, world: &mut World) -> Result<(), SimError> {
        let mut sim = Simulation::new(std::mem::take(world));
        let result = self.build_plugins(&mut sim);
        *world = sim.world;
        if let Err(e) = &result {
            world.get_resource_or_init::<SimStatus>().fail(e.clone());
        }
        result
    }

    fn build_plugins(self, sim: &mut Simulation) -> Result<(), SimError> {
        // The same checks as a scenario's `dt` and `domain` (`crate::check`), in one place.
        crate::check::positive("dt", self.dt, "s")?;
        crate::check::bounds("domain", self.domain.lo, self.domain.hi)?;
        let threads = Threads(self.threads);
        threads.init_pool();
        let world = &mut sim.world;
        world.insert_resource(SimClock {
            step: 0,
            dt: self.dt,
        });
        world.insert_resource(self.domain);
        world.insert_resource(SimSeed(self.seed));
        world.insert_resource(threads);
        world.init_resource::<SimStatus>();
        world.init_resource::<GlobalScalars>();
        world.init_resource::<crate::phase_times::PhaseTimes>();
        if let Some(ranks) = self.ranks {
            world.insert_resource(ranks);
        }
        if self.resuming {
            world.insert_resource(crate::saved::Resuming);
        }
        world.add_schedule(new_step_schedule());
        world.add_schedule(new_startup_schedule());
        sim.add_systems_in(SimStep, StepSystems::First, advance_clock);
        sim.labels.push(PluginLabel::new("Clock", None));
        for (k, plugin) in self.plugins.iter().enumerate() {
            sim.plugin = k + 1;
            let label = plugin.label();
            if sim.world.contains_resource::<Ranks>() && !plugin.across_ranks() {
                return Err(SimError::config(
                    label
                        .path
                        .clone()
                        .or(label.id.clone())
                        .unwrap_or(label.kind.clone()),
                    format!(
                        "`{}` does not run across processes yet (run it without mpirun, or on one process)",
                        label.kind
                    ),
                ));
            }
            sim.labels.push(label);
            plugin.build(sim)?;
        }
        sim.plugin = self.plugins.len() + 1;
        for label in [SimStartup.intern(), SimStep.intern()] {
            sim.world.schedule_scope(label, |world, schedule| {
                schedule
                    .initialize(world)
                    .map(|_| ())
                    .map_err(|e| SimError::Schedule(e.to_string(schedule.graph(), world)))
            })?;
        }
        sim.record_schedule();
        sim.world.run_schedule(SimStartup);
        sim.world.remove_resource::<crate::saved::Resuming>();
        agree_on_status(&mut sim.world);
        sim.check_status()
    }
}

fn advance_clock(mut clock: ResMut<SimClock>) {
    clock.step += 1;
}

/// The systems one plugin put into one set: ordered after the same set's systems of every
/// plugin added before it.
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
struct PluginSlot {
    set: Interned<dyn SystemSet>,
    plugin: usize,
}

/// A running simulation: the `World` (particles, resources) plus its schedules.
pub struct Simulation {
    world: World,
    /// Index of the plugin being built (0: the core's own systems).
    plugin: usize,
    /// Per (schedule, set): the last plugin that added systems to it.
    last_slot: HashMap<(Interned<dyn ScheduleLabel>, Interned<dyn SystemSet>), usize>,
    /// Every (schedule, set, plugin) slot, in the order the plugins added them.
    slots: Vec<(Interned<dyn ScheduleLabel>, Interned<dyn SystemSet>, usize)>,
    /// Per plugin (0: the core's clock), its label.
    labels: Vec<PluginLabel>,
}

impl Simulation {
    fn new(world: World) -> Self {
        Self {
            world,
            plugin: 0,
            last_slot: HashMap::new(),
            slots: Vec::new(),
            labels: Vec::new(),
        }
    }

    /// Where the plugin being built has its keywords ([`PluginLabel::keywords`]): a plugin's
    /// configuration errors name a field `f` as `{at}.f`, so a scenario's error names
    /// `systems[3].f` and a library user's `my_id.f` without anyone rewriting them.
    pub fn at(&self) -> String {
        (self.labels.get(self.plugin)).map_or_else(String::new, |l| l.keywords().to_owned())
    }

    /// Reads the built [`SimStep`] schedule into the [`BuiltSchedule`] resource.
    fn record_schedule(&mut self) {
        let step = SimStep.intern();
        let slots: Vec<_> = (self.slots.iter())
            .filter(|(label, _, _)| *label == step)
            .map(|&(_, set, plugin)| (set, plugin))
            .collect();
        let labels = self.labels.clone();
        let built = self.world.schedule_scope(step, |_, schedule| {
            let slot_set = |set, plugin| PluginSlot { set, plugin }.intern();
            built_schedule(schedule, &slots, slot_set, &labels)
        });
        self.world.insert_resource(built);
    }

    /// The step schedule as built, in run order: per phase, the plugins (kind and id) that
    /// have systems there.
    pub fn schedule(&self) -> &[ScheduledSlot] {
        self.world
            .get_resource::<BuiltSchedule>()
            .map_or(&[], |b| &b.0)
    }

    /// A builder with `dt = 1e-5` s, a unit box, seed 0 and one thread.
    pub fn builder() -> SimulationBuilder {
        SimulationBuilder {
            dt: 1e-5,
            domain: Domain::new(DVec3::ZERO, DVec3::ONE, [false; 3]),
            seed: 0,
            threads: 1,
            ranks: None,
            resuming: false,
            plugins: Vec::new(),
        }
    }

    /// Adds `systems` to `set` of schedule `label`, after the systems that plugins built
    /// earlier put into the same set: the plugin order is the run order within a phase.
    pub fn add_systems_in<M>(
        &mut self,
        label: impl ScheduleLabel,
        set: impl SystemSet,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        let (label, set) = (label.intern(), set.intern());
        let slot = PluginSlot {
            set,
            plugin: self.plugin,
        };
        let previous = self.last_slot.insert((label, set), self.plugin);
        if previous != Some(self.plugin) {
            self.slots.push((label, set, self.plugin));
        }
        let configs: ScheduleConfigs<ScheduleSystem> = systems.in_set(slot.clone()).into_configs();
        self.world.schedule_scope(label, |_, schedule| {
            match previous {
                Some(p) if p != slot.plugin => {
                    schedule.configure_sets(
                        slot.clone()
                            .in_set(set)
                            .after(PluginSlot { set, plugin: p }),
                    );
                }
                _ => {
                    schedule.configure_sets(slot.clone().in_set(set));
                }
            }
            schedule.add_systems(configs);
        });
        self
    }

    /// Adds systems to the schedule `label` with no implied order; prefer
    /// [`Simulation::add_systems_in`], which orders plugins within a phase.
    pub fn add_systems<M>(
        &mut self,
        label: impl ScheduleLabel,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        let configs: ScheduleConfigs<ScheduleSystem> = systems.into_configs();
        self.world.schedule_scope(label, |_, schedule| {
            schedule.add_systems(configs);
        });
        self
    }

    /// Advances one timestep.
    pub fn step(&mut self) -> Result<(), SimError> {
        step_world(&mut self.world)
    }

    /// Advances `n` timesteps, stopping at the first error.
    pub fn run(&mut self, n: u64) -> Result<(), SimError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    fn check_status(&self) -> Result<(), SimError> {
        check_status(&self.world)
    }

    /// The world: particles are entities, configuration and state are resources.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Mutable access to the world (tools may edit particles between steps).
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The clock.
    pub fn clock(&self) -> SimClock {
        *self.world.resource::<SimClock>()
    }

    /// Warnings collected while building and running.
    pub fn warnings(&self) -> &[String] {
        &self.world.resource::<SimStatus>().warnings
    }

    /// Number of particles (of every process, in a decomposed run: a collective).
    pub fn particle_count(&mut self) -> usize {
        particle_count(&mut self.world)
    }

    /// FNV-1a hash of every particle's id, position, velocity and angular velocity bits, in id
    /// order: equal hashes mean bit-identical states.
    pub fn state_hash(&mut self) -> u64 {
        state_hash(&mut self.world)
    }
}

/// Advances the simulation in `world` (built by [`SimulationBuilder::build_on`]) by one
/// timestep: runs [`SimStep`] unless an earlier error stopped it, and returns the first error.
pub fn step_world(world: &mut World) -> Result<(), SimError> {
    check_status(world)?;
    world.run_schedule(SimStep);
    agree_on_status(world);
    check_status(world)
}

/// In a decomposed run, makes every process stop with the error of the lowest rank that
/// failed ([`SimError::OnRank`] on the others), so that no process steps on alone and waits
/// for the rest forever. One collective per step.
pub fn agree_on_status(world: &mut World) {
    let Some(ranks) = world.get_resource::<Ranks>().cloned() else {
        return;
    };
    let mine = world
        .resource::<SimStatus>()
        .error
        .as_ref()
        .map(|e| e.to_string());
    let all = ranks.all_gather(mine.as_deref().map_or(&[][..], str::as_bytes));
    let Some((rank, message)) = all.iter().enumerate().find(|(_, m)| !m.is_empty()) else {
        return;
    };
    if mine.is_none() {
        world.resource_mut::<SimStatus>().fail(SimError::OnRank {
            rank,
            message: String::from_utf8_lossy(message).into_owned(),
        });
    }
}

fn check_status(world: &World) -> Result<(), SimError> {
    match &world.resource::<SimStatus>().error {
        Some(e) => Err(e.clone()),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Labelled;

    #[derive(Resource, Default)]
    struct Trace(Vec<u32>);

    struct Push(u32);

    impl SimPlugin for Push {
        fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
            let tag = self.0;
            sim.world_mut().init_resource::<Trace>();
            sim.add_systems_in(
                SimStep,
                StepSystems::PostForce,
                move |mut t: ResMut<Trace>| t.0.push(tag),
            );
            Ok(())
        }
    }

    fn trace(order: &[u32]) -> Vec<u32> {
        let mut b = Simulation::builder();
        for &k in order {
            b = b.plugin(Push(k));
        }
        let mut sim = b.build().unwrap();
        sim.step().unwrap();
        sim.world().resource::<Trace>().0.clone()
    }

    #[test]
    fn plugin_order_is_run_order_within_a_phase() {
        assert_eq!(trace(&[1, 2, 3]), vec![1, 2, 3]);
        assert_eq!(trace(&[3, 1, 2]), vec![3, 1, 2]);
    }

    /// The schedule report lists what the schedule holds, in run order, with each plugin's
    /// label: the clock first, then the plugins of one phase in plugin order.
    #[test]
    fn the_schedule_report_is_the_built_schedule() {
        let named = |k: u32, id: &str| Labelled {
            label: PluginLabel::new("Push", Some(id)),
            plugin: Push(k),
        };
        let sim = Simulation::builder()
            .plugin(named(2, "b"))
            .plugin(Push(1))
            .plugin(named(3, "c"))
            .build()
            .unwrap();
        let lines: Vec<(String, String, Option<String>)> = (sim.schedule().iter())
            .map(|s| (s.phase.clone(), s.plugin.kind.clone(), s.plugin.id.clone()))
            .collect();
        let line = |phase: &str, kind: &str, id: Option<&str>| {
            (phase.to_owned(), kind.to_owned(), id.map(str::to_owned))
        };
        assert_eq!(
            lines,
            vec![
                line("First", "Clock", None),
                line("PostForce", "Push", Some("b")),
                line("PostForce", "Push", None),
                line("PostForce", "Push", Some("c")),
            ]
        );
    }

    /// A plugin that refuses its `every` keyword, named under [`Simulation::at`].
    struct Refuse;

    impl SimPlugin for Refuse {
        fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
            Err(SimError::config(
                format!("{}.every", sim.at()),
                "must be >= 1",
            ))
        }
    }

    /// A plugin's errors name its keywords under its label's path, else its id, else its
    /// kind: the caller that labelled it is never asked to rewrite the message.
    #[test]
    fn a_plugin_names_its_keywords_under_its_label() {
        let field = |plugin: Labelled<Refuse>| match Simulation::builder().plugin(plugin).build() {
            Err(SimError::Config { field, .. }) => field,
            other => panic!("expected a configuration error, got {:?}", other.err()),
        };
        let label = PluginLabel::of::<Refuse>();
        let with = |label: PluginLabel| Labelled {
            label,
            plugin: Refuse,
        };
        assert_eq!(field(with(label.clone())), "Refuse.every");
        assert_eq!(field(with(label.clone().with_id("mix"))), "mix.every");
        assert_eq!(
            field(with(label.with_id("mix").at("systems[3]"))),
            "systems[3].every"
        );
    }
}
