//! The contact loop over the dense buffers, split into contiguous chunks of slots that run in
//! parallel without changing a single bit of the result.
//!
//! Serially, slots are visited in order; each pair `(i, j > i)` of the half list is computed
//! once, its force added to `i` in a register and its reaction added to `j` directly. So every
//! particle's force is: reactions from lower slots in increasing order, then its own pairs in
//! list order, then walls. In parallel each chunk does exactly this for the pairs inside it;
//! the few pairs that cross into a later chunk are computed first (phase 1) and stored, then
//! folded in at the same positions of the same order (phase 2). Any number of chunks gives the
//! serial bits.

use glam::DVec3;
use grist_core::{Domain, MinimumImage, Threads};

use super::virial::{Sym6, sym_outer};
use super::{
    law::{ContactInput, ContactModel},
    mesh_near::MeshNear,
    state::{Body, ContactState},
};
use crate::{material::Materials, wall::Wall};

mod blocks;
mod lane_law;
pub mod path;
mod sums;
mod walls;

pub(crate) use blocks::Scratch;
use path::KernelPath;

/// Chunks per thread (more balance the load, but add crossing pairs).
const CHUNKS_PER_THREAD: usize = 1;

/// The chunking of the slots and the pairs that cross chunk boundaries.
#[derive(Clone, Debug, Default)]
pub(crate) struct ChunkPlan {
    /// Thread count and neighbour build this plan was made for.
    made_for: Option<(usize, u64)>,
    /// Slot ranges `[a, b)`.
    ranges: Vec<(usize, usize)>,
    /// Crossing pairs (pair index), grouped by chunk, increasing.
    cross_k: Vec<u32>,
    /// The first slot of each crossing pair.
    cross_i: Vec<u32>,
    /// `cross_k[cross_start[c]..cross_start[c+1]]` are owned by chunk `c`.
    cross_start: Vec<u32>,
    /// `xrev[xrev_first[j]..xrev_first[j+1]]`: positions in `cross_k` whose second slot is `j`,
    /// increasing.
    xrev_first: Vec<u32>,
    xrev: Vec<u32>,
    /// Results of the crossing pairs.
    cross_out: Vec<PairResult>,
}

/// Force and torque on both particles of one pair, and the contact geometry the virial needs.
#[derive(Clone, Copy, Debug, Default)]
struct PairResult {
    fi: DVec3,
    ti: DVec3,
    fj: DVec3,
    tj: DVec3,
    /// Unit normal from `j` to `i`.
    normal: DVec3,
    /// Overlap, m.
    overlap: f64,
}

impl PairResult {
    /// The virial terms `b ⊗ f` of the pair for `i` (radius `ri`) and for `j` (radius `rj`),
    /// the contact point in the middle of the overlap: with `b_i = −(r_i − δ/2)·n`,
    /// `b_j = (r_j − δ/2)·n` and `f_j = −f_i`, both are multiples of `sym(−n ⊗ f_i)`.
    #[inline(always)]
    fn virials(&self, ri: f64, rj: f64) -> (Sym6, Sym6) {
        let s = sym_outer(-self.normal, self.fi);
        let (a, b) = (ri - 0.5 * self.overlap, rj - 0.5 * self.overlap);
        (s.map(|x| a * x), s.map(|x| b * x))
    }
}

/// `acc += t`, componentwise.
#[inline(always)]
fn add6(acc: &mut Sym6, t: Sym6) {
    for (a, b) in acc.iter_mut().zip(t) {
        *a += b;
    }
}

impl ChunkPlan {
    /// Splits the slots of the list `first`, `nbr` of build `build` for `threads`, and
    /// writes the first slot of every listed pair into `owner`; nothing when already made.
    fn make(
        &mut self,
        (first, nbr): (&[u32], &[u32]),
        owner: &mut Vec<u32>,
        threads: Threads,
        build: u64,
    ) {
        if self.made_for == Some((threads.0, build)) {
            return;
        }
        let n = first.len() - 1;
        self.ranges = threads.balanced_ranges(first, CHUNKS_PER_THREAD);
        self.cross_k.clear();
        self.cross_i.clear();
        self.cross_start.clear();
        self.cross_start.push(0);
        for &(a, b) in &self.ranges {
            for i in a..b {
                for k in first[i]..first[i + 1] {
                    if nbr[k as usize] as usize >= b {
                        self.cross_k.push(k);
                        self.cross_i.push(i as u32);
                    }
                }
            }
            self.cross_start.push(self.cross_k.len() as u32);
        }
        self.xrev_first.clear();
        self.xrev_first.resize(n + 1, 0);
        for &k in &self.cross_k {
            self.xrev_first[nbr[k as usize] as usize + 1] += 1;
        }
        for j in 0..n {
            self.xrev_first[j + 1] += self.xrev_first[j];
        }
        let mut fill = self.xrev_first.clone();
        self.xrev.clear();
        self.xrev.resize(self.cross_k.len(), 0);
        for (p, &k) in self.cross_k.iter().enumerate() {
            let j = nbr[k as usize] as usize;
            self.xrev[fill[j] as usize] = p as u32;
            fill[j] += 1;
        }
        self.cross_out.clear();
        self.cross_out
            .resize(self.cross_k.len(), PairResult::default());
        owner.clear();
        for i in 0..n {
            let count = (first[i + 1] - first[i]) as usize;
            owner.extend(std::iter::repeat_n(i as u32, count));
        }
        self.made_for = Some((threads.0, build));
    }
}

/// Everything the loops read.
struct Shared<'a> {
    b: &'a [Body],
    first: &'a [u32],
    nbr: &'a [u32],
    /// The first slot of each listed pair.
    owner: &'a [u32],
    image: MinimumImage,
    materials: &'a Materials,
    walls: &'a [Wall],
    /// Width of a slot's row of wall histories.
    wall_columns: usize,
    /// Number of mesh walls: the width of a slot's row of mesh loads.
    meshes: usize,
    /// The mesh neighbour lists, when they hold what the slots can touch now.
    near: Option<&'a MeshNear>,
    /// The walls each slot may touch, and the walls whose flags hold now.
    reach: &'a super::wall_reach::WallReach,
    reach_holds: u64,
    /// The slots' positions at the last neighbour build, m (the lists are made from them).
    x_build: &'a [DVec3],
    model: ContactModel,
    dt: f64,
}

impl Shared<'_> {
    /// The contact of pair `(i, j)` for both particles, updating its tangential history, or
    /// `None` (and the history cleared) when the two do not touch. One pair at a time:
    /// batching the separations to take the square roots and divisions in vectors was
    /// slower (BENCHMARKS.md).
    #[inline(always)]
    fn contact(&self, i: usize, j: usize, shear: &mut DVec3) -> Option<PairResult> {
        let (bi, bj) = (&self.b[i], &self.b[j]);
        let d = self.image.apply(bi.x - bj.x);
        let rsum = bi.r + bj.r;
        let dsq = d.length_squared();
        if dsq >= rsum * rsum {
            *shear = DVec3::ZERO;
            return None;
        }
        let dist = dsq.sqrt();
        let overlap = rsum - dist;
        let normal = d * (1.0 / dist);
        let input = ContactInput {
            overlap,
            normal,
            r_star: bi.r * bj.r / rsum,
            m_star: bi.m * bj.m / (bi.m + bj.m),
            v_rel: bi.v - bj.v,
            spin: bi.r * bi.w + bj.r * bj.w,
            omega_rel: bi.w - bj.w,
        };
        let coeff = self.materials.pair(bi.mat, bj.mat);
        let out = self.model.force(coeff, &input, shear, self.dt);
        let nxt = normal.cross(out.tangential);
        Some(PairResult {
            fi: out.force,
            ti: -bi.r * nxt + out.rolling_torque,
            fj: -out.force,
            tj: -bj.r * nxt - out.rolling_torque,
            normal,
            overlap,
        })
    }
}

struct CrossChunk<'a> {
    k: &'a [u32],
    i: &'a [u32],
    out: &'a mut [PairResult],
    /// The chunk's part of the pair histories, starting at pair `shear_base`.
    shear: &'a mut [DVec3],
    shear_base: usize,
}

struct SlotChunk<'a> {
    start: usize,
    /// The first slot (counted from `start`) whose force has not been started yet: each
    /// slot's force starts from the reactions of earlier chunks' crossing pairs when it is
    /// first needed (its own sum, or a reaction from a lower slot), so that no pass over
    /// the chunk's forces comes before its pairs.
    ready: usize,
    /// The results of phase 1.
    crossed: Crossed<'a>,
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
    /// Whether each slot's sums were stored (`ContactState::pushed`).
    pushed: &'a mut [bool],
    /// Virials (empty unless computed).
    w: &'a mut [Sym6],
    shear: &'a mut [DVec3],
    wall_shear: &'a mut [DVec3],
    /// The chunk's rows of mesh loads.
    mesh_loads: &'a mut [[DVec3; 2]],
    /// Crossing pairs owned by this chunk (pair indices and results).
    cross_k: &'a [u32],
    cross_base: usize,
}

/// Computes every contact force and torque into `state.f` and `state.t` (each slot's marked
/// in `state.pushed`), and with `VIRIAL` the contact virial of every slot into
/// `state.virial`, in the same order as the forces (so its bits do not depend on the thread
/// count either).
pub(crate) fn compute_forces<const VIRIAL: bool>(
    state: &mut ContactState,
    domain: &Domain,
    materials: &Materials,
    walls: &[Wall],
    model: ContactModel,
    dt: f64,
    threads: Threads,
) {
    let n = state.len();
    if n == 0 {
        return;
    }
    let list = (&state.first[..], &state.nbr[..]);
    (state.plan).make(list, &mut state.owner, threads, state.builds);
    let shared = Shared {
        b: &state.bodies,
        first: &state.first,
        nbr: &state.nbr,
        owner: &state.owner,
        image: domain.image(),
        materials,
        walls,
        wall_columns: walls.iter().map(Wall::history_width).sum(),
        meshes: (walls.iter())
            .filter(|w| matches!(w.shape, crate::WallShape::Mesh { .. }))
            .count(),
        near: (state.mesh_near.valid(state, walls)).then_some(&state.mesh_near),
        x_build: &state.x_build,
        reach: &state.wall_reach,
        reach_holds: state.wall_reach.holding(state, walls),
        model,
        dt,
    };
    // Phase 1: crossing pairs.
    cross_pairs(&mut state.plan, &mut state.shear, &shared, threads);
    // Phase 2: every chunk in slot order.
    if VIRIAL {
        state.virial.clear();
        state.virial.resize(n, [0.0; 6]);
    }
    state.mesh_loads.resize(n * shared.meshes, [DVec3::ZERO; 2]);
    state.pushed.resize(n, false);
    let slots = Slots {
        f: &mut state.f,
        t: &mut state.t,
        pushed: &mut state.pushed,
        virial: &mut state.virial,
        shear: &mut state.shear,
        wall_shear: &mut state.wall_shear,
        mesh_loads: &mut state.mesh_loads,
    };
    state
        .scratch
        .resize_with(state.plan.ranges.len(), Scratch::default);
    let crossed = Crossed::of(&state.plan);
    let chunks =
        slot_chunks::<VIRIAL>(&state.plan, &shared, crossed, slots).zip(&mut state.scratch);
    let path = state.kernel;
    #[allow(unsafe_code)] // The AVX2 and AVX-512 entries, after detection.
    threads.run_chunks(chunks, |(mut c, scratch)| {
        match path {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `KernelPath::Avx2` is only chosen where the CPU has AVX2.
            KernelPath::Avx2 => unsafe {
                own_pairs_avx2::<VIRIAL>(&mut c, &shared, scratch);
            },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `KernelPath::Avx512` is only chosen where the CPU has AVX-512F and VL.
            KernelPath::Avx512 => unsafe {
                own_pairs_avx512::<VIRIAL>(&mut c, &shared, scratch);
            },
            _ => c.own_pairs::<VIRIAL>(&shared),
        }
    });
}

/// The chunk's own pairs with the law on AVX2 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn own_pairs_avx2<const VIRIAL: bool>(c: &mut SlotChunk, shared: &Shared, scratch: &mut Scratch) {
    c.own_pairs_lanes::<super::lanes::avx2::F64x4, VIRIAL>(shared, scratch);
}

/// The chunk's own pairs with the law on AVX-512 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
fn own_pairs_avx512<const VIRIAL: bool>(c: &mut SlotChunk, shared: &Shared, scratch: &mut Scratch) {
    c.own_pairs_lanes::<super::lanes::avx512::F64x8, VIRIAL>(shared, scratch);
}

/// Phase 1: the pairs that cross into a later chunk, each computed by the chunk of its first
/// slot into `plan.cross_out`, in parallel.
fn cross_pairs(plan: &mut ChunkPlan, shear: &mut [DVec3], shared: &Shared, threads: Threads) {
    if plan.cross_k.is_empty() {
        return;
    }
    let (cross_k, cross_i, cross_start) = (&plan.cross_k, &plan.cross_i, &plan.cross_start);
    let mut rest = (&mut plan.cross_out[..], shear);
    let mut shear_at = 0usize;
    let chunks = plan.ranges.iter().enumerate().map(|(c, &(a, b))| {
        let (out, shear) = std::mem::take(&mut rest);
        let (p0, p1) = (cross_start[c] as usize, cross_start[c + 1] as usize);
        let (o0, o1) = out.split_at_mut(p1 - p0);
        let (k0, k1) = (shared.first[a] as usize, shared.first[b] as usize);
        debug_assert_eq!(k0, shear_at);
        let (s0, s1) = shear.split_at_mut(k1 - k0);
        (rest, shear_at) = ((o1, s1), k1);
        CrossChunk {
            k: &cross_k[p0..p1],
            i: &cross_i[p0..p1],
            out: o0,
            shear: s0,
            shear_base: k0,
        }
    });
    threads.run_chunks(chunks, |c| {
        for ((&k, &i), o) in c.k.iter().zip(c.i).zip(c.out.iter_mut()) {
            let j = shared.nbr[k as usize] as usize;
            *o = shared
                .contact(i as usize, j, &mut c.shear[k as usize - c.shear_base])
                .unwrap_or_default();
        }
    });
}

/// The per-slot arrays phase 2 writes, before they are split into chunks.
struct Slots<'a> {
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
    pushed: &'a mut [bool],
    /// Empty unless `VIRIAL`.
    virial: &'a mut [Sym6],
    shear: &'a mut [DVec3],
    wall_shear: &'a mut [DVec3],
    mesh_loads: &'a mut [[DVec3; 2]],
}

/// Splits the per-slot arrays along the plan's slot ranges: one [`SlotChunk`] per range, in
/// order (an iterator: no allocation a step).
fn slot_chunks<'a, const VIRIAL: bool>(
    plan: &'a ChunkPlan,
    shared: &'a Shared,
    crossed: Crossed<'a>,
    slots: Slots<'a>,
) -> impl Iterator<Item = SlotChunk<'a>> {
    let (nw, meshes) = (shared.wall_columns, shared.meshes);
    let Slots {
        f,
        t,
        pushed,
        virial,
        shear,
        wall_shear,
        mesh_loads,
    } = slots;
    let mut rest = (f, t, pushed, virial, shear, wall_shear, mesh_loads);
    plan.ranges.iter().enumerate().map(move |(c, &(a, b))| {
        let (f, t, p, w, sh, ws, ml) = std::mem::take(&mut rest);
        let (f0, f1) = f.split_at_mut(b - a);
        let (t0, t1) = t.split_at_mut(b - a);
        let (q0, q1) = p.split_at_mut(b - a);
        let (v0, v1) = if VIRIAL {
            w.split_at_mut(b - a)
        } else {
            (&mut [][..], w)
        };
        let np = (shared.first[b] - shared.first[a]) as usize;
        let (s0, s1) = sh.split_at_mut(np);
        let (w0, w1) = ws.split_at_mut((b - a) * nw);
        let (m0, m1) = ml.split_at_mut((b - a) * meshes);
        let (p0, p1) = (
            plan.cross_start[c] as usize,
            plan.cross_start[c + 1] as usize,
        );
        rest = (f1, t1, q1, v1, s1, w1, m1);
        SlotChunk {
            start: a,
            ready: 0,
            crossed,
            f: f0,
            t: t0,
            pushed: q0,
            w: v0,
            shear: s0,
            wall_shear: w0,
            mesh_loads: m0,
            cross_k: &plan.cross_k[p0..p1],
            cross_base: p0,
        }
    })
}

/// The results of phase 1 as phase 2 reads them.
#[derive(Clone, Copy)]
struct Crossed<'a> {
    /// Result of each crossing pair.
    out: &'a [PairResult],
    /// `rev[rev_first[j]..rev_first[j+1]]`: the crossing pairs whose second slot is `j`.
    rev_first: &'a [u32],
    rev: &'a [u32],
    /// The first slot of each crossing pair.
    i: &'a [u32],
}

impl<'a> Crossed<'a> {
    fn of(plan: &'a ChunkPlan) -> Self {
        Self {
            out: &plan.cross_out,
            rev_first: &plan.xrev_first,
            rev: &plan.xrev,
            i: &plan.cross_i,
        }
    }
}

impl SlotChunk<'_> {
    /// Adds each slot's own pairs in list order (a crossing pair's result from phase 1, its
    /// reaction left to the later chunk; any other pair's reaction added to its second slot
    /// here), then its walls.
    #[inline(always)]
    fn own_pairs<const VIRIAL: bool>(&mut self, shared: &Shared) {
        let mut cursor = 0;
        let slots = 0..self.f.len();
        self.own_range::<VIRIAL>(shared, slots, &mut cursor, |_, i, j, shear| {
            shared.contact(i, j, shear)
        });
    }

    /// `own_pairs` for the chunk's slots `slots` (counted from the chunk's start), the
    /// crossing pairs from `cross_k[cursor..]` on; `own(k, i, j, shear)` is the result of
    /// listed pair `k` of slots `(i, j)`, not a crossing pair, given its history (`None` when
    /// they do not touch).
    #[inline(always)]
    fn own_range<const VIRIAL: bool>(
        &mut self,
        shared: &Shared,
        slots: std::ops::Range<usize>,
        cursor: &mut usize,
        mut own: impl FnMut(usize, usize, usize, &mut DVec3) -> Option<PairResult>,
    ) {
        let a = self.start;
        let pair_base = shared.first[a] as usize;
        for li in slots {
            let i = a + li;
            let mut sum = self.slot_sum::<VIRIAL>(shared, li);
            for k in shared.first[i] as usize..shared.first[i + 1] as usize {
                let j = shared.nbr[k] as usize;
                if self.cross_k.get(*cursor) == Some(&(k as u32)) {
                    // Computed in phase 1; its reaction on `j` is folded in by `j`'s chunk.
                    let o = self.crossed.out[self.cross_base + *cursor];
                    *cursor += 1;
                    let w = if VIRIAL {
                        o.virials(sum.r, shared.b[j].r).0
                    } else {
                        [0.0; 6]
                    };
                    sum.add::<VIRIAL>(&o, w);
                } else if let Some(o) = own(k, i, j, &mut self.shear[k - pair_base]) {
                    self.add_pair::<VIRIAL>(&mut sum, shared, j, &o);
                }
            }
            self.finish_slot::<VIRIAL>(shared, li, sum);
        }
    }
}

#[cfg(test)]
mod lane_tests;
#[cfg(test)]
mod tests;
