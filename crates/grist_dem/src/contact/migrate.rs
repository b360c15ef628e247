//! Pair histories that travel with a particle from one process to another (issue 19).
//!
//! A process keeps the tangential history of every pair it lists, and the history of a pair
//! with a particle it owns is right: it computed that pair every step from the same inputs as
//! the particle's previous owner. When a particle changes owner at a neighbour build, its new
//! owner may not have listed its pairs before; the particle then brings the histories of its
//! pairs from its old owner, keyed by particle ids, and they replace what the new owner
//! carried for the pairs of particles it did not own before.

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

/// The histories of every listed pair of `state` with a particle whose id `leaving` holds
/// (sorted ids), for those particles' new owners.
pub(crate) fn export(state: &ContactState, leaving: &[u64]) -> Vec<PairHistory> {
    let out = |id: &u64| leaving.binary_search(id).is_ok();
    state
        .pairs()
        .filter(|&(i, j, _)| out(&state.ids[i]) || out(&state.ids[j]))
        .map(|(i, j, k)| PairHistory {
            from: state.ids[i],
            to: state.ids[j],
            shear: state.shear[k],
        })
        .collect()
}

/// Sets, in `state` just rebuilt, the history of every listed pair for which `takes(id_i,
/// id_j)` holds (a pair of particles this process did not own, one of which it owns now) to
/// the one `brought` has (in either orientation), or to zero when it has none: the pair is
/// new. The other pairs keep what the build carried. Returns how many were brought.
pub(crate) fn import(
    state: &mut ContactState,
    brought: &[PairHistory],
    takes: impl Fn(u64, u64) -> bool,
) -> usize {
    let mut by_pair: Vec<((u64, u64), DVec3)> = brought
        .iter()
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
    let pairs: Vec<(usize, usize, usize)> = state.pairs().collect();
    for (i, j, k) in pairs {
        let (a, b) = (state.ids[i], state.ids[j]);
        if !takes(a, b) {
            continue;
        }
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
