//! The random draws of one sphere's centre, tested a batch at a time: the batch's lookups
//! are fetched from memory together, where one draw at a time waits on each in turn (a bed
//! of 3·10⁶ beads holds its bitmap and cells far outside the caches).

use glam::DVec3;
use grist_core::{CounterRng, Region};

use super::overlap::OverlapIndex;

/// Most draws tested together. A sphere's first batch is one draw and each next one twice
/// as many, so a loose bed, where the first draw mostly fits, draws no more than it keeps.
const BATCH: usize = 16;

/// Draws centres in `region` for a sphere of radius `r` (m) until one is clear of `index`,
/// spending one of `budget` per draw; the clear centre, or `None` when the budget ran out.
///
/// The same centres, the same budget spent and `rng` left where one draw at a time would
/// leave them: nothing is added to `index` within a batch, so testing the batch in order is
/// testing each draw in turn, and the draws after the first clear one are dropped and `rng`
/// set back to just after it.
pub(super) fn first_clear(
    index: &OverlapIndex,
    region: &Region,
    rng: &mut CounterRng,
    r: f64,
    budget: &mut u64,
) -> Option<DVec3> {
    let mut draws = [None; BATCH];
    let mut after: [CounterRng; BATCH] = std::array::from_fn(|_| rng.clone());
    let mut size = 1;
    while *budget > 0 {
        let n = (*budget).min(size as u64) as usize;
        let mut ahead = rng.clone();
        for (draw, after) in draws[..n].iter_mut().zip(&mut after) {
            *draw = region.sample_ball(&mut ahead, r);
            if let Some(x) = *draw {
                index.prefetch(x);
            }
            after.clone_from(&ahead);
        }
        for (d, draw) in draws[..n].iter().enumerate() {
            if let Some(x) = draw.filter(|&x| !index.overlaps(x, r)) {
                rng.clone_from(&after[d]);
                *budget -= d as u64 + 1;
                return Some(x);
            }
        }
        rng.clone_from(&after[n - 1]);
        *budget -= n as u64;
        size = (2 * size).min(BATCH);
    }
    None
}
