//! The vector path of the contact loop: a chunk's slots in blocks of about [`BLOCK`] listed
//! pairs, each in three passes.
//!
//! 1. **Compact**: the overlap test of every listed pair of the block (the crossing pairs
//!    left to phase 1) on `L::N` pairs at a time, without branches: touching pairs go to one
//!    list, the others to a list whose tangential histories are cleared. The lists are written
//!    by compressing the lanes (`Lanes::compress`: one instruction with AVX-512, a byte
//!    shuffle from a table with AVX2).
//! 2. **Evaluate**: the law on `L::N` touching pairs at a time (`lane_law`), its inputs
//!    loaded from the particle records as rows and transposed into lanes; results go to
//!    columns.
//! 3. **Accumulate**: the scalar loop's sums in the scalar loop's order, reading the results
//!    instead of computing them (`accumulate`; `SlotChunk::own_range` when the block holds
//!    pairs that cross into another chunk, whose results are merged by pair index).
//!
//! Each lane has the scalar law's bits and the sums keep their order, so this path gives the
//! scalar path's forces to the bit.
#![allow(unsafe_code)] // The row loads of `gather` and `evaluate` (see `lanes.rs`).

use std::ops::Range;

use glam::DVec3;

use super::lane_law::{self, CoeffLanes, PairLanes, V3};
use super::{PairResult, Shared, SlotChunk};
use crate::contact::lanes::Lanes;
use crate::contact::state::Body;
use crate::prefetch::prefetch;

/// Listed pairs, and slots, per block at most (a block is at least one slot, however many
/// pairs it lists).
const BLOCK: usize = 128;
/// Result columns: `f_i`, `t_i`, `t_j`, normal (three each), overlap.
const COLUMNS: usize = 13;
/// Room past the last pair for a whole vector of the widest path.
const PAD: usize = 8;
/// How many listed pairs ahead the compaction prefetches a partner's record and a history: a
/// block, so that a line asked for has the rest of this block's compaction and its law and
/// sums to arrive in. 24 (a fetch only as far ahead as the compaction itself) left the step at
/// 3·10⁶ beads waiting on memory; 256 was no better than 128 (BENCHMARKS.md).
const AHEAD: usize = BLOCK;

/// The working lists of one chunk's blocks (kept between steps: no allocation once grown).
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    /// Touching pairs: pair index, first and second slot.
    k: Vec<u32>,
    i: Vec<u32>,
    j: Vec<u32>,
    /// How many of `k`, `i`, `j` hold this block's touching pairs.
    touching: usize,
    /// Pair indices of the listed pairs that do not touch.
    apart: Vec<u32>,
    /// Whether the block holds crossing pairs (then the results are merged by pair index).
    crossing: bool,
    /// `COLUMNS` columns of `cap` results.
    cols: Vec<f64>,
    cap: usize,
}

impl Scratch {
    /// Room for `pairs` listed pairs.
    fn reserve(&mut self, pairs: usize) {
        let cap = pairs.max(BLOCK) + PAD;
        if cap > self.cap {
            self.cap = cap;
            for v in [&mut self.k, &mut self.i, &mut self.j, &mut self.apart] {
                v.resize(cap, 0);
            }
            self.cols.resize(COLUMNS * cap, 0.0);
        }
    }

    /// Pass 1 over `slots`, `L::N` listed pairs at a time: sorts the listed pairs that are
    /// not crossing pairs (`cross_k`, increasing, from the first pair of the block on) into
    /// touching and apart, with the scalar loop's test (`dsq >= rsum²` is apart), and clears
    /// the histories of the apart (`shear` is the chunk's part, from pair `base`).
    #[inline(always)]
    fn compact<L: Lanes>(
        &mut self,
        s: &Shared,
        slots: Range<usize>,
        cross_k: &[u32],
        shear: &mut [DVec3],
        base: usize,
    ) {
        let pairs = s.first[slots.start] as usize..s.first[slots.end] as usize;
        self.reserve(pairs.len());
        let (owner, nbr) = (&s.owner[pairs.clone()], &s.nbr[pairs.clone()]);
        let (mut touching, mut apart, mut c) = (0, 0, 0);
        let mut g = 0;
        while g < owner.len() {
            let k0 = pairs.start + g;
            let valid = (owner.len() - g).min(L::N);
            prefetch_ahead(s, shear, k0, L::N, base);
            let (mut i, mut j) = ([0usize; 8], [0usize; 8]);
            for l in 0..L::N {
                let p = g + l.min(valid - 1);
                (i[l], j[l]) = (owner[p] as usize, nbr[p] as usize);
            }
            // The lanes to sort: the valid ones, less the crossing pairs (left to phase 1).
            let mut sort = (1u32 << valid) - 1;
            while c < cross_k.len() && (cross_k[c] as usize) < k0 + valid {
                sort &= !(1 << (cross_k[c] as usize - k0));
                c += 1;
            }
            let far = L::bits(separated::<L>(s, &i[..L::N], &j[..L::N])) & sort;
            let near = !far & sort;
            // The touching pairs' indices and slots, and the apart pairs' indices, each list
            // moved on by its own lanes.
            let at = g..owner.len().min(g + L::N);
            L::compress_range(near, k0 as u32, &mut self.k[touching..]);
            L::compress(near, &owner[at.clone()], &mut self.i[touching..]);
            L::compress(near, &nbr[at], &mut self.j[touching..]);
            L::compress_range(far, k0 as u32, &mut self.apart[apart..]);
            touching += near.count_ones() as usize;
            apart += far.count_ones() as usize;
            g += L::N;
        }
        self.touching = touching;
        self.crossing = c > 0;
        for &k in &self.apart[..apart] {
            let h = &mut shear[k as usize - base];
            // Written only when not already +0 in every bit: most apart pairs hold no history,
            // and a line of them left unwritten is not written back to memory.
            if (h.x.to_bits() | h.y.to_bits() | h.z.to_bits()) != 0 {
                *h = DVec3::ZERO;
            }
        }
    }

    /// Pass 2: the law on the touching pairs, `L::N` at a time (the last vector filled up
    /// with copies of the last pair, whose results are not kept), updating their histories.
    /// (No closures in here or below: a closure is not inlined into the code compiled for
    /// the instruction set, and neither would the instructions it calls be.)
    #[inline(always)]
    fn evaluate<L: Lanes>(&mut self, s: &Shared, shear: &mut [DVec3], base: usize) {
        if self.touching == 0 {
            return;
        }
        let pair_of = |p: usize| {
            let (i, j) = (self.i[p] as usize, self.j[p] as usize);
            s.materials.pair(s.b[i].mat, s.b[j].mat)
        };
        // One material (the common case): the coefficients are the same in every vector.
        let only = s.materials.only_pair();
        let mut pairs = [only.unwrap_or_else(|| pair_of(0)); 8];
        let mut c = CoeffLanes::<L>::of(&pairs[..L::N]);
        let (mut i, mut j, mut k) = ([0usize; 8], [0usize; 8], [0usize; 8]);
        let mut g = 0;
        while g < self.touching {
            let valid = (self.touching - g).min(L::N);
            let mut same = true;
            for l in 0..L::N {
                let p = g + l.min(valid - 1);
                (i[l], j[l], k[l]) = (
                    self.i[p] as usize,
                    self.j[p] as usize,
                    self.k[p] as usize - base,
                );
                if only.is_none() {
                    let pair = s.materials.pair(s.b[i[l]].mat, s.b[j[l]].mat);
                    same &= std::ptr::eq(pairs[l], pair);
                    pairs[l] = pair;
                }
            }
            if !same {
                c = CoeffLanes::of(&pairs[..L::N]);
            }
            let p = gather::<L>(s, &i[..L::N], &j[..L::N]);
            let mut sh = load_shear::<L>(shear, &k[..L::N]);
            let out = lane_law::contact(s.model, &p, &c, &mut sh, s.dt);
            self.store(g, &out);
            let mut held = [[0.0; 8]; 3];
            for (h, v) in held.iter_mut().zip(sh) {
                v.store(h);
            }
            for l in 0..valid {
                shear[k[l]] = DVec3::new(held[0][l], held[1][l], held[2][l]);
            }
            g += L::N;
        }
    }

    /// Writes the results of the vector of pairs from `g` into the columns.
    #[inline(always)]
    fn store<L: Lanes>(&mut self, g: usize, o: &lane_law::OutLanes<L>) {
        let values = [
            o.fi[0],
            o.fi[1],
            o.fi[2],
            o.ti[0],
            o.ti[1],
            o.ti[2],
            o.tj[0],
            o.tj[1],
            o.tj[2],
            o.normal[0],
            o.normal[1],
            o.normal[2],
            o.overlap,
        ];
        for (c, v) in values.into_iter().enumerate() {
            v.store(&mut self.cols[c * self.cap + g..]);
        }
    }

    /// The result of touching pair `p` of the block.
    #[inline(always)]
    fn result(&self, p: usize) -> PairResult {
        let col = |c: usize| self.cols[c * self.cap + p];
        let v = |c: usize| DVec3::new(col(c), col(c + 1), col(c + 2));
        let fi = v(0);
        PairResult {
            fi,
            ti: v(3),
            fj: -fi,
            tj: v(6),
            normal: v(9),
            overlap: col(12),
        }
    }
}

impl SlotChunk<'_> {
    /// Pass 3 for a block without crossing pairs: each slot's touching pairs in order, then
    /// its walls (the sums of `own_range`, without visiting the pairs apart).
    #[inline(always)]
    fn accumulate<const VIRIAL: bool>(&mut self, s: &Shared, slots: Range<usize>, block: &Scratch) {
        let mut p = 0;
        for li in slots {
            let mut sum = self.slot_sum::<VIRIAL>(s, li);
            // The touching pairs are in slot order: this slot's are the next ones whose first
            // slot it is (counting them in the compaction chained every pair of a slot
            // through one counter in memory).
            let i = (self.start + li) as u32;
            while p < block.touching && block.i[p] == i {
                self.add_pair::<VIRIAL>(&mut sum, s, block.j[p] as usize, &block.result(p));
                p += 1;
            }
            self.finish_slot::<VIRIAL>(s, li, sum);
        }
    }
}

/// The start of `items[at[l]]` for each lane, as a row of `f64` (checked: each index is in
/// `items`).
#[inline(always)]
fn rows_of<L: Lanes, T>(items: &[T], at: &[usize]) -> [*const f64; 8] {
    let mut rows = [std::ptr::null::<f64>(); 8];
    for l in 0..L::N {
        rows[l] = (&items[at[l]] as *const T).cast::<f64>();
    }
    rows
}

/// The histories `shear[k[l]]` in lanes.
#[inline(always)]
pub(super) fn load_shear<L: Lanes>(shear: &[DVec3], k: &[usize]) -> V3<L> {
    let rows = rows_of::<L, _>(shear, k);
    // SAFETY: each row is a DVec3 of `shear`: three readable f64.
    let [x, y, z, _] = unsafe { L::columns(&rows[..L::N], true) };
    [x, y, z]
}

/// One particle of each lane's pair: position, radius, velocity, mass, angular velocity.
type Side<L> = (V3<L>, L, V3<L>, L, V3<L>);

/// The records of `slots[l]`, as rows transposed into lanes.
#[inline(always)]
fn side<L: Lanes>(b: &[Body], slots: &[usize]) -> Side<L> {
    let rows = rows_of::<L, _>(b, slots);
    let at =
        |rows: &[*const f64; 8], n: usize| -> [*const f64; 8] { rows.map(|p| p.wrapping_add(n)) };
    // SAFETY: `Body` is `repr(C)`: x, r, v, m, w are 11 consecutive f64 from its start, so
    // the rows of four at 0 and 4, and of three at 8, lie inside each record.
    unsafe {
        let [x, y, z, r] = L::columns(&rows[..L::N], false);
        let [vx, vy, vz, m] = L::columns(&at(&rows, 4)[..L::N], false);
        let [wx, wy, wz, _] = L::columns(&at(&rows, 8)[..L::N], true);
        ([x, y, z], r, [vx, vy, vz], m, [wx, wy, wz])
    }
}

/// Asks for what the law will read of the `n` listed pairs `AHEAD` on from pair `k0`: the
/// partners' records and the pairs' histories. The partner's record is often this step's first
/// read of it (-10 % of the kernel's time, BENCHMARKS.md). Both ends of the record, as it may
/// span two lines (`x` for the overlap test, `w` for the law): on a bed larger than the caches
/// these took the step at 3·10⁶ beads from ~1.45x to ~1.28x the 3·10⁴ bed's.
#[inline(always)]
fn prefetch_ahead(s: &Shared, shear: &[DVec3], k0: usize, n: usize, base: usize) {
    // A whole vector behind one bounds check, its length known (one loop of unknown length
    // measured 1-2 ns a particle-step slower on the settled bed); lane by lane near the end.
    let ahead = k0 + AHEAD;
    match s.nbr.get(ahead..ahead + n) {
        Some(partners) => prefetch_records(s.b, partners),
        None => prefetch_records(s.b, s.nbr.get(ahead..).unwrap_or_default()),
    }
    // Each pair's history. Asking for every other one, which meets each line as well, cost
    // ~1 ns a particle-step more in the force phase (BENCHMARKS.md).
    for l in 0..n {
        if let Some(h) = shear.get(ahead + l - base) {
            prefetch(h);
        }
    }
}

/// Both ends of each record `b[j]` of `partners`.
#[inline(always)]
fn prefetch_records(b: &[Body], partners: &[u32]) {
    for &j in partners {
        prefetch(&b[j as usize].x);
        prefetch(&b[j as usize].w);
    }
}

/// Position and radius of `slots[l]`, as rows transposed into lanes.
#[inline(always)]
fn position<L: Lanes>(b: &[Body], slots: &[usize]) -> (V3<L>, L) {
    let rows = rows_of::<L, _>(b, slots);
    // SAFETY: `Body` is `repr(C)` and starts with x and r, four consecutive f64.
    let [x, y, z, r] = unsafe { L::columns(&rows[..L::N], false) };
    ([x, y, z], r)
}

/// The separations `xi − xj` in the minimum image, per lane as `MinimumImage::apply`:
/// `if d > half { d -= L } else if d < -half { d += L }`.
#[inline(always)]
fn separation<L: Lanes>(s: &Shared, xi: V3<L>, xj: V3<L>) -> V3<L> {
    let mut d = [xi[0].sub(xj[0]), xi[1].sub(xj[1]), xi[2].sub(xj[2])];
    for (a, half, length) in s.image.periodic_axes() {
        let (h, len) = (L::splat(half), L::splat(length));
        let below = L::select(h.neg().gt(d[a]), d[a].add(len), d[a]);
        d[a] = L::select(d[a].gt(h), d[a].sub(len), below);
    }
    d
}

/// Per lane, whether pair `(i[l], j[l])` is apart: `Shared::contact`'s `dsq >= rsum²` (false
/// for a NaN separation, which counts as touching there).
#[inline(always)]
fn separated<L: Lanes>(s: &Shared, i: &[usize], j: &[usize]) -> L::Mask {
    let (xi, ri) = position::<L>(s.b, i);
    let (xj, rj) = position::<L>(s.b, j);
    let d = separation(s, xi, xj);
    let rsum = ri.add(rj);
    lane_law::dot(d, d).ge(rsum.mul(rsum))
}

/// The two particles of each lane's pair (`i[l]`, `j[l]`); the separation in the minimum
/// image.
#[inline(always)]
pub(super) fn gather<L: Lanes>(s: &Shared, i: &[usize], j: &[usize]) -> PairLanes<L> {
    let (xi, ri, vi, mi, wi) = side::<L>(s.b, i);
    let (xj, rj, vj, mj, wj) = side::<L>(s.b, j);
    let d = separation(s, xi, xj);
    PairLanes {
        d,
        ri,
        rj,
        mi,
        mj,
        vi,
        vj,
        wi,
        wj,
    }
}

impl SlotChunk<'_> {
    /// The chunk's own pairs and walls as `own_pairs` computes them, the pairs' law on `L`'s
    /// lanes, block by block.
    #[inline(always)]
    pub(super) fn own_pairs_lanes<L: Lanes, const VIRIAL: bool>(
        &mut self,
        s: &Shared,
        scratch: &mut Scratch,
    ) {
        let (a, n) = (self.start, self.f.len());
        let base = s.first[a] as usize;
        let cross_k = self.cross_k;
        let (mut cursor, mut from) = (0usize, 0usize);
        while from < n {
            let mut to = from + 1;
            while to < n
                && to - from < BLOCK
                && ((s.first[a + to + 1] - s.first[a + from]) as usize) <= BLOCK
            {
                to += 1;
            }
            scratch.compact::<L>(s, a + from..a + to, &cross_k[cursor..], self.shear, base);
            scratch.evaluate::<L>(s, self.shear, base);
            if scratch.crossing {
                let mut p = 0;
                let block = &*scratch;
                self.own_range::<VIRIAL>(s, from..to, &mut cursor, |k, _, _, _| {
                    (p < block.touching && block.k[p] == k as u32).then(|| {
                        p += 1;
                        block.result(p - 1)
                    })
                });
            } else {
                self.accumulate::<VIRIAL>(s, from..to, scratch);
            }
            from = to;
        }
    }
}
