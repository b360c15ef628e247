//! The system kinds a scenario's `systems: [...]` list may hold. Each kind is a keyword struct
//! that validates itself and becomes one plugin; adding a kind means adding one line to
//! [`system_kinds!`] and one [`SystemKind`] implementation.

use std::sync::Arc;

use glam::DVec3;
use grist_core::{SimPlugin, StepSystems};
use grist_dem::{ContactConfig, ContactModel, ContactPlugin, GravityPlugin};
use grist_euler::{
    CellSize, Deposition, EulerConfig, EulerPlugin, MixingConfig, MixingPlugin, Property,
    SteadyConfig, TemporalConfig, VolumeCorrection,
};
use grist_io::{DumpEulerPlugin, DumpParticlesPlugin, ResidenceConfig, ResidencePlugin};
use grist_steady::{
    AddForceConfig, AddForcePlugin, BoundaryForce, DensityCorrection, OwnAveraging, StateSource,
    TargetField,
};
use serde::Deserialize;

use crate::compile::Context;

/// What every system kind provides.
pub trait SystemKind {
    /// The entry's `id`, if it has one.
    fn id(&self) -> Option<&str>;
    /// The phases of the timestep its systems run in, in timestep order.
    fn phases(&self) -> &'static [StepSystems];
    /// Validates the keywords (problems are reported to `cx` under the path `at`) and returns
    /// the plugin, or `None` when a problem was found.
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>>;
}

macro_rules! system_kinds {
    ($($(#[$doc:meta])* $kind:ident($def:ty)),* $(,)?) => {
        /// One entry of `systems: [...]`.
        #[derive(Clone, Debug, Deserialize, PartialEq)]
        pub enum SystemDef {
            $($(#[$doc])* $kind($def),)*
        }

        impl SystemDef {
            /// The kind's keyword.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(SystemDef::$kind(_) => stringify!($kind),)*
                }
            }

            /// The kind's behaviour.
            pub fn spec(&self) -> &dyn SystemKind {
                match self {
                    $(SystemDef::$kind(d) => d,)*
                }
            }
        }

        /// Every kind's keyword, in declaration order.
        pub const SYSTEM_KINDS: &[&str] = &[$(stringify!($kind)),*];
    };
}

system_kinds! {
    /// Uniform gravity (`PostForce`).
    Gravity(GravityDef),
    /// Particle-particle and particle-wall contacts (`Neighbor`, `Force`).
    Contacts(ContactsDef),
    /// VTK particle dumps with a `.pvd` collection (`Output`).
    DumpParticles(DumpParticlesDef),
    /// Cell averages (`Measure`).
    EulerAverage(EulerAverageDef),
    /// Cell averages and their running time averages (`Measure`).
    TemporalAverage(TemporalAverageDef),
    /// Time averages with steady-state detection (`Measure`).
    SteadyState(SteadyStateDef),
    /// VTK image-data dumps of an averaging system with a `.pvd` collection (`Output`).
    DumpEuler(DumpEulerDef),
    /// Steady-state forcing (`PostForce`).
    AddForceSteadyState(AddForceSteadyStateDef),
    /// The Lacey mixing index of two groups (`Measure`).
    Mixing(MixingDef),
    /// Residence times from an inlet to an outlet region, to a CSV (`Measure`, `Output`).
    Residence(ResidenceDef),
    /// A restart file every `every` steps (`Output`).
    Restart(RestartDef),
}

/// `Gravity(g: (x, y, z))`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GravityDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// Acceleration, m/s².
    pub g: DVec3,
}

impl SystemKind for GravityDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::PostForce]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let p = GravityPlugin { g: self.g };
        cx.check(p.validate(at))?;
        Some(Arc::new(p))
    }
}

/// `Contacts(model [HertzMindlin], skin [2e-4])`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactsDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// `HertzMindlin` or `Hooke(characteristic_velocity: v)`. Default `HertzMindlin`.
    #[serde(default = "default_model")]
    pub model: ContactModel,
    /// Neighbour skin, m (> 0). Default 2e-4.
    #[serde(default = "default_skin")]
    pub skin: f64,
}

fn default_model() -> ContactModel {
    ContactConfig::default().model
}

fn default_skin() -> f64 {
    ContactConfig::default().skin
}

impl SystemKind for ContactsDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Neighbor, StepSystems::Force]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let config = ContactConfig {
            model: self.model,
            skin: self.skin,
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(ContactPlugin(config)))
    }
}

/// `DumpParticles(every, path [particles])`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DumpParticlesDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// Folder (and collection) name below the output folder. Default `particles`.
    #[serde(default = "default_particles_path")]
    pub path: String,
}

fn default_particles_path() -> String {
    "particles".into()
}

impl SystemKind for DumpParticlesDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Output]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let p = DumpParticlesPlugin {
            every: self.every,
            dir: cx.out_dir.clone(),
            name: self.path.clone(),
        };
        cx.check(p.validate(at))?;
        cx.claim_output(at, &self.path)?;
        Some(Arc::new(p))
    }
}

/// Defines a keyword struct with the Euler keywords shared by the averaging kinds
/// (`id, nevery, cell_size_relative | cell_size_absolute, region, properties, deposition,
/// cell_volume_correction`) plus the kind's own.
macro_rules! euler_keywords {
    ($(#[$doc:meta])* $name:ident { $($(#[$fdoc:meta])* $field:ident: $ty:ty $(= $default:literal)?),* $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Debug, Deserialize, PartialEq)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            /// Identifier (names the output and the global scalars `<id>.<name>`).
            pub id: String,
            /// Interval, steps (≥ 1).
            pub nevery: u64,
            /// Cell edge as a multiple of the largest particle diameter (exactly one of the two
            /// cell sizes).
            #[serde(default)]
            pub cell_size_relative: Option<f64>,
            /// Cell edge, m.
            #[serde(default)]
            pub cell_size_absolute: Option<f64>,
            /// Only particles inside count; the grid covers its bounding box. Default: the
            /// domain.
            #[serde(default)]
            pub region: Option<grist_dem::Region>,
            /// What to compute.
            pub properties: Vec<Property>,
            /// `Center` (default) or `Trilinear`.
            #[serde(default)]
            pub deposition: Deposition,
            /// `Off` (default) or `ByRegion`.
            #[serde(default)]
            pub cell_volume_correction: VolumeCorrection,
            $($(#[$fdoc])* $(#[serde(default = $default)])? pub $field: $ty,)*
        }

        impl $name {
            fn base(&self, at: &str, cx: &mut Context) -> Option<EulerConfig> {
                let cell_size = cell_size(self.cell_size_relative, self.cell_size_absolute, at, cx)?;
                Some(EulerConfig {
                    id: self.id.clone(),
                    nevery: self.nevery,
                    cell_size,
                    region: self.region.clone(),
                    properties: self.properties.clone(),
                    deposition: self.deposition,
                    cell_volume_correction: self.cell_volume_correction,
                    temporal: None,
                    steady: None,
                    display_proposed_values: false,
                })
            }
        }
    };
}

euler_keywords! {
    /// `EulerAverage(...)` (`ave/euler/custom`): cell averages every `nevery` steps.
    EulerAverageDef {}
}

euler_keywords! {
    /// `TemporalAverage(..., weighting_factor, favre)` (`ave/euler/custom/temporal`).
    TemporalAverageDef {
        /// Weight of a new sample, in (0, 1]; the memory is about `nevery/w` steps.
        weighting_factor: f64,
        /// Properties averaged in the Favre sense. Default: `Vel`, `VelMsq`, `Omega` when
        /// present.
        favre: Option<Vec<Property>> = "none",
    }
}

euler_keywords! {
    /// `SteadyState(..., weighting_factor, favre, convergence_ratios, variances, nconverged,
    /// window_size, display_proposed_values)` (`ave/euler/custom/temporal/steadystate`).
    SteadyStateDef {
        /// Weight of a new sample, in (0, 1].
        weighting_factor: f64,
        /// Properties averaged in the Favre sense. Default: `Vel`, `VelMsq`, `Omega`.
        favre: Option<Vec<Property>> = "none",
        /// Per property: the pass ratio an evaluation needs, in (0, 1].
        convergence_ratios: Vec<f64>,
        /// Per property: the allowed deviation `k`, in fluctuation standard deviations.
        variances: Vec<f64>,
        /// Successive successful evaluations to be converged (≥ 1).
        nconverged: u32,
        /// Evaluations the pass ratios are averaged over (≥ 1).
        window_size: usize,
        /// Publish `<id>.<property>.proposed_variance`. Default false.
        display_proposed_values: bool = "no",
    }
}

fn none<T>() -> Option<T> {
    None
}

fn no() -> bool {
    false
}

fn euler_plugin(config: EulerConfig, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
    cx.check(config.validate(at))?;
    let level = if config.steady.is_some() {
        2
    } else {
        config.temporal.is_some() as u8
    };
    cx.euler_systems
        .push((config.id.clone(), level, config.properties.clone()));
    Some(Arc::new(EulerPlugin(config)))
}

impl SystemKind for EulerAverageDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Measure]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let c = self.base(at, cx)?;
        euler_plugin(c, at, cx)
    }
}

impl SystemKind for TemporalAverageDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Measure]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let mut c = self.base(at, cx)?;
        c.temporal = Some(TemporalConfig {
            weighting_factor: self.weighting_factor,
            favre: self.favre.clone(),
        });
        euler_plugin(c, at, cx)
    }
}

impl SystemKind for SteadyStateDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Measure]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let mut c = self.base(at, cx)?;
        c.temporal = Some(TemporalConfig {
            weighting_factor: self.weighting_factor,
            favre: self.favre.clone(),
        });
        c.steady = Some(SteadyConfig {
            convergence_ratios: self.convergence_ratios.clone(),
            variances: self.variances.clone(),
            nconverged: self.nconverged,
            window_size: self.window_size,
        });
        c.display_proposed_values = self.display_proposed_values;
        euler_plugin(c, at, cx)
    }
}

/// `DumpEuler(source: "id", every, path [euler])`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DumpEulerDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// The averaging system to dump.
    pub source: String,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// Folder below the output folder. Default `euler`.
    #[serde(default = "default_euler_path")]
    pub path: String,
}

fn default_euler_path() -> String {
    "euler".into()
}

impl SystemKind for DumpEulerDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Output]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        cx.refer(format!("{at}.source"), &self.source, 0);
        let p = DumpEulerPlugin {
            source: self.source.clone(),
            every: self.every,
            dir: cx.out_dir.clone(),
            name: self.path.clone(),
        };
        cx.check(p.validate(at))?;
        cx.claim_output(at, &format!("{}/{}", self.path, self.source))?;
        Some(Arc::new(p))
    }
}

/// Where `AddForceSteadyState` takes its steady state from.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub enum StateZeroDef {
    /// A `SteadyState` or `TemporalAverage` system of this scenario, by id.
    System(String),
    /// A state file written by `SaveState`, relative to the scenario's folder.
    File(String),
}

/// A switched pair of values, `No | Yes(a, b)`: `force_boundary_vf: Yes(limit, factor)`,
/// `force_density_vf: Yes(diffusivity, time)`.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
pub enum Switch2 {
    /// Off.
    #[default]
    No,
    /// On, with its two values.
    Yes(f64, f64),
}

impl Switch2 {
    /// The two values when on.
    fn values(self) -> Option<(f64, f64)> {
        match self {
            Switch2::No => None,
            Switch2::Yes(a, b) => Some((a, b)),
        }
    }
}

/// `AddForceSteadyState(id, group, region, state_0, force_vel_factor [1.0], random_walk
/// [false], interpolate [false], force_boundary_vf [No])` (`addforce/steadystate`), with the
/// optional own averaging (the reference's "minor feature"): `nevery`, `cell_size_relative` |
/// `cell_size_absolute`, `properties` [`[Vf, Vel]`], `deposition`, `cell_volume_correction`,
/// and its comparison with `state_0`: `convergence_ratios` [0.9 each], `variances` [2.0
/// each], `nconverged` [1], `window_size` [1].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AddForceSteadyStateDef {
    /// Identifier.
    pub id: String,
    /// Only particles of this group. Default: all.
    #[serde(default)]
    pub group: Option<String>,
    /// Only particles inside. Default: everywhere.
    #[serde(default)]
    pub region: Option<grist_dem::Region>,
    /// The steady state.
    pub state_0: StateZeroDef,
    /// Fraction of the velocity error removed per step, in [0, 1]. Default 1.
    #[serde(default = "one")]
    pub force_vel_factor: f64,
    /// Random walk from the stored velocity variance. Default false.
    #[serde(default)]
    pub random_walk: bool,
    /// Trilinear interpolation of the cell fields. Default false.
    #[serde(default)]
    pub interpolate: bool,
    /// The boundary force: `Yes(limit, factor)`, volume fraction limit in [0, 1] and
    /// acceleration in m/s². Default `No`.
    #[serde(default)]
    pub force_boundary_vf: Switch2,
    /// The density correction: `Yes(diffusivity, time)`, m²/s and s (Grist's addition, see
    /// the book). Default `No`.
    #[serde(default)]
    pub force_density_vf: Switch2,
    /// Own averaging interval, steps (≥ 1); the own averaging is off without it.
    #[serde(default)]
    pub nevery: Option<u64>,
    /// Own averaging cell edge as a multiple of the largest diameter.
    #[serde(default)]
    pub cell_size_relative: Option<f64>,
    /// Own averaging cell edge, m.
    #[serde(default)]
    pub cell_size_absolute: Option<f64>,
    /// What the own averaging computes. Default `[Vf, Vel]`.
    #[serde(default)]
    pub properties: Option<Vec<Property>>,
    /// `Center` (default) or `Trilinear`.
    #[serde(default)]
    pub deposition: Deposition,
    /// `Off` (default) or `ByRegion`.
    #[serde(default)]
    pub cell_volume_correction: VolumeCorrection,
    /// Per property: the pass ratio an evaluation needs, in (0, 1]. Default 0.9 each.
    #[serde(default)]
    pub convergence_ratios: Option<Vec<f64>>,
    /// Per property: the allowed deviation from `state_0`'s mean in its σ. Default 2.0 each.
    #[serde(default)]
    pub variances: Option<Vec<f64>>,
    /// Successive passing evaluations for `<id>.converged` (≥ 1). Default 1.
    #[serde(default)]
    pub nconverged: Option<u32>,
    /// Evaluations the pass ratios are averaged over (≥ 1). Default 1.
    #[serde(default)]
    pub window_size: Option<usize>,
}

impl AddForceSteadyStateDef {
    /// The own averaging, `None` without `nevery`; a problem when averaging keywords come
    /// without it.
    fn averaging(&self, at: &str, cx: &mut Context) -> Result<Option<OwnAveraging>, ()> {
        let Some(nevery) = self.nevery else {
            let stray = [
                ("cell_size_relative", self.cell_size_relative.is_some()),
                ("cell_size_absolute", self.cell_size_absolute.is_some()),
                ("properties", self.properties.is_some()),
                ("convergence_ratios", self.convergence_ratios.is_some()),
                ("variances", self.variances.is_some()),
                ("nconverged", self.nconverged.is_some()),
                ("window_size", self.window_size.is_some()),
            ];
            if let Some((key, _)) = stray.iter().find(|(_, given)| *given) {
                cx.problem(
                    format!("{at}.{key}"),
                    "belongs to the own averaging, which needs `nevery`",
                );
                return Err(());
            }
            return Ok(None);
        };
        let cell_size =
            cell_size(self.cell_size_relative, self.cell_size_absolute, at, cx).ok_or(())?;
        let properties = self
            .properties
            .clone()
            .unwrap_or(vec![Property::Vf, Property::Vel]);
        let n = properties.len();
        Ok(Some(OwnAveraging {
            nevery,
            cell_size,
            test: SteadyConfig {
                convergence_ratios: self.convergence_ratios.clone().unwrap_or(vec![0.9; n]),
                variances: self.variances.clone().unwrap_or(vec![2.0; n]),
                nconverged: self.nconverged.unwrap_or(1),
                window_size: self.window_size.unwrap_or(1),
            },
            properties,
            deposition: self.deposition,
            cell_volume_correction: self.cell_volume_correction,
        }))
    }
}

fn one() -> f64 {
    1.0
}

impl SystemKind for AddForceSteadyStateDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        match self.nevery {
            None => &[StepSystems::PostForce],
            Some(_) => &[StepSystems::PostForce, StepSystems::Measure],
        }
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let averaging = self.averaging(at, cx).ok()?;
        let mut needed = vec![Property::Vf, Property::Vel];
        if self.random_walk {
            needed.push(Property::VelMsq);
        }
        let state_0 = match &self.state_0 {
            StateZeroDef::System(id) => {
                cx.refer_with(format!("{at}.state_0"), id, 1, needed);
                StateSource::System(id.clone())
            }
            StateZeroDef::File(path) => {
                let file = cx.base_dir.join(path);
                let state = match grist_io::state::SteadyStateFile::read(&file) {
                    Ok(s) => s,
                    Err(e) => {
                        cx.problem(format!("{at}.state_0"), e.to_string());
                        return None;
                    }
                };
                match TargetField::from_temporal(
                    &state.grid,
                    &state.layout,
                    &state.temporal,
                    self.random_walk,
                ) {
                    Ok(t) => StateSource::Field(Box::new(t)),
                    Err(p) => {
                        cx.problem(
                            format!("{at}.state_0"),
                            format!(
                                "`{}` does not average `{p}` (state_0 needs `Vf` and `Vel`, and `VelMsq` with `random_walk`)",
                                file.display()
                            ),
                        );
                        return None;
                    }
                }
            }
        };
        let group = match &self.group {
            None => None,
            Some(name) => Some(cx.existing_group(&format!("{at}.group"), name)?),
        };
        let config = AddForceConfig {
            id: self.id.clone(),
            group,
            region: self.region.clone(),
            state_0,
            force_vel_factor: self.force_vel_factor,
            random_walk: self.random_walk,
            interpolate: self.interpolate,
            boundary: self
                .force_boundary_vf
                .values()
                .map(|(limit, factor)| BoundaryForce { limit, factor }),
            averaging,
            density: self
                .force_density_vf
                .values()
                .map(|(diffusivity, time)| DensityCorrection { diffusivity, time }),
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(AddForcePlugin(config)))
    }
}

/// `Mixing(id, groups: ["a", "b"], cell_size_relative | cell_size_absolute, region, min_count
/// [10], every)`: the Lacey index of two groups, published as `<id>.lacey`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MixingDef {
    /// Identifier.
    pub id: String,
    /// The two groups, `["a", "b"]`.
    pub groups: Vec<String>,
    /// Sample cell edge as a multiple of the largest particle diameter.
    #[serde(default)]
    pub cell_size_relative: Option<f64>,
    /// Sample cell edge, m.
    #[serde(default)]
    pub cell_size_absolute: Option<f64>,
    /// Only particles inside count; the cells cover its bounding box. Default: the domain.
    #[serde(default)]
    pub region: Option<grist_dem::Region>,
    /// Cells with fewer particles of the two groups are not counted (≥ 2). Default 10.
    #[serde(default = "default_min_count")]
    pub min_count: u32,
    /// Interval, steps (≥ 1).
    pub every: u64,
}

fn default_min_count() -> u32 {
    10
}

impl SystemKind for MixingDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Measure]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let cell_size = cell_size(self.cell_size_relative, self.cell_size_absolute, at, cx)?;
        let [a, b] = self.groups.as_slice() else {
            cx.problem(
                format!("{at}.groups"),
                format!("name exactly two groups, got {}", self.groups.len()),
            );
            return None;
        };
        let a = cx.existing_group(&format!("{at}.groups"), a);
        let b = cx.existing_group(&format!("{at}.groups"), b);
        let config = MixingConfig {
            id: self.id.clone(),
            groups: [a?, b?],
            cell_size,
            region: self.region.clone(),
            min_count: self.min_count,
            every: self.every,
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(MixingPlugin(config)))
    }
}

/// The cell size of `cell_size_relative` or `cell_size_absolute`, exactly one of which must
/// be given.
fn cell_size(
    relative: Option<f64>,
    absolute: Option<f64>,
    at: &str,
    cx: &mut Context,
) -> Option<CellSize> {
    match (relative, absolute) {
        (Some(c), None) => Some(CellSize::Relative(c)),
        (None, Some(h)) => Some(CellSize::Absolute(h)),
        _ => {
            cx.problem(
                at.to_owned(),
                "give exactly one of `cell_size_relative` or `cell_size_absolute`",
            );
            None
        }
    }
}

/// `Residence(id, inlet, outlet, group [all], path ["residence.csv"])`: particles are tagged
/// when first seen in `inlet` and timed when next seen in `outlet`; one CSV row per exit.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ResidenceDef {
    /// Identifier.
    pub id: String,
    /// Where particles are tagged.
    pub inlet: grist_dem::Region,
    /// Where tagged particles are timed.
    pub outlet: grist_dem::Region,
    /// Only particles of this group. Default: all.
    #[serde(default)]
    pub group: Option<String>,
    /// The CSV file's name in the output folder. Default `residence.csv`.
    #[serde(default = "default_residence_path")]
    pub path: String,
}

fn default_residence_path() -> String {
    "residence.csv".into()
}

impl SystemKind for ResidenceDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Measure, StepSystems::Output]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let group = match &self.group {
            None => None,
            Some(name) => Some(cx.existing_group(&format!("{at}.group"), name)?),
        };
        cx.check(grist_io::dump::check_folder_name(at, &self.path))?;
        cx.claim_output(at, &self.path)?;
        let config = ResidenceConfig {
            id: self.id.clone(),
            group,
            inlet: self.inlet.clone(),
            outlet: self.outlet.clone(),
            path: cx.out_dir.join(&self.path),
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(ResidencePlugin(config)))
    }
}

/// `Restart(every, path)`: a restart file at `path` (relative to the output folder) every
/// `every` steps, for `grist resume`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RestartDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The file.
    pub path: String,
}

impl SystemKind for RestartDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn phases(&self) -> &'static [StepSystems] {
        &[StepSystems::Output]
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        if self.every == 0 {
            cx.problem(format!("{at}.every"), "must be >= 1 step");
            return None;
        }
        let path = match crate::stage::inside(&cx.out_dir, &self.path) {
            Ok(p) => p,
            Err((key, message)) => {
                cx.problem(format!("{at}.{key}"), message);
                return None;
            }
        };
        cx.claim_output(at, &self.path)?;
        Some(Arc::new(crate::restart::PeriodicRestart {
            every: self.every,
            path,
        }))
    }
}
