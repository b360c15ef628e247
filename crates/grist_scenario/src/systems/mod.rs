//! The bundled system kinds a scenario's `systems: [...]` list may hold. Each kind is a
//! keyword struct that validates itself and becomes one plugin; it is registered by name in
//! [`Kinds::bundled`] (a library user's kind the same way, through [`Kinds::with`]).

use std::{any::Any, fmt, sync::Arc};

use glam::DVec3;
use grist_core::SimPlugin;
use grist_dem::{ContactConfig, ContactModel, ContactPlugin, GravityPlugin};
use grist_euler::{
    CellSize, Deposition, EulerConfig, EulerPlugin, MixingConfig, MixingPlugin, Property,
    SteadyConfig, TemporalConfig, VolumeCorrection,
};
use grist_io::{DumpEulerPlugin, DumpParticlesPlugin, ResidenceConfig, ResidencePlugin};
use grist_steady::{
    AddForceConfig, AddForcePlugin, BoundaryForce, DensityCorrection, OwnAveraging, RandomWalk,
    StateSource, TargetField,
};
use serde::Deserialize;

use crate::{Kinds, compile::Context};

/// What every system kind provides: its keyword struct validates itself and builds its
/// plugin. Register the struct with [`Kinds::with`] to use it from RON; a caller that knows
/// the struct's type gets it back with `(spec as &dyn Any).downcast_ref()`.
pub trait SystemKind: Any + fmt::Debug + Send + Sync {
    /// The entry's `id`, if it has one.
    fn id(&self) -> Option<&str>;
    /// Validates the keywords (problems are reported to `cx` under the path `at`) and returns
    /// the plugin, or `None` when a problem was found.
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>>;
}

/// One entry of `systems: [...]`: its kind's RON name and its keywords.
#[derive(Clone, Debug)]
pub struct SystemDef {
    kind: String,
    def: Arc<dyn SystemKind>,
}

impl SystemDef {
    /// The entry of kind `kind` with the keywords `def`.
    pub fn new(kind: impl Into<String>, def: Arc<dyn SystemKind>) -> Self {
        Self {
            kind: kind.into(),
            def,
        }
    }

    /// The kind's RON name.
    pub fn kind(&self) -> &str {
        &self.kind
    }

    /// The kind's behaviour.
    pub fn spec(&self) -> &dyn SystemKind {
        self.def.as_ref()
    }
}

/// `kinds` with the bundled kinds registered, in the order the reference lists them.
pub(crate) fn bundled(kinds: Kinds) -> Kinds {
    let all = || -> Result<Kinds, crate::kinds::KindError> {
        kinds
            // Uniform gravity (`PostForce`).
            .with::<GravityDef>("Gravity")?
            // Particle-particle and particle-wall contacts (`Neighbor`, `Force`).
            .with::<ContactsDef>("Contacts")?
            // An outlet: deletes the particles that enter a region (`Neighbor`).
            .with::<RemoveDef>("Remove")?
            // The count and the mass of the particles in a region (`Measure`).
            .with::<InventoryDef>("Inventory")?
            // VTK particle dumps with a `.pvd` collection (`Output`).
            .with::<DumpParticlesDef>("DumpParticles")?
            // VTK dumps of the mesh walls with their loads (`Output`).
            .with::<DumpMeshDef>("DumpMesh")?
            // Cell averages (`Measure`).
            .with::<EulerAverageDef>("EulerAverage")?
            // Cell averages and their running time averages (`Measure`).
            .with::<TemporalAverageDef>("TemporalAverage")?
            // Time averages with steady-state detection (`Measure`).
            .with::<SteadyStateDef>("SteadyState")?
            // VTK image-data dumps of an averaging system (`Output`).
            .with::<DumpEulerDef>("DumpEuler")?
            // Steady-state forcing (`PostForce`).
            .with::<AddForceSteadyStateDef>("AddForceSteadyState")?
            // The Lacey mixing index of two groups (`Measure`).
            .with::<MixingDef>("Mixing")?
            // Residence times from an inlet to an outlet region (`Measure`, `Output`).
            .with::<ResidenceDef>("Residence")?
            // A restart file every `every` steps (`Output`).
            .with::<RestartDef>("Restart")
    };
    // The bundled names are distinct identifiers and their types keyword structs (a unit
    // test checks it), so registering them cannot fail.
    all().unwrap_or_else(|e| unreachable!("bundled kinds: {e}"))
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
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let p = GravityPlugin { g: self.g };
        cx.check(p.validate(at))?;
        Some(Arc::new(p))
    }
}

/// `Remove(id [removed], region)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RemoveDef {
    /// Identifier: the prefix of the scalars `<id>.count` and `<id>.mass`. Default `removed`.
    #[serde(default)]
    pub id: Option<String>,
    /// Where particles are deleted: those whose centre enters it.
    pub region: grist_core::Region,
}

impl SystemKind for RemoveDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        cx.check(self.region.validate(&format!("{at}.region")))?;
        Some(Arc::new(grist_dem::RemovePlugin {
            id: self.id.clone().unwrap_or_else(|| "removed".into()),
            region: self.region.clone(),
        }))
    }
}

/// `Inventory(id, region)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InventoryDef {
    /// Identifier: the prefix of the scalars `<id>.count` and `<id>.mass`.
    pub id: String,
    /// The region counted: the particles whose centre lies in it.
    pub region: grist_core::Region,
}

impl SystemKind for InventoryDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        cx.check(self.region.validate(&format!("{at}.region")))?;
        Some(Arc::new(grist_dem::InventoryPlugin {
            id: self.id.clone(),
            region: self.region.clone(),
        }))
    }
}

/// `Contacts(model [HertzMindlin], skin [2e-4], sort_every [1000])`.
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
    /// Steps between looks at the particles' storage order, which is put back into the
    /// neighbour list's order when it has drifted (0: never). Changes no value. Default 1000.
    #[serde(default = "default_sort_every")]
    pub sort_every: u64,
}

fn default_model() -> ContactModel {
    ContactConfig::default().model
}

fn default_skin() -> f64 {
    ContactConfig::default().skin
}

fn default_sort_every() -> u64 {
    ContactConfig::default().sort_every
}

impl SystemKind for ContactsDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let config = ContactConfig {
            model: self.model,
            skin: self.skin,
            sort_every: self.sort_every,
        };
        cx.check(config.validate(at))?;
        if cx.domain_ok {
            cx.check(config.check_periodic_range(at, &cx.domain, cx.max_radius))?;
        }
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

mod euler;
mod measure;
mod output;
pub(crate) mod steady;

pub use euler::*;
pub use measure::*;
pub use output::*;
pub use steady::*;
