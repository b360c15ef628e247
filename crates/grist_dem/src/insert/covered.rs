//! Voxels of centre space that no new sphere can take: a bitmap that refuses most draws of a
//! nearly jammed random packing with one lookup instead of a neighbour search.
//!
//! A placed sphere of radius `r_k` at `c` excludes every new centre closer than `r_k + r`; a
//! voxel that lies wholly inside the ball of radius `r_k + r_min` (with `r_min` the smallest
//! radius a new sphere may draw) can hold no new centre, whatever radius is drawn. The bitmap
//! only ever says "covered" where the exact check would find an overlap, so a packing with it
//! places the same spheres at the same places as one without it, only faster.

use glam::DVec3;
use grist_core::Domain;

use crate::huge_pages::huge_vec;
use crate::prefetch::prefetch;

/// Voxels the bitmap may have whatever the bed (16 MiB of bits); a coarser voxel is still
/// exact, only covers less.
const MIN_CAP: f64 = (1u64 << 27) as f64;

/// Bytes the bitmap may have per sphere placed (1,024 voxels): a bed of 3·10⁶
/// beads at the settle bed's solid fraction needs ~340 voxels a bead at full resolution, and
/// a coarser bitmap let most draws through to the search (BENCHMARKS.md).
pub(super) const BYTES_PER_SPHERE: usize = 128;

/// Voxels per smallest new radius along each axis: finer covers more of the excluded volume
/// (at edge `r_min / 3` a voxel's diagonal is 0.58 `r_min`), coarser costs less to mark; 3
/// packed the settle bed fastest (0.6 s against 6.3 s without the bitmap, BENCHMARKS.md).
const VOXELS_PER_RADIUS: f64 = 3.0;

/// A bitmap over a box of centre space; a set bit is a voxel no new centre can lie in.
///
/// Each 64-bit word holds a block of 4 × 4 × 4 voxels, and a second, 64 times smaller bitmap
/// marks the blocks wholly covered: near jamming most draws land in one, and that bitmap stays
/// in the caches when the voxels do not (a bed of 3·10⁵ beads has 16 MiB of voxels; the
/// random draws missed the caches on most lookups, BENCHMARKS.md).
pub(crate) struct Covered {
    lo: DVec3,
    h: f64,
    inv_h: f64,
    /// Voxels along each axis.
    n: [usize; 3],
    /// Blocks along each axis.
    blocks: [usize; 3],
    /// One word per block: bit `(i & 3) + 4·(j & 3) + 16·(k & 3)` for voxel `(i, j, k)`.
    bits: Vec<u64>,
    /// One bit per block: set when its word is full.
    full: Vec<u64>,
    /// Smallest radius a new sphere may have, m.
    r_new: f64,
    /// Absolute slack, m, taken off every exclusion radius so that rounding never marks a voxel
    /// the exact check would accept.
    slack: f64,
    /// Period along each periodic axis, m.
    period: [Option<f64>; 3],
}

impl Covered {
    /// A bitmap over `[lo, hi]` for about `count` new spheres of radius at least `r_new`, m;
    /// `None` when the box or the radius leaves nothing to gain (degenerate, not finite).
    pub fn new(
        domain: &Domain,
        (lo, hi): (DVec3, DVec3),
        r_new: f64,
        count: usize,
    ) -> Option<Self> {
        let size = hi - lo;
        if !(r_new > 0.0 && r_new.is_finite() && size.is_finite() && size.min_element() > 0.0) {
            return None;
        }
        let mut h = r_new / VOXELS_PER_RADIUS;
        let volume = size.x * size.y * size.z;
        let voxels = |h: f64| (0..3).map(|a| (size[a] / h).ceil()).product::<f64>();
        let cap = MIN_CAP.max((8 * BYTES_PER_SPHERE) as f64 * count as f64);
        if voxels(h) > cap {
            h = (volume / cap).cbrt();
            while voxels(h) > cap {
                h *= 1.01;
            }
        }
        let n = [0, 1, 2].map(|a| ((size[a] / h).ceil() as usize).max(1));
        let blocks = n.map(|v| v.div_ceil(4));
        let words = blocks[0] * blocks[1] * blocks[2];
        let scale = lo.abs().max(hi.abs()).max_element();
        let l = domain.length();
        Some(Self {
            lo,
            h,
            inv_h: 1.0 / h,
            n,
            blocks,
            bits: huge_vec(words, 0),
            full: vec![0; words.div_ceil(64)],
            r_new,
            slack: 1e-9 * r_new + 1e-14 * scale,
            period: [0, 1, 2].map(|a| domain.periodic[a].then_some(l[a])),
        })
    }

    /// Whether no new centre can lie at `x`.
    #[inline]
    pub fn covers(&self, x: DVec3) -> bool {
        let Some([i, j, k]) = self.voxel(x) else {
            return false;
        };
        let w = self.word(i, j, k);
        if self.full[w >> 6] >> (w & 63) & 1 != 0 {
            return true;
        }
        self.bits[w] >> Self::bit(i, j, k) & 1 != 0
    }

    /// Asks for the words `covers(x)` reads.
    #[inline]
    pub fn prefetch(&self, x: DVec3) {
        if let Some([i, j, k]) = self.voxel(x) {
            let w = self.word(i, j, k);
            prefetch(&self.full[w >> 6]);
            prefetch(&self.bits[w]);
        }
    }

    /// The voxel holding `x`, if the bitmap covers it.
    #[inline]
    fn voxel(&self, x: DVec3) -> Option<[usize; 3]> {
        let u = (x - self.lo) * self.inv_h;
        if u.is_nan() || u.min_element() < 0.0 {
            return None;
        }
        let [i, j, k] = [u.x as usize, u.y as usize, u.z as usize];
        (i < self.n[0] && j < self.n[1] && k < self.n[2]).then_some([i, j, k])
    }

    /// The word of the block holding voxel `(i, j, k)`.
    #[inline]
    fn word(&self, i: usize, j: usize, k: usize) -> usize {
        (i >> 2) + self.blocks[0] * ((j >> 2) + self.blocks[1] * (k >> 2))
    }

    /// The bit of voxel `(i, j, k)` in its block's word.
    #[inline]
    fn bit(i: usize, j: usize, k: usize) -> usize {
        (i & 3) + 4 * (j & 3) + 16 * (k & 3)
    }

    /// Marks the voxels a sphere of radius `r`, m, at `c` closes to new centres (and those its
    /// periodic images close).
    pub fn add(&mut self, c: DVec3, r: f64) {
        let reach = r + self.r_new - self.slack;
        if reach.is_nan() || reach <= 0.0 {
            return;
        }
        let shifts = [0, 1, 2].map(|a| self.shifts(a, c[a], reach));
        for &sz in &shifts[2] {
            for &sy in &shifts[1] {
                for &sx in &shifts[0] {
                    if let (Some(sx), Some(sy), Some(sz)) = (sx, sy, sz) {
                        self.mark_ball(c + DVec3::new(sx, sy, sz), reach);
                    }
                }
            }
        }
    }

    /// The shifts, m, of the images along axis `a` whose reach meets the box (at most three).
    fn shifts(&self, a: usize, c: f64, reach: f64) -> [Option<f64>; 3] {
        let (lo, hi) = (self.lo[a], self.lo[a] + self.n[a] as f64 * self.h);
        let meets = |s: f64| c + s + reach > lo && c + s - reach < hi;
        let candidates = match self.period[a] {
            Some(l) => [-l, 0.0, l],
            None => [0.0, f64::NAN, f64::NAN],
        };
        candidates.map(|s| (s.is_finite() && meets(s)).then_some(s))
    }

    /// The range of voxel indices along axis `a` that meet `[c - reach, c + reach]`.
    fn span(&self, a: usize, c: f64, reach: f64) -> std::ops::Range<usize> {
        let first = ((c - reach - self.lo[a]) * self.inv_h).floor().max(0.0);
        let end = ((c + reach - self.lo[a]) * self.inv_h).floor() + 1.0;
        let end = end.min(self.n[a] as f64);
        if end.is_nan() || end <= first {
            return 0..0;
        }
        first as usize..end as usize
    }

    /// The largest distance, m, from `c` to a point of voxel `i` along axis `a`.
    #[inline]
    fn far(&self, a: usize, i: usize, c: f64) -> f64 {
        let lo = self.lo[a] + i as f64 * self.h;
        (c - lo).abs().max((lo + self.h - c).abs())
    }

    /// Marks every voxel wholly inside the ball of radius `reach` at `c`, one row along x at a
    /// time (a voxel's farthest corner is within reach on a contiguous run of each row).
    fn mark_ball(&mut self, c: DVec3, reach: f64) {
        let r2 = reach * reach;
        for k in self.span(2, c.z, reach) {
            let dz = self.far(2, k, c.z);
            for j in self.span(1, c.y, reach) {
                let dy = self.far(1, j, c.y);
                let left = r2 - dy * dy - dz * dz;
                if left <= 0.0 {
                    continue;
                }
                let inside = |i: usize| {
                    let dx = self.far(0, i, c.x);
                    dx * dx < left
                };
                let row = self.span(0, c.x, left.sqrt());
                let (mut first, mut end) = (row.start, row.end);
                while first < end && !inside(first) {
                    first += 1;
                }
                while end > first && !inside(end - 1) {
                    end -= 1;
                }
                self.set_row(j, k, first, end);
            }
        }
    }

    /// Sets the voxels `[from, to)` of row `(j, k)`, a block at a time.
    fn set_row(&mut self, j: usize, k: usize, from: usize, to: usize) {
        let mut i = from;
        while i < to {
            let count = (4 - (i & 3)).min(to - i);
            let w = self.word(i, j, k);
            self.bits[w] |= ((1u64 << count) - 1) << Self::bit(i, j, k);
            if self.bits[w] == u64::MAX {
                self.full[w >> 6] |= 1 << (w & 63);
            }
            i += count;
        }
    }

    /// The fraction of voxels set (for the tests).
    #[cfg(test)]
    pub fn fraction(&self) -> f64 {
        let set: u64 = self.bits.iter().map(|w| w.count_ones() as u64).sum();
        set as f64 / (self.n[0] * self.n[1] * self.n[2]) as f64
    }
}
