//! Turns a parsed [`Scenario`] into a [`Plan`]: every range and cross-reference checked, every
//! entry converted to the library's types, one plugin per system in list order.

use std::{
    path::{Path, PathBuf},
    sync::Arc,
};

use grist_core::{Domain, Group, Labelled, PluginLabel, SimError, SimPlugin};
use grist_dem::{DemPlugin, Insert, MaterialId, Materials};
use grist_io::ThermoPlugin;

use crate::{entries, schema::Scenario, stage::Resolved};

/// One thing wrong with a scenario: where (a path into the scenario, or a position in another
/// file) and what.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The file, when it is not the scenario itself (a `FromFile` CSV, say).
    pub file: Option<PathBuf>,
    /// Path of the offending value in the scenario (`insert[0].radius`).
    pub path: Option<String>,
    /// Line and column in `file`, when known directly.
    pub position: Option<(usize, usize)>,
    /// What is wrong and what is allowed.
    pub message: String,
}

/// What the checks need to know while they walk the scenario, and the problems found.
pub struct Context {
    /// The scenario's folder: what the scenario reads is relative to it.
    pub base_dir: PathBuf,
    /// The output folder: what the scenario writes is relative to it.
    pub out_dir: PathBuf,
    /// The domain.
    pub domain: Domain,
    /// Materials, by name.
    pub materials: Materials,
    /// Group names; `Group(k)` is `groups[k - 1]`, `Group(0)` is "all".
    pub groups: Vec<String>,
    /// Whether the domain itself is valid (checks against it are skipped otherwise).
    pub domain_ok: bool,
    /// The largest radius the insertions create, m (0 before they are compiled).
    pub max_radius: f64,
    /// Averaging systems declared so far: `(id, level)`, level 0 for cell averages, 1 with
    /// time averages, 2 with a `converged` flag.
    pub euler_systems: Vec<(String, u8, Vec<grist_euler::Property>)>,
    /// References to averaging systems to check once all are declared: `(path, id, level
    /// needed, properties needed)`.
    references: Vec<(String, String, u8, Vec<grist_euler::Property>)>,
    outputs: Vec<String>,
    ids: Vec<String>,
    problems: Vec<Problem>,
}

impl Context {
    /// Reports a problem at scenario path `path`.
    pub fn problem(&mut self, path: impl Into<String>, message: impl Into<String>) {
        let path = path.into();
        let message = message.into();
        self.problems.push(Problem {
            file: None,
            message: format!("invalid `{path}`: {message}"),
            path: Some(path),
            position: None,
        });
    }

    /// Reports a problem in another file at a known position.
    pub fn problem_in(&mut self, file: &Path, position: (usize, usize), message: String) {
        self.problems.push(Problem {
            file: Some(file.to_path_buf()),
            path: None,
            position: Some(position),
            message,
        });
    }

    /// Reports `result`'s error, if any, under its field (a scenario path); `None` on error.
    pub fn check(&mut self, result: Result<(), SimError>) -> Option<()> {
        match result {
            Ok(()) => Some(()),
            Err(e) => {
                self.problems.push(problem_of(e));
                None
            }
        }
    }

    /// The material called `name`, reporting a dangling name at `at`.
    pub fn material(&mut self, at: &str, name: &str) -> Option<MaterialId> {
        let id = self.materials.id(name);
        if id.is_none() {
            let known: Vec<&str> = (0..self.materials.len())
                .map(|k| self.materials.name(MaterialId(k as u16)))
                .collect();
            self.problem(
                at,
                format!("unknown material `{name}`; the scenario defines {known:?}"),
            );
        }
        id
    }

    /// The group called `name` (created on first use); `None` is the group "all".
    pub fn group(&mut self, name: Option<&str>) -> Group {
        match name {
            None => Group(0),
            Some(n) => match self.groups.iter().position(|g| g == n) {
                Some(k) => Group(k as u16 + 1),
                None => {
                    self.groups.push(n.to_owned());
                    Group(self.groups.len() as u16)
                }
            },
        }
    }

    /// The existing group called `name` (an insertion or a `SetGroup` stage creates it),
    /// reporting an unknown name at `at`.
    pub fn existing_group(&mut self, at: &str, name: &str) -> Option<Group> {
        match self.groups.iter().position(|g| g == name) {
            Some(k) => Some(Group(k as u16 + 1)),
            None => {
                let known = self.groups.clone();
                self.problem(
                    at,
                    format!(
                        "no insertion or `SetGroup` stage creates group `{name}`; groups: {known:?}"
                    ),
                );
                None
            }
        }
    }

    /// Claims the output name `name` for the entry at `at`; two entries writing the same
    /// files is an error.
    pub fn claim_output(&mut self, at: &str, name: &str) -> Option<()> {
        if self.outputs.iter().any(|o| o == name) {
            self.problem(
                format!("{at}.path"),
                format!("`{name}` is already written by another system"),
            );
            return None;
        }
        self.outputs.push(name.to_owned());
        Some(())
    }

    /// Records that `path` names the averaging system `id`, which needs at least `level`
    /// (0 any, 1 time averages, 2 a `converged` flag); checked once every system is declared.
    pub fn refer(&mut self, path: String, id: &str, level: u8) {
        self.references
            .push((path, id.to_owned(), level, Vec::new()));
    }

    /// As [`Context::refer`], also needing the system to average `properties`.
    pub fn refer_with(
        &mut self,
        path: String,
        id: &str,
        level: u8,
        properties: Vec<grist_euler::Property>,
    ) {
        self.references
            .push((path, id.to_owned(), level, properties));
    }

    fn check_references(&mut self) {
        for (path, id, level, needed) in std::mem::take(&mut self.references) {
            match self.euler_systems.iter().find(|(i, ..)| *i == id) {
                None => {
                    let known: Vec<&str> =
                        self.euler_systems.iter().map(|(i, ..)| i.as_str()).collect();
                    self.problem(
                        path,
                        format!("no averaging system has id `{id}`; averaging systems: {known:?}"),
                    );
                }
                Some((_, l, _)) if *l < level && level == 2 => self.problem(
                    path,
                    format!("`{id}` has no `converged` scalar: only a `SteadyState` system has one"),
                ),
                Some((_, l, _)) if *l < level => self.problem(
                    path,
                    format!(
                        "`{id}` has no time averages: use a `TemporalAverage` or `SteadyState` system"
                    ),
                ),
                Some((_, _, props)) => {
                    if let Some(p) = needed.iter().find(|p| !props.contains(p)) {
                        let p = *p;
                        self.problem(
                            path,
                            format!(
                                "`{id}` does not average `{p:?}` ({})",
                                crate::systems::steady::NEEDS
                            ),
                        );
                    }
                }
            }
        }
    }

    pub(crate) fn claim_id(&mut self, at: &str, id: &str) {
        if self.ids.iter().any(|i| i == id) {
            self.problem(format!("{at}.id"), format!("duplicate id `{id}`"));
        } else {
            self.ids.push(id.to_owned());
        }
    }
}

/// A library error as a problem: configuration errors name a scenario path.
pub fn problem_of(e: SimError) -> Problem {
    let path = match &e {
        SimError::Config { field, .. } => Some(field.clone()),
        _ => None,
    };
    Problem {
        file: None,
        path,
        position: None,
        message: e.to_string(),
    }
}

/// A checked scenario, ready to build.
pub struct Plan {
    /// The scenario as parsed.
    pub scenario: Scenario,
    /// The output folder.
    pub out_dir: PathBuf,
    /// Plugins in build order, each with the label the schedule report gives it: the DEM
    /// base, then the systems in list order (their kind and id), then `thermo`.
    pub plugins: Vec<Labelled<Arc<dyn SimPlugin>>>,
    /// The stages, resolved.
    pub stages: Vec<Resolved>,
    /// Group names (`Group(k)` is `groups[k - 1]`).
    pub groups: Vec<String>,
    /// The domain.
    pub domain: Domain,
}

/// Checks and converts `scenario`; `base_dir` is the scenario's folder, `out_dir` the output
/// folder. All problems are reported at once.
pub fn compile(scenario: Scenario, base_dir: &Path, out_dir: &Path) -> Result<Plan, Vec<Problem>> {
    let s = &scenario;
    let domain = Domain::new(
        s.domain.lo,
        s.domain.hi,
        [
            s.domain.periodic.0,
            s.domain.periodic.1,
            s.domain.periodic.2,
        ],
    );
    let mut cx = Context::new(base_dir, out_dir, domain);
    check_top(s, &mut cx);
    let walls = entries::compile_walls(&s.walls, &mut cx);
    let insert: Vec<Insert> = s
        .insert
        .iter()
        .enumerate()
        .filter_map(|(k, i)| entries::compile_insert(k, i, &mut cx))
        .collect();
    cx.max_radius = insert.iter().map(Insert::max_radius).fold(0.0, f64::max);
    // Groups the stages create exist for the systems that name them.
    for (k, stage) in s.stages.iter().enumerate() {
        if let crate::stage::Stage::SetGroup { group, region } = stage {
            cx.check(region.validate(&format!("stages[{k}].region")));
            cx.group(Some(group));
        }
    }
    let systems = compile_systems(s, &mut cx);
    let stages = compile_stages(s, out_dir, &mut cx);
    cx.check_references();
    if !cx.problems.is_empty() {
        return Err(cx.problems);
    }
    let labelled = |plugin: Arc<dyn SimPlugin>| Labelled {
        label: plugin.label(),
        plugin,
    };
    let mut plugins = vec![labelled(Arc::new(DemPlugin {
        materials: cx.materials.clone(),
        walls,
        insert,
    }))];
    plugins.extend(systems);
    plugins.push(labelled(Arc::new(ThermoPlugin {
        every: s.thermo_every,
        path: out_dir.join("thermo.csv"),
    })));
    Ok(Plan {
        out_dir: out_dir.to_path_buf(),
        plugins,
        stages,
        groups: cx.groups,
        domain,
        scenario,
    })
}

impl Context {
    /// The context of a scenario in `base_dir` writing to `out_dir`, over `domain`.
    fn new(base_dir: &Path, out_dir: &Path, domain: Domain) -> Self {
        Self {
            base_dir: base_dir.to_path_buf(),
            out_dir: out_dir.to_path_buf(),
            domain,
            materials: Materials::default(),
            groups: Vec::new(),
            domain_ok: true,
            max_radius: 0.0,
            euler_systems: Vec::new(),
            references: Vec::new(),
            outputs: Vec::new(),
            ids: Vec::new(),
            problems: Vec::new(),
        }
    }
}

/// The top-level keywords: `name`, `dt`, `domain`, `thermo_every`, `materials`.
fn check_top(s: &Scenario, cx: &mut Context) {
    if s.name.is_empty() || s.name.contains(['/', '\\']) || s.name.starts_with('.') {
        cx.problem(
            "name",
            "must be a plain, non-empty file name (it names the output folder)",
        );
    }
    cx.check(grist_core::check::positive("dt", s.dt, "s"));
    cx.domain_ok = cx
        .check(grist_core::check::bounds(
            "domain",
            cx.domain.lo,
            cx.domain.hi,
        ))
        .is_some();
    if s.thermo_every == 0 {
        cx.problem("thermo_every", "must be >= 1 step");
    }
    for (name, m) in &s.materials.0 {
        // Registered even when invalid, so that references to it do not cascade into errors.
        cx.check(m.validate(name));
        cx.materials.add(name, m.clone());
    }
}

/// Each entry of `systems`, checked by its kind, as a plugin labelled with its kind and id.
fn compile_systems(s: &Scenario, cx: &mut Context) -> Vec<Labelled<Arc<dyn SimPlugin>>> {
    let mut systems = Vec::new();
    for (k, def) in s.systems.iter().enumerate() {
        let at = format!("systems[{k}]");
        let spec = def.spec();
        if let Some(id) = spec.id() {
            cx.claim_id(&at, id);
        }
        if let Some(plugin) = spec.plugin(&at, cx) {
            let label = PluginLabel::new(def.kind(), spec.id()).at(&at);
            systems.push(Labelled { label, plugin });
        }
    }
    systems
}

/// The stages, resolved against the timestep and the output folder, with the systems they
/// name recorded for [`Context::check_references`].
fn compile_stages(s: &Scenario, out_dir: &Path, cx: &mut Context) -> Vec<Resolved> {
    let mut stages = Vec::new();
    for (k, stage) in s.stages.iter().enumerate() {
        match stage.resolve(s.dt.max(f64::MIN_POSITIVE), out_dir) {
            Ok(r) => {
                match &r {
                    Resolved::RunUntil { system, .. } => {
                        cx.refer(format!("stages[{k}].converged"), system, 2);
                    }
                    Resolved::SaveState { source, .. } => {
                        cx.refer(format!("stages[{k}].source"), source, 1);
                    }
                    Resolved::Run(_)
                    | Resolved::WriteParticles(_)
                    | Resolved::WriteRestart(_)
                    | Resolved::SetGroup { .. } => {}
                }
                stages.push(r);
            }
            Err((key, msg)) => cx.problem(format!("stages[{k}].{key}"), msg),
        }
    }
    if s.stages.is_empty() {
        cx.problem(
            "stages",
            "give at least one stage, e.g. `[Run(steps: 1000)]`",
        );
    }
    stages
}
