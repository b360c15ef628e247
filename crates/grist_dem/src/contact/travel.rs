//! The per-particle components beyond the DEM's own that travel with a particle when it
//! moves to another process at a rebuild of a decomposed run (issue 19): a plugin that keeps
//! state on each particle (a correlated walk's fluctuation) registers how to write it into
//! the migrant's words and read it back, so that the particle arrives whole.

use bevy_ecs::prelude::*;

/// How one component travels: a fixed number of words per particle.
#[derive(Clone, Copy, Debug)]
pub struct Traveller {
    /// A name, so that a kind is registered once however many plugins need it.
    pub name: &'static str,
    /// Words per particle.
    pub words: usize,
    /// Appends exactly `words` words for the particle (whether or not it has the component).
    pub write: fn(&EntityRef, &mut Vec<u64>),
    /// Gives the arrived particle the component its `words` words describe, if any.
    pub read: fn(&mut EntityWorldMut, &[u64]),
}

/// The travellers of this run, in registration order (a resource; absent when none).
#[derive(Resource, Clone, Debug, Default)]
pub struct Travelling(pub Vec<Traveller>);

impl Travelling {
    /// Registers `t` in `world`, once per name.
    pub fn register(world: &mut World, t: Traveller) {
        let mut all = world.get_resource_or_init::<Travelling>();
        if all.0.iter().all(|k| k.name != t.name) {
            all.0.push(t);
        }
    }

    /// Words per particle of all the travellers.
    pub fn words(&self) -> usize {
        self.0.iter().map(|t| t.words).sum()
    }

    /// Appends every traveller's words for the particle `e`.
    pub fn write(&self, e: &EntityRef, words: &mut Vec<u64>) {
        for t in &self.0 {
            let before = words.len();
            (t.write)(e, words);
            debug_assert_eq!(words.len() - before, t.words, "traveller {}", t.name);
        }
    }

    /// Gives the arrived particle `e` every traveller's component from `words`.
    pub fn read(&self, e: &mut EntityWorldMut, words: &[u64]) {
        let mut at = 0;
        for t in &self.0 {
            (t.read)(e, &words[at..at + t.words]);
            at += t.words;
        }
    }
}
