//! Pouring at a rate during the run (`Pour`), on one process or many.
//!
//! In a decomposed run every process draws the same particles: the overlap test sees the
//! particles of every process near the region (gathered, one collective on each step that
//! pours), the draws come from the same counter-based stream, and the new particles take the
//! same ids. Each process then spawns the ones whose owner it is (by brick with contacts, by
//! id without), and the neighbour phase that follows takes them in: the particles and their
//! ids are those of the run on one process, whatever the process count.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{CounterRng, Domain, GlobalScalars, RngStream, SimClock, SimSeed, ranks::Ranks};

use super::{
    Insert, Insertions, NextParticleId, Template, Wanted, draw_random, may_touch, particle_rows,
    spawn_particle,
};
use crate::Region;

/// Pours the particles due by now for every `Pour` command (neighbour phase, before the
/// neighbour update).
pub fn pour_particles(world: &mut World) {
    let clock = *world.resource::<SimClock>();
    let seed = world.resource::<SimSeed>().0;
    let commands = world.resource::<Insertions>().commands.len();
    for k in 0..commands {
        // Only a pour that is due is copied out (the list may hold a whole packing).
        let (region, template, wanted, scalar) = {
            let ins = world.resource::<Insertions>();
            let Insert::Pour {
                region,
                rate,
                until,
                template,
            } = &ins.commands[k]
            else {
                continue;
            };
            let due = (rate * clock.time().min(*until)).floor() as u64;
            let done = ins.poured[k];
            if due <= done {
                continue;
            }
            (region.clone(), template.clone(), due - done, ins.scalars[k])
        };
        let mut rng = CounterRng::new(seed, k as u64, clock.step, RngStream::Pour);
        let domain = *world.resource::<Domain>();
        let existing = neighbourhood(world, &domain, &region, &template);
        let want = Wanted {
            count: Some(wanted),
            volume: None,
            max_attempts: 50,
        };
        let (spots, _) = draw_random(existing, &domain, &mut rng, &region, &template, want);
        spawn_poured(world, &template, &spots);
        let total = {
            let mut ins = world.resource_mut::<Insertions>();
            ins.poured[k] += spots.len() as u64;
            ins.poured[k]
        };
        if let Some(h) = scalar {
            world.resource_mut::<GlobalScalars>().set(h, total as f64);
        }
    }
}

/// The particles a pour into `region` must not overlap: this process's, and in a decomposed
/// run every process's that may touch a new one (a collective).
fn neighbourhood(
    world: &mut World,
    domain: &Domain,
    region: &Region,
    template: &Template,
) -> Vec<(DVec3, f64)> {
    let rows = particle_rows(world);
    let Some(ranks) = world.get_resource::<Ranks>() else {
        return rows;
    };
    let near = may_touch(domain, region, template.radius.max());
    let mine: Vec<u64> = (rows.into_iter())
        .filter(|&(x, r)| near(x, r))
        .flat_map(|(x, r)| [x.x, x.y, x.z, r].map(f64::to_bits))
        .collect();
    let f = f64::from_bits;
    (ranks.gather_words(&mine).iter())
        .flat_map(|w| {
            w.chunks_exact(4)
                .map(|c| (DVec3::new(f(c[0]), f(c[1]), f(c[2])), f(c[3])))
        })
        .collect()
}

/// Spawns the poured particles `spots` (centre, radius in m) that this process owns, with
/// the ids that one process gives them (the next ones, in the order of `spots`).
fn spawn_poured(world: &mut World, template: &Template, spots: &[(DVec3, f64)]) {
    let next = world.get_resource_or_init::<NextParticleId>().0;
    for (k, &(x, r)) in spots.iter().enumerate() {
        let id = next + k as u64;
        if crate::contact::ranked::keeps_new(world, x, id) {
            let mut p = template.particle(x, r);
            p.id = Some(id);
            spawn_particle(world, &p);
        }
    }
    world.resource_mut::<NextParticleId>().0 = next + spots.len() as u64;
}
