//! Turns a parsed [`Scenario`] into a [`Plan`]: every range and cross-reference checked, every
//! entry converted to the library's types, one plugin per system in list order.

use std::{
    path::{Path, PathBuf},
    sync::Arc,
};

use glam::DVec3;
use grist_core::{Domain, Group, SimError, SimPlugin, StepSystems};
use grist_dem::{
    DemPlugin, Insert, MaterialId, Materials, PackTarget, RadiusDistribution, Region, Template,
    Wall,
};
use grist_io::ThermoPlugin;

use crate::{
    from_file,
    schema::{InsertDef, RadiusDef, RegionDef, Scenario, WallDef},
    stage::Resolved,
};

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
                                "`{id}` does not average `{p:?}` (state_0 needs `Vf` and `Vel`, and `VelMsq` with `random_walk`)"
                            ),
                        );
                    }
                }
            }
        }
    }

    fn claim_id(&mut self, at: &str, id: &str) {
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

/// One line of the ordered schedule `grist check` prints.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScheduleEntry {
    /// The phase.
    pub phase: StepSystems,
    /// The system's id (`-` when it has none).
    pub id: String,
    /// The kind.
    pub kind: String,
}

/// A checked scenario, ready to build.
pub struct Plan {
    /// The scenario as parsed.
    pub scenario: Scenario,
    /// The output folder.
    pub out_dir: PathBuf,
    /// Plugins in build order: the DEM base, then the systems in list order, then `thermo`.
    pub plugins: Vec<Arc<dyn SimPlugin>>,
    /// The ordered schedule.
    pub schedule: Vec<ScheduleEntry>,
    /// The stages, resolved.
    pub stages: Vec<Resolved>,
    /// Group names (`Group(k)` is `groups[k - 1]`).
    pub groups: Vec<String>,
    /// The domain.
    pub domain: Domain,
}

/// The systems every scenario has, with the phases they run in.
const BASE: &[(StepSystems, &str, &str)] = &[
    (StepSystems::InitialIntegrate, "dem", "InitialIntegrate"),
    (StepSystems::PostIntegrate, "dem", "PeriodicWrap"),
    (StepSystems::PostIntegrate, "dem", "MoveWalls"),
    (StepSystems::Neighbor, "dem", "Pour"),
    (StepSystems::FinalIntegrate, "dem", "FinalIntegrate"),
];

const PHASES: [StepSystems; 10] = [
    StepSystems::First,
    StepSystems::InitialIntegrate,
    StepSystems::PostIntegrate,
    StepSystems::Neighbor,
    StepSystems::Force,
    StepSystems::PostForce,
    StepSystems::FinalIntegrate,
    StepSystems::Measure,
    StepSystems::Output,
    StepSystems::Last,
];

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
    let mut cx = Context {
        base_dir: base_dir.to_path_buf(),
        out_dir: out_dir.to_path_buf(),
        domain,
        materials: Materials::default(),
        groups: Vec::new(),
        domain_ok: true,
        euler_systems: Vec::new(),
        references: Vec::new(),
        outputs: Vec::new(),
        ids: Vec::new(),
        problems: Vec::new(),
    };
    if s.name.is_empty() || s.name.contains(['/', '\\']) || s.name.starts_with('.') {
        cx.problem(
            "name",
            "must be a plain, non-empty file name (it names the output folder)",
        );
    }
    if !(s.dt.is_finite() && s.dt > 0.0) {
        cx.problem("dt", format!("must be > 0 s, got {}", s.dt));
    }
    let l = domain.length();
    cx.domain_ok = domain.lo.is_finite() && domain.hi.is_finite() && l.min_element() > 0.0;
    if !cx.domain_ok {
        cx.problem("domain.hi", "must exceed `domain.lo` on every axis (m)");
    }
    if s.thermo_every == 0 {
        cx.problem("thermo_every", "must be >= 1 step");
    }
    for (name, m) in &s.materials.0 {
        // Registered even when invalid, so that references to it do not cascade into errors.
        cx.check(m.validate(name));
        cx.materials.add(name, m.clone());
    }
    let walls = compile_walls(&s.walls, &mut cx);
    let insert: Vec<Insert> = s
        .insert
        .iter()
        .enumerate()
        .filter_map(|(k, i)| compile_insert(k, i, &mut cx))
        .collect();
    let mut plugins: Vec<Arc<dyn SimPlugin>> = Vec::new();
    let mut schedule: Vec<ScheduleEntry> = BASE
        .iter()
        .map(|(phase, id, kind)| ScheduleEntry {
            phase: *phase,
            id: (*id).into(),
            kind: (*kind).into(),
        })
        .collect();
    let mut systems = Vec::new();
    for (k, def) in s.systems.iter().enumerate() {
        let at = format!("systems[{k}]");
        let spec = def.spec();
        if let Some(id) = spec.id() {
            cx.claim_id(&at, id);
        }
        for phase in spec.phases() {
            schedule.push(ScheduleEntry {
                phase: *phase,
                id: spec.id().unwrap_or("-").into(),
                kind: def.kind().into(),
            });
        }
        if let Some(p) = spec.plugin(&at, &mut cx) {
            systems.push(p);
        }
    }
    schedule.push(ScheduleEntry {
        phase: StepSystems::Output,
        id: "thermo".into(),
        kind: "Thermo".into(),
    });
    schedule.sort_by_key(|e| PHASES.iter().position(|p| *p == e.phase));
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
                    Resolved::Run(_) => {}
                }
                stages.push(r);
            }
            Err((key, msg)) => cx.problem(format!("stages[{k}].{key}"), msg),
        }
    }
    cx.check_references();
    if s.stages.is_empty() {
        cx.problem(
            "stages",
            "give at least one stage, e.g. `[Run(steps: 1000)]`",
        );
    }
    if !cx.problems.is_empty() {
        return Err(cx.problems);
    }
    plugins.push(Arc::new(DemPlugin {
        materials: cx.materials.clone(),
        walls,
        insert,
    }));
    plugins.extend(systems);
    plugins.push(Arc::new(ThermoPlugin {
        every: s.thermo_every,
        path: out_dir.join("thermo.csv"),
    }));
    Ok(Plan {
        out_dir: out_dir.to_path_buf(),
        plugins,
        schedule,
        stages,
        groups: cx.groups,
        domain,
        scenario,
    })
}

fn compile_walls(defs: &[WallDef], cx: &mut Context) -> Vec<Wall> {
    let mut out = Vec::new();
    for (k, def) in defs.iter().enumerate() {
        let at = format!("walls[{k}]");
        let (id, material, velocity, angular_velocity) = match def {
            WallDef::Plane {
                id,
                material,
                velocity,
                angular_velocity,
                ..
            }
            | WallDef::Box {
                id,
                material,
                velocity,
                angular_velocity,
                ..
            }
            | WallDef::Cylinder {
                id,
                material,
                velocity,
                angular_velocity,
                ..
            } => (id, material, *velocity, *angular_velocity),
        };
        cx.claim_id(&at, id);
        let Some(mat) = cx.material(&format!("{at}.material"), material) else {
            continue;
        };
        let walls = match def {
            WallDef::Plane { point, normal, .. } => {
                if !(normal.is_finite() && normal.length() > 0.0) {
                    cx.problem(format!("{at}.normal"), "must be a finite non-zero vector");
                    continue;
                }
                vec![Wall::plane(id, *point, *normal, mat)]
            }
            WallDef::Box { lo, hi, .. } => {
                if !(lo.is_finite() && hi.is_finite() && (*hi - *lo).min_element() > 0.0) {
                    cx.problem(format!("{at}.hi"), "must exceed `lo` on every axis (m)");
                    continue;
                }
                Wall::cuboid(id, *lo, *hi, mat)
            }
            WallDef::Cylinder {
                axis,
                center,
                radius,
                inside,
                ..
            } => {
                let mut c = DVec3::ZERO;
                let (a, b) = match axis.index() {
                    0 => (1, 2),
                    1 => (0, 2),
                    _ => (0, 1),
                };
                c[a] = center.0;
                c[b] = center.1;
                vec![Wall::cylinder(id, *axis, c, *radius, *inside, mat)]
            }
        };
        for w in walls {
            let w = w.moving(velocity).rotating(angular_velocity);
            let remap = |e: SimError| match e {
                SimError::Config { field, message } => SimError::Config {
                    field: field.replacen(&format!("walls.{}", w.id), &at, 1),
                    message,
                },
                e => e,
            };
            if cx.check(w.validate().map_err(remap)).is_some() {
                out.push(w);
            }
        }
    }
    out
}

pub(crate) fn region(def: &RegionDef) -> Region {
    match *def {
        RegionDef::Box { lo, hi } => Region::Box { lo, hi },
        RegionDef::Cylinder {
            axis,
            center,
            radius,
            lo,
            hi,
        } => Region::Cylinder {
            axis,
            center,
            radius,
            lo,
            hi,
        },
        RegionDef::Sphere { center, radius } => Region::Sphere { center, radius },
    }
}

fn radius(def: &RadiusDef) -> RadiusDistribution {
    match def {
        RadiusDef::Constant(r) => RadiusDistribution::Constant(*r),
        RadiusDef::Uniform(lo, hi) => RadiusDistribution::Uniform(*lo, *hi),
        RadiusDef::Normal(mean, sd, lo, hi) => RadiusDistribution::Normal {
            mean: *mean,
            sd: *sd,
            lo: *lo,
            hi: *hi,
        },
        RadiusDef::Discrete(list) => RadiusDistribution::Discrete(list.clone()),
    }
}

/// Checks that `region` lies inside the domain (to a relative 1e-9 of its size).
fn check_inside(at: &str, region: &Region, cx: &mut Context) -> bool {
    if !cx.domain_ok {
        return true;
    }
    let (lo, hi) = region.bounds();
    let d = cx.domain;
    let tol = 1e-9 * d.length().max_element();
    let inside = (0..3).all(|a| lo[a] >= d.lo[a] - tol && hi[a] <= d.hi[a] + tol);
    if !inside && lo.is_finite() && hi.is_finite() {
        cx.problem(
            format!("{at}.region"),
            format!(
                "reaches outside the domain: region spans {:?}..{:?} m, domain {:?}..{:?} m",
                lo.to_array(),
                hi.to_array(),
                d.lo.to_array(),
                d.hi.to_array()
            ),
        );
    }
    inside
}

fn compile_insert(k: usize, def: &InsertDef, cx: &mut Context) -> Option<Insert> {
    let at = format!("insert[{k}]");
    let insert = match def {
        InsertDef::Pack {
            region: r,
            count,
            volume_fraction,
            radius: rad,
            material,
            group,
            velocity,
            max_attempts,
        } => {
            let material = cx.material(&format!("{at}.material"), material)?;
            let mut template = Template::new(radius(rad), material);
            template.group = cx.group(group.as_deref());
            template.velocity = *velocity;
            let target = match (count, volume_fraction) {
                (Some(n), None) => PackTarget::Count(*n),
                (None, Some(f)) => PackTarget::VolumeFraction(*f),
                _ => {
                    cx.problem(
                        at.clone(),
                        "give exactly one of `count` or `volume_fraction`",
                    );
                    return None;
                }
            };
            Insert::Pack {
                region: region(r),
                target,
                template,
                max_attempts: *max_attempts,
            }
        }
        InsertDef::Lattice {
            region: r,
            spacing,
            radius: rad,
            material,
            group,
            velocity,
        } => {
            let material = cx.material(&format!("{at}.material"), material)?;
            let mut template = Template::new(radius(rad), material);
            template.group = cx.group(group.as_deref());
            template.velocity = *velocity;
            Insert::Lattice {
                region: region(r),
                spacing: *spacing,
                template,
            }
        }
        InsertDef::Pour {
            region: r,
            rate,
            until,
            radius: rad,
            material,
            group,
            velocity,
        } => {
            let material = cx.material(&format!("{at}.material"), material)?;
            let mut template = Template::new(radius(rad), material);
            template.group = cx.group(group.as_deref());
            template.velocity = *velocity;
            Insert::Pour {
                region: region(r),
                rate: *rate,
                until: *until,
                template,
            }
        }
        InsertDef::FromFile {
            path,
            material,
            group,
        } => {
            let material = cx.material(&format!("{at}.material"), material)?;
            let group = cx.group(group.as_deref());
            let file = cx.base_dir.join(path);
            let list =
                from_file::read_particles(&file, &format!("{at}.path"), material, group, cx)?;
            Insert::Particles(list)
        }
    };
    cx.check(insert.validate(k, &cx.materials))?;
    if let Insert::Pack { region, .. }
    | Insert::Lattice { region, .. }
    | Insert::Pour { region, .. } = &insert
        && !check_inside(&at, region, cx)
    {
        return None;
    }
    if let Insert::Pack {
        region,
        target: PackTarget::Count(n),
        template,
        ..
    } = &insert
    {
        let fraction = *n as f64 * template.radius.mean_volume() / region.volume();
        if fraction > 0.6 {
            cx.problem(
                format!("{at}.count"),
                format!(
                    "{n} particles cannot fit: they would fill a volume fraction {fraction:.3} of the region, above the random close packing limit (about 0.64; random insertion jams near 0.35)"
                ),
            );
            return None;
        }
    }
    Some(insert)
}
