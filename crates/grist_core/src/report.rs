//! The schedule a simulation actually built, as `grist check` prints it: per phase of the
//! timestep, in run order, which plugin (kind and id) has systems there. It is read from the
//! built [`SimStep`](crate::SimStep) schedule itself, so it cannot drift from what runs.

use std::collections::HashMap;

use bevy_ecs::{
    intern::Interned,
    prelude::*,
    schedule::{Schedule, SystemKey},
};

use crate::{StepSystems, simulation::SimPlugin};

/// How the schedule report and the errors name a plugin: its kind (a scenario's system kind,
/// or the plugin's type), its id, if it has one, and where its keywords were written, if they
/// were (a scenario's `systems[k]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PluginLabel {
    /// The kind (`TemporalAverage`, `Dem`, ...).
    pub kind: String,
    /// The id, if any.
    pub id: Option<String>,
    /// The path of the plugin's keywords in the configuration that made it (`systems[3]`), if
    /// any; its errors name their fields under it.
    pub path: Option<String>,
}

impl PluginLabel {
    /// The label of kind `kind` with the id `id`.
    pub fn new(kind: impl Into<String>, id: Option<&str>) -> Self {
        Self {
            kind: kind.into(),
            id: id.map(str::to_owned),
            path: None,
        }
    }

    /// The label with the id `id`.
    pub fn with_id(mut self, id: &str) -> Self {
        self.id = Some(id.to_owned());
        self
    }

    /// The label with its keywords at `path` (`systems[3]`).
    pub fn at(mut self, path: impl Into<String>) -> Self {
        self.path = Some(path.into());
        self
    }

    /// What the plugin's configuration errors name their fields under: the path, else the id,
    /// else the kind (`systems[3].nevery`, `drum.nevery`, `Gravity.g`).
    pub fn keywords(&self) -> &str {
        (self.path.as_deref())
            .or(self.id.as_deref())
            .unwrap_or(&self.kind)
    }

    /// The label named after the type `T`: the last segment of its path, less a `Plugin`
    /// suffix (`grist_dem::DemPlugin` is `Dem`), without an id.
    pub fn of<T: ?Sized>() -> Self {
        let name = std::any::type_name::<T>();
        let name = name.split('<').next().unwrap_or(name);
        let last = name.rsplit("::").next().unwrap_or(name);
        Self::new(last.strip_suffix("Plugin").unwrap_or(last), None)
    }
}

/// A plugin with the label it is reported under (a scenario gives each system its kind and id).
#[derive(Clone, Debug)]
pub struct Labelled<P> {
    /// The label.
    pub label: PluginLabel,
    /// The plugin.
    pub plugin: P,
}

impl<P: SimPlugin> SimPlugin for Labelled<P> {
    fn build(&self, sim: &mut crate::Simulation) -> Result<(), crate::SimError> {
        self.plugin.build(sim)
    }

    fn label(&self) -> PluginLabel {
        self.label.clone()
    }

    fn across_ranks(&self) -> bool {
        self.plugin.across_ranks()
    }
}

/// One line of the built schedule: the systems of one plugin in one phase.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScheduledSlot {
    /// The phase (`PostForce`, ...), with the sub-phase the plugin's set is in when it is
    /// one (`Neighbor/Lists`).
    pub phase: String,
    /// The plugin's label.
    pub plugin: PluginLabel,
}

/// The step schedule as built, in run order (a resource, set when the simulation is built).
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct BuiltSchedule(pub Vec<ScheduledSlot>);

/// The schedule as `grist check` prints it: a header, then one line per slot (phase, id or
/// `-`, kind), in run order.
pub fn schedule_table(slots: &[ScheduledSlot]) -> String {
    let mut table = format!("{:<18} {:<16} kind\n", "phase", "id");
    for slot in slots {
        let id = slot.plugin.id.as_deref().unwrap_or("-");
        table.push_str(&format!(
            "{:<18} {:<16} {}\n",
            slot.phase, id, slot.plugin.kind
        ));
    }
    table
}

/// The lines of `schedule` (initialised) for the slots `(set, plugin)`, each a set of the
/// schedule that holds the systems one plugin put into a phase (`slot_set` turns it into
/// that set): a slot's position is that of its first system in the schedule's run order, and
/// a slot without systems has no line. `labels[plugin]` names the plugin.
pub fn built_schedule(
    schedule: &Schedule,
    slots: &[(Interned<dyn SystemSet>, usize)],
    slot_set: impl Fn(Interned<dyn SystemSet>, usize) -> Interned<dyn SystemSet>,
    labels: &[PluginLabel],
) -> BuiltSchedule {
    let order: HashMap<SystemKey, usize> = match schedule.systems() {
        Ok(systems) => systems.enumerate().map(|(k, (key, _))| (key, k)).collect(),
        Err(_) => return BuiltSchedule::default(),
    };
    // The phase of the timestep each system is in, however deep its own set.
    let graph = schedule.graph();
    let phase_of: HashMap<SystemKey, StepSystems> = StepSystems::ALL
        .iter()
        .filter_map(|&p| Some((p, graph.systems_in_set(p.intern()).ok()?)))
        .flat_map(|(p, keys)| keys.iter().map(move |&k| (k, p)))
        .collect();
    let mut lines: Vec<(usize, ScheduledSlot)> = slots
        .iter()
        .filter_map(|&(set, plugin)| {
            let keys = graph.systems_in_set(slot_set(set, plugin)).ok()?;
            let (&first, key) = keys.iter().filter_map(|k| Some((order.get(k)?, k))).min()?;
            let (set, phase) = (format!("{set:?}"), phase_of.get(key));
            let phase = match phase.map(|p| format!("{p:?}")) {
                Some(p) if p != set => format!("{p}/{set}"),
                _ => set,
            };
            let plugin = labels.get(plugin).cloned()?;
            Some((first, ScheduledSlot { phase, plugin }))
        })
        .collect();
    lines.sort_by_key(|(first, _)| *first);
    BuiltSchedule(lines.into_iter().map(|(_, l)| l).collect())
}
