//! The principle a decomposed run rests on, tested in one process: a process that holds the
//! particles of its brick and ghost copies of every particle within the interaction range,
//! built in the whole bed's frame, computes for the particles it owns the same forces and
//! torques, to the bit, as one process holding the whole bed.

use glam::DVec3;
use grist_core::{CounterRng, Domain, RngStream, Threads, bricks::Bricks};

use super::kernel::compute_forces;
use super::law::ContactModel;
use super::neighbor::{Frame, Gathered, rebuild_in};
use super::state::ContactState;
use crate::material::{Material, Materials, test_glass};
use crate::wall::Wall;

/// 3,000 beads at random in a 10 × 10 × 10 mm box periodic in x and y, many touching
/// (overlaps up to a radius), moving and spinning at random, above a floor.
fn bed() -> (Vec<Gathered>, Domain) {
    let domain = Domain::new(DVec3::ZERO, DVec3::splat(0.01), [true, true, false]);
    let mut rng = CounterRng::new(21, 0, 0, RngStream::User);
    let mut u = move || rng.uniform();
    let mut v3 = |s: f64| DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * s;
    let rows = (0..3000)
        .map(|k| Gathered {
            entity: bevy_ecs::entity::Entity::PLACEHOLDER,
            id: 7 * k as u64 + 3,
            x: v3(0.01) + DVec3::splat(0.005),
            v: v3(0.4),
            w: v3(200.0),
            r: 3e-4 + 1e-4 * (v3(2.0).x + 1.0) * 0.5,
            m: 2e-7,
            mat: 0,
            old_slot: u32::MAX,
        })
        .collect();
    (rows, domain)
}

/// Each particle's force and torque by id, after one force phase over `rows` in `frame`.
fn forces(
    rows: &[Gathered],
    domain: &Domain,
    frame: Frame,
    threads: Threads,
) -> Vec<(u64, DVec3, DVec3)> {
    let mut materials = Materials::default();
    let glass = materials.add(
        "glass",
        Material {
            rolling_friction: 0.02,
            ..test_glass()
        },
    );
    let walls = [Wall::plane("floor", DVec3::ZERO, DVec3::Z, glass)];
    let mut state = ContactState::default();
    rebuild_in(&mut state, rows, domain, 2e-4, 1, threads, frame).unwrap();
    compute_forces::<false>(
        &mut state,
        domain,
        &materials,
        &walls,
        ContactModel::HertzMindlin,
        1e-6,
        threads,
    );
    (0..state.len())
        .map(|s| {
            let (f, t) = state.force_of(s);
            (state.ids[s], f, t)
        })
        .collect()
}

#[test]
fn a_brick_and_its_ghosts_give_its_particles_the_whole_beds_bits() {
    Threads(2).init_pool();
    let (rows, domain) = bed();
    let frame = Frame::of(&rows, &domain);
    let whole = forces(&rows, &domain, frame, Threads(1));
    assert!(whole.iter().filter(|(_, f, _)| *f != DVec3::ZERO).count() > 2_000);
    let find = |id: u64| whole.iter().find(|w| w.0 == id).copied().unwrap();
    // The interaction range: the largest contact distance plus the skin.
    let range = 2.0 * 4e-4 + 2e-4;
    // The last grid's boundaries are moved to share out the lower corner of the bed evenly
    // (Bricks::balanced): uneven bricks.
    let corner = rows
        .iter()
        .map(|g| g.x)
        .filter(|x| x.x < 0.004 && x.z < 0.005);
    for (grid, threads, balanced) in [
        ([2, 1, 1], 1, false),
        ([2, 2, 1], 2, false),
        ([1, 3, 2], 1, false),
        ([2, 1, 2], 1, true),
    ] {
        let ranks: usize = grid.iter().product();
        let mut bricks = Bricks::with_grid(&domain, grid, ranks, "--procs").unwrap();
        if balanced {
            let even = bricks.clone();
            bricks = bricks.balanced(&even.histograms(corner.clone()), range);
            assert_ne!(
                bricks.bounds(0),
                even.bounds(0),
                "the boundaries did not move"
            );
        }
        bricks.check_range(range, "--procs").unwrap();
        let mut ghosts = Vec::new();
        let mut owned_total = 0;
        for rank in 0..ranks {
            let mut held = Vec::new();
            let mut owned = Vec::new();
            for g in &rows {
                bricks.ghost_ranks(g.x, range, &mut ghosts);
                if bricks.owner(g.x) == rank {
                    owned.push(g.id);
                    held.push(*g);
                } else if ghosts.contains(&rank) {
                    held.push(*g);
                }
            }
            assert!(held.len() < rows.len(), "rank {rank} holds the whole bed");
            owned_total += owned.len();
            let part = forces(&held, &domain, frame, Threads(threads));
            for (id, f, t) in part.into_iter().filter(|p| owned.contains(&p.0)) {
                let (_, wf, wt) = find(id);
                assert_eq!(
                    (
                        f.to_array().map(f64::to_bits),
                        t.to_array().map(f64::to_bits)
                    ),
                    (
                        wf.to_array().map(f64::to_bits),
                        wt.to_array().map(f64::to_bits)
                    ),
                    "bead {id} on rank {rank} of {grid:?}"
                );
            }
        }
        assert_eq!(owned_total, rows.len(), "every bead owned once in {grid:?}");
    }
}

/// One process of the emulated decomposed run: its contact state and the ids it owned at its
/// last build, with each held id's slot there.
#[derive(Default)]
struct Part {
    state: ContactState,
    owned: Vec<u64>,
    slots: std::collections::HashMap<u64, u32>,
}

/// Steps `beads` (in id order) `steps` times on `grid` bricks, each brick a [`Part`] that holds its own
/// beads and ghosts of their neighbours, rebuilt every 5 steps in the whole bed's frame, with
/// the histories of migrating beads brought from their old owner ([`super::migrate`]). Ghost
/// data is copied from the owners every step, as an exchange would. Returns the beads, how
/// many times one changed owner, and how many of those brought a wall history.
fn stepped(
    beads: &[Gathered],
    domain: &Domain,
    grid: [usize; 3],
    steps: usize,
) -> (Vec<Gathered>, usize, usize) {
    use super::migrate::{Owned, export, import};
    let mut materials = Materials::default();
    let glass = materials.add("glass", test_glass());
    let walls = [Wall::plane("floor", DVec3::ZERO, DVec3::Z, glass)];
    let (dt, skin, range) = (1e-6, 2e-4, 2.0 * 4e-4 + 2e-4);
    let ranks: usize = grid.iter().product();
    let bricks = Bricks::with_grid(domain, grid, ranks, "--procs").unwrap();
    let mut beads = beads.to_vec();
    let mut parts: Vec<Part> = (0..ranks).map(|_| Part::default()).collect();
    let (mut ghosts, mut migrations, mut walled) = (Vec::new(), 0, 0);
    let mut held: Vec<Vec<usize>> = vec![Vec::new(); ranks];
    for step in 0..steps {
        if step % 5 == 0 {
            let rows = beads.clone();
            let frame = Frame::of(&rows, domain);
            let owner: Vec<usize> = rows.iter().map(|g| bricks.owner(g.x)).collect();
            // Each part exports the histories of the beads it owned that now leave it.
            let brought: Vec<_> = (0..ranks)
                .map(|r| {
                    let mut leaving: Vec<u64> = (rows.iter().zip(&owner))
                        .filter(|(g, o)| **o != r && parts[r].owned.binary_search(&g.id).is_ok())
                        .map(|(g, _)| g.id)
                        .collect();
                    leaving.sort_unstable();
                    migrations += leaving.len();
                    export(&parts[r].state, &leaving)
                })
                .collect();
            let mut all = super::migrate::Brought::default();
            for b in brought {
                walled += b
                    .walls
                    .iter()
                    .filter(|(_, w)| w.iter().any(|h| *h != DVec3::ZERO))
                    .count();
                all.extend(b);
            }
            for (r, part) in parts.iter_mut().enumerate() {
                held[r].clear();
                let mut local = Vec::new();
                for (k, g) in rows.iter().enumerate() {
                    bricks.ghost_ranks(g.x, range, &mut ghosts);
                    if owner[k] == r || ghosts.contains(&r) {
                        held[r].push(k);
                        let old_slot = part.slots.get(&g.id).copied().unwrap_or(u32::MAX);
                        local.push(Gathered { old_slot, ..*g });
                    }
                }
                let slots = rebuild_in(&mut part.state, &local, domain, skin, 1, Threads(1), frame)
                    .unwrap();
                let was = std::mem::take(&mut part.owned);
                let was_owned = |id: u64| was.binary_search(&id).is_ok();
                let owns = |id: u64| owner[rows.binary_search_by_key(&id, |g| g.id).unwrap()] == r;
                import(&mut part.state, &all, |id| Owned {
                    was: was_owned(id),
                    now: owns(id),
                });
                part.slots = local.iter().zip(slots).map(|(g, s)| (g.id, s)).collect();
                part.owned = (local.iter().map(|g| g.id))
                    .filter(|&id| owns(id))
                    .collect();
            }
        }
        // The exchange: every part's copies take their owners' state.
        let mut next = beads.clone();
        for part in &mut parts {
            let state = &mut part.state;
            for s in 0..state.len() {
                let k = beads.binary_search_by_key(&state.ids[s], |b| b.id).unwrap();
                let g = &beads[k];
                (state.bodies[s].x, state.bodies[s].v, state.bodies[s].w) = (g.x, g.v, g.w);
            }
            compute_forces::<false>(
                state,
                domain,
                &materials,
                &walls,
                ContactModel::HertzMindlin,
                dt,
                Threads(1),
            );
            for s in 0..state.len() {
                if part.owned.binary_search(&state.ids[s]).is_err() {
                    continue;
                }
                let k = beads.binary_search_by_key(&state.ids[s], |b| b.id).unwrap();
                let g = &mut next[k];
                let (f, t) = state.force_of(s);
                g.v += f / g.m * dt;
                g.w += t / (0.4 * g.m * g.r * g.r) * dt;
                g.x = domain.wrap(g.x + g.v * dt);
            }
        }
        beads = next;
    }
    (beads, migrations, walled)
}

/// Stepped 60 times with tangential springs loading, rebuilt every 5 steps, beads moving
/// between bricks: 2 × 2 × 1 and 3 × 1 × 2 bricks give every bead the bits of one process, and
/// beads did change owner, some touching the floor. Without the brought pair histories the
/// 3 × 1 × 2 run differs; the wall rows of these migrants were already right where they
/// arrived (they had been ghosts there since their wall contact began), and `migrate`'s own
/// test checks that brought rows are taken.
#[test]
fn a_decomposed_bed_steps_to_the_bits_of_one_process_with_migrating_histories() {
    let (rows, domain) = bed();
    let mut beads = rows;
    beads.sort_by_key(|b| b.id);
    let (one, ..) = stepped(&beads, &domain, [1, 1, 1], 60);
    let bits = |b: &[Gathered]| -> Vec<[u64; 9]> {
        b.iter()
            .map(|b| {
                let [x, y, z] = b.x.to_array().map(f64::to_bits);
                let [u, v, w] = b.v.to_array().map(f64::to_bits);
                let [p, q, s] = b.w.to_array().map(f64::to_bits);
                [x, y, z, u, v, w, p, q, s]
            })
            .collect()
    };
    for grid in [[2, 2, 1], [3, 1, 2]] {
        let (many, migrations, walled) = stepped(&beads, &domain, grid, 60);
        assert!(
            migrations > 20,
            "only {migrations} beads changed owner on {grid:?}"
        );
        assert!(
            walled > 0,
            "no bead touching the floor changed owner on {grid:?}"
        );
        assert!(
            bits(&many) == bits(&one),
            "{grid:?} differs from one process"
        );
    }
}
