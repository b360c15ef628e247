//! State that plugins save in restart files. Each plugin registers, when it builds, how to
//! save, check and restore its own state ([`SaveState`]) under a key (its system's id, or
//! its name for a plugin without one) and a layout version; a restart file holds the clock
//! and the particles, then one versioned section per registered key, in build order.
//!
//! Restoring is in two steps, so that a file that does not fit its scenario changes nothing:
//! [`check_sections`] decodes and checks every section, then [`apply_sections`] applies them
//! in registration order (the DEM core's before the systems that build on it).

use std::any::Any;

use bevy_ecs::{resource::Resource, world::World};
use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::{SimError, Simulation};

/// Present while a simulation that a restart file's state will replace is built and its
/// startup runs ([`crate::SimulationBuilder::resuming`]): startup systems that only create
/// what the restore replaces (the initial insertion of particles) skip their work. Removed
/// once the startup has run.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct Resuming;

/// What a plugin's hook says is wrong with its state: `Err("...".into())`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Unfit(pub String);

impl From<String> for Unfit {
    fn from(m: String) -> Self {
        Self(m)
    }
}

impl From<&str> for Unfit {
    fn from(m: &str) -> Self {
        Self(m.to_owned())
    }
}

/// Why the sections of a restart file cannot be restored into a simulation; nothing was
/// changed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StateError {
    /// A section nobody registered.
    #[error(
        "it holds state of `{key}`, which this scenario does not have (registered: {registered:?})"
    )]
    Unknown {
        /// Its key.
        key: String,
        /// The registered keys.
        registered: Vec<String>,
    },
    /// A registered key without its section.
    #[error("it holds no state of `{key}`")]
    Missing {
        /// The key.
        key: String,
    },
    /// A key with two sections.
    #[error("it holds `{key}` twice")]
    Twice {
        /// The key.
        key: String,
    },
    /// A section of another layout version.
    #[error("its state of `{key}` is of version {found}; this build reads version {reads}")]
    Version {
        /// The key.
        key: String,
        /// The file's version.
        found: u32,
        /// The version the plugin reads.
        reads: u32,
    },
    /// A section that cannot be decoded, or whose plugin refuses it.
    #[error("state of `{key}`: {unfit}")]
    Unfit {
        /// The key.
        key: String,
        /// What is wrong.
        unfit: Unfit,
    },
    /// A particle saved twice.
    #[error("particle {0} is saved twice")]
    DuplicateParticle(u64),
}

/// How one plugin saves and restores its state.
pub trait SaveState: Send + Sync + 'static {
    /// What is saved (serialised as RON, every `f64` exactly).
    type Saved: Serialize + DeserializeOwned + Send + 'static;
    /// The state of `world` to save; an error says why it cannot be.
    fn save(&self, world: &mut World) -> Result<Self::Saved, Unfit>;
    /// Whether `saved` fits `world` (built from the same scenario): sizes, ranges. Nothing
    /// may be changed here.
    fn check(&self, _world: &mut World, _saved: &Self::Saved) -> Result<(), Unfit> {
        Ok(())
    }
    /// Sets `world` to `saved` (already checked).
    fn restore(&self, world: &mut World, saved: Self::Saved) -> Result<(), SimError>;
}

/// One section of a restart file: what the plugin registered under `key` saved.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Section {
    /// The key it was registered under.
    pub key: String,
    /// Its layout version.
    pub version: u32,
    /// Its content, RON text (a string in the file: reading the file only unescapes it, and
    /// the plugin's type is parsed from it once).
    pub data: String,
}

/// A [`SaveState`] with the type of its content erased.
trait Hooks: Send + Sync {
    fn save(&self, world: &mut World) -> Result<String, Unfit>;
    fn decode(&self, world: &mut World, data: &str) -> Result<Box<dyn Any + Send>, Unfit>;
    fn apply(&self, world: &mut World, decoded: Box<dyn Any + Send>) -> Result<(), SimError>;
}

impl<S: SaveState> Hooks for S {
    fn save(&self, world: &mut World) -> Result<String, Unfit> {
        ron::to_string(&SaveState::save(self, world)?).map_err(|e| Unfit(e.to_string()))
    }

    fn decode(&self, world: &mut World, data: &str) -> Result<Box<dyn Any + Send>, Unfit> {
        let saved: S::Saved = ron::from_str(data).map_err(|e| Unfit(format!("corrupt ({e})")))?;
        self.check(world, &saved)?;
        Ok(Box::new(saved))
    }

    fn apply(&self, world: &mut World, decoded: Box<dyn Any + Send>) -> Result<(), SimError> {
        match decoded.downcast::<S::Saved>() {
            Ok(saved) => self.restore(world, *saved),
            Err(_) => Err(SimError::config(
                "restart",
                "a section decoded as another type",
            )),
        }
    }
}

struct Entry {
    key: String,
    version: u32,
    hooks: Box<dyn Hooks>,
}

/// Every plugin's [`SaveState`], by key, in registration order.
#[derive(Resource, Default)]
pub struct StateRegistry {
    entries: Vec<Entry>,
}

impl StateRegistry {
    /// Registers `state` under `key` with layout `version`; a key registered twice is a
    /// configuration error naming it.
    pub fn register(
        &mut self,
        key: impl Into<String>,
        version: u32,
        state: impl SaveState,
    ) -> Result<(), SimError> {
        let key = key.into();
        if self.entries.iter().any(|e| e.key == key) {
            return Err(SimError::config(
                key.clone(),
                format!("saved state `{key}` is registered twice: each system needs its own id"),
            ));
        }
        self.entries.push(Entry {
            key,
            version,
            hooks: Box::new(state),
        });
        Ok(())
    }

    /// Registers `state` under `key` unless the key is taken: the one section that several
    /// systems share (the particles' walk fluctuations, the output bookkeeping).
    pub fn register_once(&mut self, key: &str, version: u32, state: impl SaveState) {
        if self.entries.iter().all(|e| e.key != key) {
            // The key is free, so this cannot be refused.
            let _ = self.register(key, version, state);
        }
    }

    /// The registered keys, in order.
    pub fn keys(&self) -> Vec<&str> {
        self.entries.iter().map(|e| e.key.as_str()).collect()
    }
}

impl Simulation {
    /// Registers `state` under `key` (the system's id) with layout `version`, so that a
    /// restart file saves it and a resumed run restores it.
    pub fn save_state(
        &mut self,
        key: impl Into<String>,
        version: u32,
        state: impl SaveState,
    ) -> Result<(), SimError> {
        self.world_mut()
            .get_resource_or_init::<StateRegistry>()
            .register(key, version, state)
    }
}

/// Every registered section of `world`, in registration order.
pub fn save_sections(world: &mut World) -> Result<Vec<Section>, SimError> {
    with_registry(world, |world, reg| {
        reg.entries
            .iter()
            .map(|e| {
                let data = e.hooks.save(world).map_err(|m| SimError::Output {
                    path: "restart".into(),
                    message: format!("cannot encode the state of `{}`: {m}", e.key),
                })?;
                Ok(Section {
                    key: e.key.clone(),
                    version: e.version,
                    data,
                })
            })
            .collect()
    })
}

/// The sections of a restart file, decoded and checked, ready for [`apply_sections`].
pub struct Restored(Vec<Box<dyn Any + Send>>);

/// Decodes and checks `sections` against the registry of `world`: each registered key has
/// exactly one section of its version, and no section is left over. Nothing is changed.
pub fn check_sections(world: &mut World, sections: &[Section]) -> Result<Restored, StateError> {
    with_registry(world, |world, reg| {
        if let Some(s) = sections
            .iter()
            .find(|s| reg.entries.iter().all(|e| e.key != s.key))
        {
            return Err(StateError::Unknown {
                key: s.key.clone(),
                registered: reg.keys().into_iter().map(String::from).collect(),
            });
        }
        let mut decoded = Vec::with_capacity(reg.entries.len());
        for e in &reg.entries {
            let key = || e.key.clone();
            let mut found = sections.iter().filter(|s| s.key == e.key);
            let s = match (found.next(), found.next()) {
                (Some(s), None) => s,
                (None, _) => return Err(StateError::Missing { key: key() }),
                (Some(_), Some(_)) => return Err(StateError::Twice { key: key() }),
            };
            if s.version != e.version {
                return Err(StateError::Version {
                    key: key(),
                    found: s.version,
                    reads: e.version,
                });
            }
            let d = e
                .hooks
                .decode(world, &s.data)
                .map_err(|unfit| StateError::Unfit { key: key(), unfit })?;
            decoded.push(d);
        }
        Ok(Restored(decoded))
    })
}

/// Applies `restored` (from [`check_sections`] on this world) in registration order.
pub fn apply_sections(world: &mut World, restored: Restored) -> Result<(), SimError> {
    with_registry(world, |world, reg| {
        if restored.0.len() != reg.entries.len() {
            return Err(SimError::config("restart", "sections of another scenario"));
        }
        for (e, d) in reg.entries.iter().zip(restored.0) {
            e.hooks.apply(world, d)?;
        }
        Ok(())
    })
}

/// Runs `f` with the registry taken out of `world` (an empty one when there is none).
fn with_registry<T>(world: &mut World, f: impl FnOnce(&mut World, &StateRegistry) -> T) -> T {
    let reg = world.remove_resource::<StateRegistry>().unwrap_or_default();
    let out = f(world, &reg);
    world.insert_resource(reg);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A counter saved as its value.
    #[derive(Resource, Default, Clone, Copy)]
    struct Counter(u64);

    struct CounterState;

    impl SaveState for CounterState {
        type Saved = u64;
        fn save(&self, world: &mut World) -> Result<u64, Unfit> {
            Ok(world.resource::<Counter>().0)
        }
        fn check(&self, _: &mut World, saved: &u64) -> Result<(), Unfit> {
            (*saved < 1000).then_some(()).ok_or("too large".into())
        }
        fn restore(&self, world: &mut World, saved: u64) -> Result<(), SimError> {
            world.resource_mut::<Counter>().0 = saved;
            Ok(())
        }
    }

    fn world(value: u64) -> World {
        let mut w = World::new();
        w.insert_resource(Counter(value));
        let mut reg = StateRegistry::default();
        reg.register("counter", 1, CounterState).unwrap();
        w.insert_resource(reg);
        w
    }

    #[test]
    fn a_section_round_trips() {
        let saved = save_sections(&mut world(7)).unwrap();
        assert_eq!(saved.len(), 1);
        assert_eq!(saved[0].data, "7");
        let mut other = world(0);
        let r = check_sections(&mut other, &saved).unwrap();
        apply_sections(&mut other, r).unwrap();
        assert_eq!(other.resource::<Counter>().0, 7);
    }

    #[test]
    fn a_wrong_section_is_refused_before_anything_changes() {
        let mut w = world(3);
        let mut saved = save_sections(&mut world(7)).unwrap();
        let mut refusal = |saved: &[Section]| check_sections(&mut w, saved).err().unwrap();
        saved[0].version = 2;
        let e = refusal(&saved).to_string();
        assert!(e.contains("version 2; this build reads version 1"), "{e}");
        saved[0].version = 1;
        saved[0].data = "5000".into();
        assert_eq!(refusal(&saved).to_string(), "state of `counter`: too large");
        saved[0].data = "\"seven\"".into();
        assert!(refusal(&saved).to_string().contains("corrupt"));
        saved[0].key = "other".into();
        let e = refusal(&saved).to_string();
        assert!(
            e.contains("`other`, which this scenario does not have"),
            "{e}"
        );
        assert_eq!(
            refusal(&[]),
            StateError::Missing {
                key: "counter".into()
            }
        );
        assert_eq!(w.resource::<Counter>().0, 3);
    }

    #[test]
    fn a_key_is_registered_once() {
        let mut reg = StateRegistry::default();
        reg.register("counter", 1, CounterState).unwrap();
        assert!(reg.register("counter", 1, CounterState).is_err());
    }
}
