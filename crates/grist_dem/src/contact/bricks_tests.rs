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
        .map(|s| (state.ids[s], state.f[s], state.t[s]))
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
    for (grid, threads) in [([2, 1, 1], 1), ([2, 2, 1], 2), ([1, 3, 2], 1)] {
        let ranks: usize = grid.iter().product();
        let bricks = Bricks::with_grid(&domain, grid, ranks, "--procs").unwrap();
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
