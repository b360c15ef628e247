//! Restart files of a decomposed run, on any number of processes (issue 19, item 6).
//!
//! A restart file holds the contact working set one process holding the whole bed would
//! have: [`whole_state`] gathers every process's owned particles (their positions at the last
//! build, their state now, their wall histories) and the histories of their pairs, and
//! rebuilds the whole bed's list from the positions of the last build, which gives the slots
//! and pairs of that build. A run of one process resumes from it as from its own file.
//!
//! A decomposed run resumes from it with [`localize`]: after the restore every process holds
//! every particle and the whole set, and keeps what it would hold had it never stopped: the
//! particles whose centres lay in its brick at the last build, ghosts of those within range
//! of it, its list built from the positions of that build, the histories of the whole set.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{Domain, ParticleId, SimError, Threads, bricks::Bricks, ranks::Ranks};

use super::neighbor::{Frame, Gathered, rebuild_in, rebuild_with_ghosts};
use super::ranked::{Halo, bytes_of, push_vec3s, vec3};
use super::{ContactConfig, ContactSlot, ContactState};
use grist_core::ranks::words_of;

/// Words of one owned slot before its wall row: id, position at the build, position,
/// velocity, angular velocity, radius, mass, material, builds.
const SLOT: usize = 17;

/// The whole bed's contact state, from every process's owned slots and their pairs (a
/// collective; every process gets it).
pub(crate) fn whole_state(
    state: &ContactState,
    ranks: &Ranks,
    domain: &Domain,
    skin: f64,
    threads: Threads,
) -> Result<ContactState, SimError> {
    let nw = state.n_walls;
    let owned = |s: usize| !state.is_ghost(s);
    let mut words = Vec::new();
    let slots: Vec<usize> = (0..state.len()).filter(|&s| owned(s)).collect();
    words.push(slots.len() as u64);
    for &s in &slots {
        let b = &state.bodies[s];
        words.push(state.ids[s]);
        push_vec3s(&mut words, &[state.x_build[s], b.x, b.v, b.w]);
        words.extend([b.r.to_bits(), b.m.to_bits(), u64::from(b.mat), state.builds]);
        push_vec3s(&mut words, &state.wall_shear[s * nw..(s + 1) * nw]);
    }
    for (i, j, k) in state.pairs().filter(|&(i, j, _)| owned(i) || owned(j)) {
        words.extend([state.ids[i], state.ids[j]]);
        push_vec3s(&mut words, &[state.shear[k]]);
    }
    let mut rows = Vec::new();
    let mut now = Vec::new();
    let mut walls: HashMap<u64, Vec<DVec3>> = HashMap::new();
    let mut pairs: HashMap<(u64, u64), DVec3> = HashMap::new();
    let mut builds = 0;
    for bytes in ranks.all_gather(&bytes_of(&words)) {
        let w = words_of(&bytes);
        let n = w[0] as usize;
        let width = SLOT + 3 * nw;
        for r in w[1..1 + n * width].chunks_exact(width) {
            rows.push(Gathered {
                entity: Entity::PLACEHOLDER,
                id: r[0],
                x: vec3(&r[1..4]),
                v: vec3(&r[7..10]),
                w: vec3(&r[10..13]),
                r: f64::from_bits(r[13]),
                m: f64::from_bits(r[14]),
                mat: r[15] as u16,
                old_slot: u32::MAX,
            });
            now.push((r[0], vec3(&r[4..7])));
            builds = builds.max(r[16]);
            walls.insert(r[0], r[SLOT..].chunks_exact(3).map(vec3).collect());
        }
        for p in w[1 + n * width..].chunks_exact(5) {
            pairs.insert((p[0], p[1]), vec3(&p[2..5]));
        }
    }
    let mut whole = ContactState::default();
    rebuild_in(
        &mut whole,
        &rows,
        domain,
        skin,
        nw,
        threads,
        Frame::of(&rows, domain),
    )?;
    let now: HashMap<u64, DVec3> = now.into_iter().collect();
    take_histories(&mut whole, &pairs, &walls);
    for s in 0..whole.len() {
        whole.bodies[s].x = now[&whole.ids[s]];
    }
    whole.builds = builds;
    Ok(whole)
}

/// Sets every pair history of `state` from `pairs` (by ids, either orientation; zero when
/// absent) and every wall row from `walls` (by id).
fn take_histories(
    state: &mut ContactState,
    pairs: &HashMap<(u64, u64), DVec3>,
    walls: &HashMap<u64, Vec<DVec3>>,
) {
    let listed: Vec<(usize, usize, usize)> = state.pairs().collect();
    for (i, j, k) in listed {
        let (a, b) = (state.ids[i], state.ids[j]);
        state.shear[k] = match (pairs.get(&(a, b)), pairs.get(&(b, a))) {
            (Some(h), _) => *h,
            (None, Some(h)) => -*h,
            (None, None) => DVec3::ZERO,
        };
    }
    let nw = state.n_walls;
    for s in 0..state.len() {
        if let Some(row) = walls.get(&state.ids[s]).filter(|r| r.len() == nw) {
            state.wall_shear[s * nw..(s + 1) * nw].copy_from_slice(row);
        }
    }
}

/// After a restore into a decomposed run (every process holds every particle and the whole
/// bed's set): keeps this process's particles and ghosts as of the last build, with their
/// histories, and the exchange lists, without a build the uninterrupted run did not have.
pub(crate) fn localize(world: &mut World, ranks: &Ranks, bricks: Bricks) -> Result<(), SimError> {
    let whole = world.resource::<ContactState>().clone();
    let domain = *world.resource::<Domain>();
    let skin = world.resource::<ContactConfig>().skin;
    let threads = *world.resource::<Threads>();
    let me = ranks.rank();
    let all: Vec<Gathered> = (0..whole.len())
        .map(|s| {
            let b = &whole.bodies[s];
            Gathered {
                entity: Entity::PLACEHOLDER,
                id: whole.ids[s],
                x: whole.x_build[s],
                v: b.v,
                w: b.w,
                r: b.r,
                m: b.m,
                mat: b.mat,
                old_slot: u32::MAX,
            }
        })
        .collect();
    let frame = Frame::of(&all, &domain);
    let range = 2.0 * frame.r_max() + skin;
    bricks.check_range(range, "--procs")?;
    let owner: Vec<usize> = all.iter().map(|g| bricks.owner(g.x)).collect();
    let mut entity_of: HashMap<u64, Entity> = HashMap::new();
    let mut q = world.query::<(Entity, &ParticleId)>();
    for (e, id) in q.iter(world) {
        entity_of.insert(id.0, e);
    }
    // Held: owned first (by id), then ghosts by owner and id, the order of the exchange.
    let mut order: Vec<usize> = (0..all.len()).collect();
    order.sort_unstable_by_key(|&s| (owner[s] != me, owner[s], all[s].id));
    let mut to = Vec::new();
    let mut rows = Vec::new();
    let mut sends: Vec<Vec<(u64, usize)>> = vec![Vec::new(); ranks.size()];
    let mut from: Vec<Vec<usize>> = vec![Vec::new(); ranks.size()];
    for &s in &order {
        bricks.ghost_ranks(all[s].x, range, &mut to);
        let mut g = all[s];
        if owner[s] == me {
            g.entity = entity_of[&g.id];
            for &r in &to {
                sends[r].push((g.id, rows.len()));
            }
        } else if to.contains(&me) {
            if let Some(e) = entity_of.get(&g.id) {
                world.despawn(*e);
            }
            from[owner[s]].push(rows.len());
        } else {
            if let Some(e) = entity_of.get(&g.id) {
                world.despawn(*e);
            }
            continue;
        }
        rows.push(g);
    }
    let mut state = ContactState::default();
    let ghost: Vec<bool> = rows
        .iter()
        .map(|g| g.entity == Entity::PLACEHOLDER)
        .collect();
    let slots = rebuild_with_ghosts(
        &mut state,
        &rows,
        &ghost,
        &domain,
        skin,
        whole.n_walls,
        threads,
        frame,
    )?;
    let (pairs, walls) = histories_of(&whole);
    take_histories(&mut state, &pairs, &walls);
    let now: HashMap<u64, (DVec3, DVec3, DVec3)> = (0..whole.len())
        .map(|s| {
            let b = &whole.bodies[s];
            (whole.ids[s], (b.x, b.v, b.w))
        })
        .collect();
    for s in 0..state.len() {
        let b = &mut state.bodies[s];
        (b.x, b.v, b.w) = now[&state.ids[s]];
    }
    for (k, g) in rows.iter().enumerate() {
        if g.entity != Entity::PLACEHOLDER {
            world.entity_mut(g.entity).insert(ContactSlot(slots[k]));
        }
    }
    state.builds = whole.builds;
    let mut owned: Vec<u64> = rows
        .iter()
        .filter(|g| g.entity != Entity::PLACEHOLDER)
        .map(|g| g.id)
        .collect();
    owned.sort_unstable();
    let halo = Halo::restored(
        bricks,
        sends
            .iter()
            .map(|v| v.iter().map(|&(_, k)| slots[k]).collect())
            .collect(),
        from.iter()
            .map(|v| v.iter().map(|&k| slots[k]).collect())
            .collect(),
        owned,
    );
    world.insert_resource(state);
    world.insert_resource(halo);
    Ok(())
}

/// The pair histories (by ids, from the first slot's side) and wall rows (by id) of `state`.
fn histories_of(state: &ContactState) -> (HashMap<(u64, u64), DVec3>, HashMap<u64, Vec<DVec3>>) {
    let pairs = (state.pairs())
        .map(|(i, j, k)| ((state.ids[i], state.ids[j]), state.shear[k]))
        .collect();
    let nw = state.n_walls;
    let walls = (0..state.len())
        .map(|s| {
            (
                state.ids[s],
                state.wall_shear[s * nw..(s + 1) * nw].to_vec(),
            )
        })
        .collect();
    (pairs, walls)
}
