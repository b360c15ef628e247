//! Pair histories that travel with a particle from one process to another (issue 19).
//!
//! A process keeps the tangential history of every pair it lists, and the history of a pair
//! with a particle it owns is right: it computed that pair every step from the same inputs as
//! the particle's previous owner. When a particle changes owner at a neighbour build, its new
//! owner may not have listed its pairs before; the particle then brings the histories of its
//! pairs from its old owner, keyed by particle ids, and they replace what the new owner
//! carried for the pairs of particles it did not own before. Its row of wall histories comes
//! with it too.

use glam::DVec3;

use super::state::ContactState;

/// One pair's tangential history (m), seen from the side of particle `from` (id), towards
/// particle `to` (id); from the other side it is the negative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PairHistory {
    pub from: u64,
    pub to: u64,
    pub shear: DVec3,
}

/// What leaving particles bring to their new owners: the histories of their pairs, and each
/// one's row of wall histories (m) by id.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Brought {
    pub pairs: Vec<PairHistory>,
    pub walls: Vec<(u64, Vec<DVec3>)>,
}

impl Brought {
    /// Adds what `other` brings.
    #[cfg(test)]
    pub(crate) fn extend(&mut self, other: Brought) {
        self.pairs.extend(other.pairs);
        self.walls.extend(other.walls);
    }
}

/// The histories of every listed pair of `state` with a particle whose id `leaving` holds
/// (sorted ids), and those particles' wall histories, for their new owners.
pub(crate) fn export(state: &ContactState, leaving: &[u64]) -> Brought {
    let out = |id: &u64| leaving.binary_search(id).is_ok();
    let pairs = (state.pairs())
        .filter(|&(i, j, _)| out(&state.ids[i]) || out(&state.ids[j]))
        .map(|(i, j, k)| PairHistory {
            from: state.ids[i],
            to: state.ids[j],
            shear: state.shear[k],
        })
        .collect();
    let nw = state.n_walls;
    let walls = (0..state.len())
        .filter(|&s| out(&state.ids[s]))
        .map(|s| {
            (
                state.ids[s],
                state.wall_shear[s * nw..(s + 1) * nw].to_vec(),
            )
        })
        .collect();
    Brought { pairs, walls }
}

/// Whether this process owned a particle at the last build, and whether it owns it now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Owned {
    pub was: bool,
    pub now: bool,
}

/// Sets, in `state` just rebuilt, the history of every listed pair of particles this
/// process did not own (`owned(id).was` false for both), one of which it owns now, to the one
/// `brought` has (in either orientation), or to zero when it has none: the pair is new. The
/// other pairs keep what the build carried. A particle it owns now and did not takes its
/// brought wall histories. `owned` is asked once per slot. Returns how many pair histories
/// were brought.
pub(crate) fn import(
    state: &mut ContactState,
    brought: &Brought,
    owned: impl Fn(u64) -> Owned,
) -> usize {
    let nw = state.n_walls;
    let by_slot: Vec<Owned> = state.ids.iter().map(|&id| owned(id)).collect();
    let fresh = |s: usize| !by_slot[s].was && by_slot[s].now;
    let takes = |i: usize, j: usize| !by_slot[i].was && !by_slot[j].was && (fresh(i) || fresh(j));
    let mut slot_of: Vec<(u64, usize)> = state.ids.iter().copied().zip(0..).collect();
    slot_of.sort_unstable();
    for (id, row) in (brought.walls.iter()).filter(|(_, row)| row.len() == nw) {
        if let Ok(p) = slot_of.binary_search_by_key(id, |e| e.0)
            && fresh(slot_of[p].1)
        {
            let s = slot_of[p].1;
            state.wall_shear[s * nw..(s + 1) * nw].copy_from_slice(row);
        }
    }
    let mut by_pair: Vec<((u64, u64), DVec3)> = (brought.pairs.iter())
        .map(|h| {
            if h.from < h.to {
                ((h.from, h.to), h.shear)
            } else {
                ((h.to, h.from), -h.shear)
            }
        })
        .collect();
    by_pair.sort_unstable_by_key(|p| p.0);
    let mut set = 0;
    let pairs: Vec<(usize, usize, usize)> =
        (state.pairs()).filter(|&(i, j, _)| takes(i, j)).collect();
    for (i, j, k) in pairs {
        let (a, b) = (state.ids[i], state.ids[j]);
        let key = (a.min(b), a.max(b));
        state.shear[k] = match by_pair.binary_search_by_key(&key, |p| p.0) {
            Ok(p) => {
                set += 1;
                let h = by_pair[p].1;
                if a < b { h } else { -h }
            }
            Err(_) => DVec3::ZERO,
        };
    }
    set
}

#[cfg(test)]
mod tests {
    use glam::DVec3;
    use grist_core::{Domain, Threads};

    use super::*;
    use crate::contact::neighbor::{Gathered, rebuild};

    /// Three touching beads in a row (ids 5, 9, 2 from left to right), with one wall column.
    fn row(order: [u64; 3]) -> (ContactState, Domain) {
        let domain = Domain::new(DVec3::ZERO, DVec3::splat(0.01), [false; 3]);
        let rows: Vec<Gathered> = (order.iter().enumerate())
            .map(|(k, &id)| Gathered {
                entity: bevy_ecs::entity::Entity::PLACEHOLDER,
                id,
                x: DVec3::new(0.004 + 9e-4 * k as f64, 0.005, 0.005),
                v: DVec3::ZERO,
                w: DVec3::ZERO,
                r: 5e-4,
                m: 1e-6,
                mat: 0,
                old_slot: u32::MAX,
            })
            .collect();
        let mut state = ContactState::default();
        rebuild(&mut state, &rows, &domain, 1e-4, 1, Threads(1)).unwrap();
        (state, domain)
    }

    fn history(state: &ContactState, from: u64, to: u64) -> DVec3 {
        let (i, j) = (
            state.ids.iter().position(|&d| d == from).unwrap(),
            state.ids.iter().position(|&d| d == to).unwrap(),
        );
        let (k, flip) = (state.pairs())
            .find_map(|(a, b, k)| {
                if (a, b) == (i, j) {
                    Some((k, false))
                } else if (a, b) == (j, i) {
                    Some((k, true))
                } else {
                    None
                }
            })
            .unwrap();
        if flip {
            -state.shear[k]
        } else {
            state.shear[k]
        }
    }

    /// A leaving bead's pairs and wall row arrive at its new owner whatever the slot order
    /// there, with the sign of the side they are read from; a pair the old owner did not
    /// list is zero; beads the new owner already owned keep their own.
    #[test]
    fn histories_follow_their_beads_by_id() {
        let (mut old, _) = row([5, 9, 2]);
        for k in 0..old.shear.len() {
            let (i, j) = old.pairs().nth(k).map(|(i, j, _)| (i, j)).unwrap();
            old.shear[k] = DVec3::new(old.ids[i] as f64, old.ids[j] as f64, 1.0);
        }
        for s in 0..old.len() {
            old.wall_shear[s] = DVec3::splat(old.ids[s] as f64);
        }
        let brought = export(&old, &[9]);
        assert_eq!(brought.pairs.len(), 2, "{brought:?}");
        assert_eq!(brought.walls, vec![(9, vec![DVec3::splat(9.0)])]);
        // The new owner lists the beads in another slot order, with stale histories.
        let (mut new, _) = row([2, 9, 5]);
        new.shear.iter_mut().for_each(|h| *h = DVec3::splat(-7.0));
        new.wall_shear
            .iter_mut()
            .for_each(|h| *h = DVec3::splat(-7.0));
        // Bead 2 was the new owner's before; 5 and 9 come to it now.
        let owned = |id: u64| Owned {
            was: id == 2,
            now: true,
        };
        assert_eq!(import(&mut new, &brought, owned), 1);
        let want = history(&old, 5, 9);
        assert_eq!(history(&new, 5, 9), want);
        assert_eq!(history(&new, 9, 5), -want);
        // The pair (9, 2) involves a bead the new owner already had: its own history stays.
        assert_eq!(history(&new, 9, 2).abs(), DVec3::splat(7.0));
        let slot = |id: u64| new.ids.iter().position(|&d| d == id).unwrap();
        assert_eq!(new.wall_shear[slot(9)], DVec3::splat(9.0));
        assert_eq!(new.wall_shear[slot(2)], DVec3::splat(-7.0));
        // A pair that takes a history and was not brought one is new: zero.
        let (mut fresh, _) = row([2, 9, 5]);
        fresh.shear.iter_mut().for_each(|h| *h = DVec3::splat(-7.0));
        let arriving = |_| Owned {
            was: false,
            now: true,
        };
        import(&mut fresh, &Brought::default(), arriving);
        assert!(fresh.shear.iter().all(|h| *h == DVec3::ZERO));
    }
}
