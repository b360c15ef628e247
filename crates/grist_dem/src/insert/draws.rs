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

#[cfg(test)]
mod tests {
    use super::*;
    use grist_core::{Domain, RngStream};

    /// The batches place the spheres one draw at a time would place, spend the same budget
    /// and leave the generator in the same state: a box packed from empty to jammed, the
    /// budget running out at the end.
    #[test]
    fn batches_draw_what_one_draw_at_a_time_draws() {
        let lo = DVec3::ZERO;
        let hi = DVec3::new(4e-3, 4e-3, 4e-3);
        let domain = Domain::new(lo, hi, [true, false, false]);
        let region = Region::Box { lo, hi };
        let r = 3e-4;
        let mut one = OverlapIndex::new(&domain, (lo, hi), r, 500).with_cover(lo, hi, r);
        let mut batched = OverlapIndex::new(&domain, (lo, hi), r, 500).with_cover(lo, hi, r);
        let mut rng_one = CounterRng::new(3, 0, 0, RngStream::Insertion);
        let mut rng_batched = rng_one.clone();
        let (mut budget_one, mut budget_batched) = (20_000u64, 20_000u64);
        let mut placed = 0;
        loop {
            let mut spot = None;
            while budget_one > 0 && spot.is_none() {
                budget_one -= 1;
                spot = (region.sample_ball(&mut rng_one, r)).filter(|&x| !one.overlaps(x, r));
            }
            let other = first_clear(&batched, &region, &mut rng_batched, r, &mut budget_batched);
            assert_eq!(spot, other, "sphere {placed}");
            assert_eq!(budget_one, budget_batched, "sphere {placed}");
            assert_eq!(
                rng_one.next_bits(),
                rng_batched.next_bits(),
                "sphere {placed}"
            );
            let Some(x) = spot else { break };
            one.add(x, r);
            batched.add(x, r);
            placed += 1;
        }
        assert!(placed > 100 && budget_one == 0, "{placed} placed");
    }
}
