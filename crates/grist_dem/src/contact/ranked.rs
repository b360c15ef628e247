//! The neighbour phase of a run decomposed over processes ([`Ranks`], issue 19): each process
//! owns the particles whose centres lie in its brick and holds ghost copies of the particles
//! of other bricks within the interaction range (the largest contact distance plus the skin).
//!
//! Every step, each process gathers its own particles into their slots and sends the
//! positions and velocities of those that are ghosts elsewhere, in the order fixed at the last
//! build. The processes rebuild together when any of them must (a particle moved half the
//! skin, the count changed). At a rebuild, particles whose centres left the brick move to
//! their new owner with their components and the histories of their contacts
//! (`contact::migrate`), the ghosts are chosen anew, and every process builds its list in the
//! whole bed's frame (`Frame`), so that its slots are in the whole bed's order and each
//! owned particle's forces are summed as one process sums them: the same bits on any number
//! of processes.
//!
//! The messages are little-endian `u64` words (`f64` by their bits), one buffer per rank.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{
    Domain, Force, Group, Mass, Omega, ParticleId, Position, Radius, SimError, SimStatus, Threads,
    Torque, Velocity, bricks::Bricks, ranks::Ranks, ranks::words_of,
};

use super::migrate::{Brought, Owned, PairHistory, export, import};
use super::neighbor::{Frame, Gathered, rebuild_with_ghosts};
use super::travel::Travelling;
use super::{ContactConfig, ContactSlot, ContactState};
use crate::{material::MaterialId, wall::Walls};

mod bricks;
pub(crate) use bricks::RestoredBricks;

/// What a decomposed run's neighbour phase keeps between steps.
#[derive(Resource, Clone, Debug, Default)]
pub struct Halo {
    /// The bricks, once the first build has chosen them.
    bricks: Option<Bricks>,
    /// Per rank, the slots of the owned particles that rank holds ghosts of, in sending order.
    send: Vec<Vec<u32>>,
    /// Per rank, the slots of the ghosts received from it, in receiving order.
    recv: Vec<Vec<u32>>,
    /// The ids this process owned at the last build, sorted.
    owned: Vec<u64>,
    /// Joint rebuilds since the brick boundaries last moved.
    since_balance: u64,
    /// The ghost exchange's buffers, kept between steps: what is sent, what is received.
    out: Vec<u8>,
    got: Vec<u8>,
}

impl Halo {
    /// The halo of a run resumed from a restart file: `bricks`, the slots sent to and
    /// received from each rank, and the owned ids (sorted).
    pub(crate) fn restored(
        bricks: Bricks,
        send: Vec<Vec<u32>>,
        recv: Vec<Vec<u32>>,
        owned: Vec<u64>,
    ) -> Self {
        Self {
            bricks: Some(bricks),
            send,
            recv,
            owned,
            since_balance: 0,
            out: Vec::new(),
            got: Vec::new(),
        }
    }

    /// The number of ghosts this process holds.
    pub fn ghosts(&self) -> usize {
        self.recv.iter().map(Vec::len).sum()
    }

    /// The bricks, once chosen.
    pub fn bricks(&self) -> Option<&Bricks> {
        self.bricks.as_ref()
    }
}

/// The neighbour phase of a decomposed run (an exclusive system, in place of
/// [`super::update_neighbors`]): the ghost exchange every step, migration and a joint rebuild
/// when any process needs one, then the wall reach and the mesh neighbour lists.
pub fn update_neighbors_ranked(world: &mut World) {
    let ranks = world.resource::<Ranks>().clone();
    world.init_resource::<Halo>();
    let mut first = world.resource::<Halo>().bricks.is_none();
    if first && world.resource::<ContactState>().grid.is_some() {
        // A run resumed from a restart file: the whole bed's set, restored on every process.
        let localized = bricks::restored_bricks(world, &ranks)
            .and_then(|b| super::ranked_restart::localize(world, &ranks, b));
        if let Err(e) = localized {
            world.resource_mut::<SimStatus>().fail(e);
            return;
        }
        first = false;
    }
    let local = first || needs_rebuild(world);
    if ranks.any(local) {
        if let Err(e) = rebuild_ranked(world, &ranks, first) {
            world.resource_mut::<SimStatus>().fail(e);
            return;
        }
    } else {
        exchange_ghosts(world, &ranks);
    }
    world.resource_scope(|world, mut state: Mut<ContactState>| {
        let (walls, domain) = (world.resource::<Walls>(), world.resource::<Domain>());
        let skin = world.resource::<ContactConfig>().skin;
        let threads = *world.resource::<Threads>();
        super::wall_lists(&mut state, &walls.0, domain, skin, threads);
    });
}

/// Gathers the owned particles into their slots; whether this process needs a rebuild (the
/// walls or the count changed, or a particle moved more than half the skin).
fn needs_rebuild(world: &mut World) -> bool {
    let skin = world.resource::<ContactConfig>().skin;
    let columns = world.resource::<Walls>().columns();
    let domain = *world.resource::<Domain>();
    let owned = world.resource::<Halo>().owned.len();
    let mut q = world.query::<(&ContactSlot, &Position, &Velocity, &Omega)>();
    world.resource_scope(|world, mut state: Mut<ContactState>| {
        let rows = q.iter(world);
        if columns != state.n_walls || state.grid.is_none() || rows.len() != owned {
            return true;
        }
        super::gather(&mut state, rows, &domain, skin)
    })
}

/// Bytes of one ghost's state in the exchange: position, velocity, angular velocity.
const GHOST_STATE: usize = 9 * 8;

/// Sends the positions and velocities of the owned particles that are ghosts elsewhere and
/// takes those of this process's ghosts, through buffers kept in the [`Halo`]: every process
/// knows from the last build how many it sends to and receives from each rank.
fn exchange_ghosts(world: &mut World, ranks: &Ranks) {
    world.resource_scope(|world, mut halo: Mut<Halo>| {
        let mut state = world.resource_mut::<ContactState>();
        let halo = &mut *halo;
        halo.out.clear();
        for &s in halo.send.iter().flatten() {
            let b = &state.bodies[s as usize];
            for v in [b.x, b.v, b.w] {
                for c in v.to_array() {
                    halo.out.extend_from_slice(&c.to_le_bytes());
                }
            }
        }
        let lengths = |slots: &[Vec<u32>]| -> Vec<usize> {
            slots.iter().map(|s| s.len() * GHOST_STATE).collect()
        };
        let (sent, taken) = (lengths(&halo.send), lengths(&halo.recv));
        halo.got.resize(taken.iter().sum(), 0);
        ranks.exchange(&halo.out, &sent, &mut halo.got, &taken);
        let ghosts = halo.recv.iter().flatten();
        for (&s, bytes) in ghosts.zip(halo.got.chunks_exact(GHOST_STATE)) {
            let c = |k: usize| f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8"));
            let v = |k: usize| DVec3::new(c(k), c(k + 1), c(k + 2));
            let b = &mut state.bodies[s as usize];
            (b.x, b.v, b.w) = (v(0), v(3), v(6));
        }
    });
}

/// A particle's components as they travel to its new owner.
type Migrant = crate::insert::ParticleComponents;

/// Words of one migrant.
const MIGRANT: usize = 20;

/// The joint rebuild: migration, the new ghosts, the build in the whole bed's frame, the
/// brought histories. At the first build every process holds every particle (the insertion
/// made the same ones everywhere) and keeps only its own.
fn rebuild_ranked(world: &mut World, ranks: &Ranks, first: bool) -> Result<(), SimError> {
    let domain = *world.resource::<Domain>();
    if first {
        // Every process holds the whole bed: the same points, the same bricks.
        let skin = world.resource::<ContactConfig>().skin;
        let (points, r_max) = bricks::held_positions(world, &domain);
        let bricks = bricks::choose_bricks(ranks, &domain, &points, 2.0 * r_max + skin)?;
        world.resource_mut::<Halo>().bricks = Some(bricks);
    } else {
        bricks::rebalance(world, ranks)?;
    }
    let bricks = world
        .resource::<Halo>()
        .bricks
        .clone()
        .expect("chosen above");
    let brought = migrate(world, ranks, &bricks, first);
    // The owned particles, with their slots at the last build (ghosts here before included).
    let old_slots = old_slots(world.resource::<ContactState>());
    let old = |id: u64| {
        (old_slots.binary_search_by_key(&id, |p| p.0)).map_or(u32::MAX, |k| old_slots[k].1)
    };
    let mut q = world.query::<(
        Entity,
        &ParticleId,
        &Position,
        &Velocity,
        &Omega,
        &Radius,
        &Mass,
        &MaterialId,
    )>();
    let mut rows: Vec<Gathered> = (q.iter(world))
        .map(|parts| Gathered::of(parts, old(parts.1.0)))
        .collect();
    let owned_n = rows.len();
    let frame = whole_frame(ranks, &rows);
    let config = world.resource::<ContactConfig>().clone();
    let range = 2.0 * frame.r_max() + config.skin;
    bricks.check_range(range, "--procs")?;
    // The ghosts: each owned particle to the ranks whose bricks lie within range.
    let mut out = vec![Vec::new(); ranks.size()];
    let mut sent: Vec<Vec<usize>> = vec![Vec::new(); ranks.size()];
    let mut to = Vec::new();
    for (k, g) in rows.iter().enumerate() {
        bricks.ghost_ranks(g.x, range, &mut to);
        for &r in &to {
            push_row(&mut out[r], g);
            sent[r].push(k);
        }
    }
    let got = ranks.all_to_all(&out.iter().map(|w| bytes_of(w)).collect::<Vec<_>>());
    let mut from: Vec<std::ops::Range<usize>> = Vec::with_capacity(ranks.size());
    for bytes in &got {
        let start = rows.len();
        for w in words_of(bytes).chunks_exact(ROW) {
            let mut g = read_row(w);
            g.old_slot = old(g.id);
            rows.push(g);
        }
        from.push(start..rows.len());
    }
    let walls = world.resource::<Walls>().columns();
    let threads = *world.resource::<Threads>();
    let mut state = world.resource_mut::<ContactState>();
    let ghost: Vec<bool> = (0..rows.len()).map(|k| k >= owned_n).collect();
    let slots = rebuild_with_ghosts(
        &mut state,
        &rows,
        &ghost,
        &domain,
        config.skin,
        walls,
        threads,
        frame,
    )?;
    let halo_was = std::mem::take(&mut world.resource_mut::<Halo>().owned);
    let mut owned: Vec<u64> = rows[..owned_n].iter().map(|g| g.id).collect();
    owned.sort_unstable();
    let mut state = world.resource_mut::<ContactState>();
    let was = |id: u64| halo_was.binary_search(&id).is_ok();
    let owns = |id: u64| owned.binary_search(&id).is_ok();
    // At the first build nothing is brought, and every particle counts as owned before.
    import(&mut state, &brought, |id| Owned {
        was: first || was(id),
        now: owns(id),
    });
    let mut halo = world.resource_mut::<Halo>();
    halo.send = sent
        .iter()
        .map(|ks| ks.iter().map(|&k| slots[k]).collect())
        .collect();
    halo.recv = from.into_iter().map(|r| slots[r].to_vec()).collect();
    halo.owned = owned;
    let mut q = world.query::<(&ParticleId, &mut ContactSlot)>();
    let slot_of: Vec<(u64, u32)> = {
        let mut v: Vec<(u64, u32)> = rows[..owned_n]
            .iter()
            .zip(&slots)
            .map(|(g, &s)| (g.id, s))
            .collect();
        v.sort_unstable();
        v
    };
    for (id, mut slot) in q.iter_mut(world) {
        if let Ok(k) = slot_of.binary_search_by_key(&id.0, |p| p.0) {
            slot.0 = slot_of[k].1;
        }
    }
    Ok(())
}

/// Whether every process still holds the whole bed: a decomposed run with contacts resumed
/// from a restart file, before its first neighbour list makes each process's part.
pub(crate) fn holds_whole_bed(world: &World) -> bool {
    world.contains_resource::<Ranks>()
        && world.contains_resource::<ContactState>()
        && (world.get_resource::<Halo>()).is_none_or(|h| h.bricks.is_none())
}

/// Whether this process answers for the particle it holds at `x` (m) with id `id`: always,
/// but while every process holds the whole bed ([`holds_whole_bed`]) only the one that will
/// own it.
pub(crate) fn answers_for(world: &World, x: DVec3, id: u64) -> bool {
    !holds_whole_bed(world) || keeps_new(world, x, id)
}

/// Whether this process keeps a particle that every process creates alike during the run
/// (a pour) at `x` (m) with id `id`: on one process always; without contacts, the owner of
/// its id ([`crate::share`]); with contacts, the owner of its brick (the bricks a resumed
/// run has not localised yet are the ones it will choose).
pub(crate) fn keeps_new(world: &World, x: DVec3, id: u64) -> bool {
    let Some(ranks) = world.get_resource::<Ranks>() else {
        return true;
    };
    if !world.contains_resource::<ContactState>() {
        return crate::share::owns(id, ranks.rank(), ranks.size());
    }
    let domain = world.resource::<Domain>();
    let chosen = world.get_resource::<Halo>().and_then(|h| h.bricks.as_ref());
    match chosen.map_or_else(|| bricks::restored_bricks(world, ranks), |b| Ok(b.clone())) {
        Ok(bricks) => bricks.owner(domain.wrap(x)) == ranks.rank(),
        // The neighbour phase fails on the same bricks; one process keeps the particle.
        Err(_) => ranks.is_root(),
    }
}

/// Each id of the last build with its slot, sorted by id.
fn old_slots(state: &ContactState) -> Vec<(u64, u32)> {
    let mut v: Vec<(u64, u32)> = state.ids.iter().copied().zip(0..).collect();
    v.sort_unstable();
    v
}

/// The whole bed's frame, from every process's owned particles.
fn whole_frame(ranks: &Ranks, rows: &[Gathered]) -> Frame {
    let (lo, hi) = (rows.iter()).fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), g| {
        (lo.min(g.x), hi.max(g.x))
    });
    let r = rows.iter().map(|g| g.r).fold(0.0, f64::max);
    let (lo, hi, r, n) = ranks.extent(lo, hi, r, rows.len() as u64);
    Frame::new(lo, hi, n as usize, r)
}

/// Sends the owned particles whose centres left this brick to their new owners, with the
/// histories of their pairs and walls, and spawns those that arrive; returns the histories
/// brought here. At the first build the particles of other bricks are only dropped.
fn migrate(world: &mut World, ranks: &Ranks, bricks: &Bricks, first: bool) -> Brought {
    let me = ranks.rank();
    let mut q = world.query::<(Entity, &Position, &ParticleId)>();
    let mut leaving: Vec<(u64, usize, Entity)> = (q.iter(world))
        .map(|(e, x, id)| (id.0, bricks.owner(x.0), e))
        .filter(|p| p.1 != me)
        .collect();
    leaving.sort_unstable_by_key(|p| p.0);
    if first {
        for (.., e) in leaving {
            world.despawn(e);
        }
        return Brought::default();
    }
    let travelling = world
        .get_resource::<Travelling>()
        .cloned()
        .unwrap_or_default();
    let mut out = vec![Vec::new(); ranks.size()];
    for &(_, to, e) in &leaving {
        let e = world.entity(e);
        push_migrant(&mut out[to], e);
        travelling.write(&e, &mut out[to]);
    }
    let ids: Vec<u64> = leaving.iter().map(|p| p.0).collect();
    let dest = |id: u64| ids.binary_search(&id).ok().map(|k| leaving[k].1);
    let Brought { pairs, walls } = export(world.resource::<ContactState>(), &ids);
    let mut histories = vec![Vec::new(); ranks.size()];
    for h in &pairs {
        let (a, b) = (dest(h.from), dest(h.to));
        if let Some(r) = a {
            histories[r].push(*h);
        }
        if let Some(r) = b.filter(|&r| Some(r) != a) {
            histories[r].push(*h);
        }
    }
    let counts: Vec<usize> = (0..ranks.size())
        .map(|r| leaving.iter().filter(|p| p.1 == r).count())
        .collect();
    let out: Vec<Vec<u64>> = (out.into_iter().enumerate())
        .map(|(to, migrants)| {
            let mut words = vec![counts[to] as u64];
            words.extend(migrants);
            words.push(histories[to].len() as u64);
            for h in &histories[to] {
                words.extend([h.from, h.to]);
                push_vec3s(&mut words, &[h.shear]);
            }
            let rows: Vec<&(u64, Vec<DVec3>)> = walls
                .iter()
                .filter(|(id, _)| dest(*id) == Some(to))
                .collect();
            words.push(rows.len() as u64);
            for (id, row) in rows {
                words.push(*id);
                push_vec3s(&mut words, row);
            }
            words
        })
        .collect();
    for (.., e) in leaving {
        world.despawn(e);
    }
    let got = ranks.all_to_all(&out.iter().map(|w| bytes_of(w)).collect::<Vec<_>>());
    let nw = world.resource::<ContactState>().n_walls;
    let mut brought = Brought::default();
    for bytes in got {
        read_migrants(world, &words_of(&bytes), nw, &travelling, &mut brought);
    }
    brought
}

/// Appends the words of the particle `e` (a [`Migrant`]).
fn push_migrant(words: &mut Vec<u64>, e: EntityRef) {
    let get = |e: &EntityRef| -> Option<Migrant> {
        Some((
            *e.get::<ParticleId>()?,
            *e.get::<Position>()?,
            *e.get::<Velocity>()?,
            *e.get::<Omega>()?,
            *e.get::<Force>()?,
            *e.get::<Torque>()?,
            *e.get::<Radius>()?,
            *e.get::<Mass>()?,
            *e.get::<Group>()?,
            *e.get::<MaterialId>()?,
        ))
    };
    let Some((id, x, v, w, f, t, r, m, g, mat)) = get(&e) else {
        return;
    };
    words.push(id.0);
    push_vec3s(words, &[x.0, v.0, w.0, f.0, t.0]);
    words.extend([
        r.0.to_bits(),
        m.0.to_bits(),
        u64::from(g.0),
        u64::from(mat.0),
    ]);
}

/// Spawns the migrants of one rank's message and adds the histories it brings. The message
/// is a migrant count and the migrants ([`MIGRANT`] words each, then the `travelling`
/// components' words), a pair count and the pair histories (from, to, shear), a wall-row
/// count and the rows (id, `nw` histories).
fn read_migrants(
    world: &mut World,
    words: &[u64],
    nw: usize,
    travelling: &Travelling,
    brought: &mut Brought,
) {
    let mut at = 0;
    let mut take = |n: usize| {
        let w = &words[at..at + n];
        at += n;
        w
    };
    for _ in 0..take(1)[0] {
        let w = take(MIGRANT);
        let extra = take(travelling.words());
        let mut e = world.spawn((
            ParticleId(w[0]),
            Position(vec3(&w[1..4])),
            Velocity(vec3(&w[4..7])),
            Omega(vec3(&w[7..10])),
            Force(vec3(&w[10..13])),
            Torque(vec3(&w[13..16])),
            Radius(f64::from_bits(w[16])),
            Mass(f64::from_bits(w[17])),
            Group(w[18] as u16),
            MaterialId(w[19] as u16),
            ContactSlot::NEW,
        ));
        travelling.read(&mut e, extra);
    }
    for _ in 0..take(1)[0] {
        let w = take(5);
        brought.pairs.push(PairHistory {
            from: w[0],
            to: w[1],
            shear: vec3(&w[2..5]),
        });
    }
    for _ in 0..take(1)[0] {
        let w = take(1 + 3 * nw);
        brought
            .walls
            .push((w[0], w[1..].chunks_exact(3).map(vec3).collect()));
    }
}

/// Words of one ghost row at a build.
const ROW: usize = 13;

/// Appends the words of a ghost row: id, position, velocity, angular velocity, radius, mass,
/// material.
fn push_row(words: &mut Vec<u64>, g: &Gathered) {
    words.push(g.id);
    push_vec3s(words, &[g.x, g.v, g.w]);
    words.extend([g.r.to_bits(), g.m.to_bits(), u64::from(g.mat)]);
}

/// The ghost row of [`push_row`]'s words (no entity, no old slot yet).
fn read_row(w: &[u64]) -> Gathered {
    Gathered {
        entity: Entity::PLACEHOLDER,
        id: w[0],
        x: vec3(&w[1..4]),
        v: vec3(&w[4..7]),
        w: vec3(&w[7..10]),
        r: f64::from_bits(w[10]),
        m: f64::from_bits(w[11]),
        mat: w[12] as u16,
        old_slot: u32::MAX,
    }
}

pub(crate) fn push_vec3s(words: &mut Vec<u64>, vs: &[DVec3]) {
    for v in vs {
        words.extend(v.to_array().map(f64::to_bits));
    }
}

pub(crate) fn vec3(w: &[u64]) -> DVec3 {
    DVec3::new(
        f64::from_bits(w[0]),
        f64::from_bits(w[1]),
        f64::from_bits(w[2]),
    )
}

pub(crate) fn bytes_of(words: &[u64]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}
