//! The system kinds a scenario's `systems: [...]` list may hold. Each kind is a keyword struct
//! that validates itself and becomes one plugin; adding a kind means adding one line to
//! `system_kinds!` and one [`SystemKind`] implementation.

use std::sync::Arc;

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

use crate::compile::Context;

/// What every system kind provides.
pub trait SystemKind {
    /// The entry's `id`, if it has one.
    fn id(&self) -> Option<&str>;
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
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let config = ContactConfig {
            model: self.model,
            skin: self.skin,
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
pub(crate) mod steady;

pub use euler::*;
pub use measure::*;
pub use steady::*;
