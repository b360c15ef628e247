//! Linked-cell neighbour build: sort particles by cell, list every pair closer than
//! `r_i + r_j + skin`, and carry tangential history over from the previous list.

use glam::DVec3;
use grist_core::{Domain, MinimumImage, SimError, Threads};

use super::state::{Body, ContactState};
use crate::grid::CellGrid;

/// One particle as gathered from its entity for a rebuild.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Gathered {
    pub entity: bevy_ecs::entity::Entity,
    pub id: u64,
    pub x: DVec3,
    pub v: DVec3,
    pub w: DVec3,
    pub r: f64,
    pub m: f64,
    pub mat: u16,
    /// Slot before this build (`u32::MAX` for a new particle).
    pub old_slot: u32,
}

/// The components of one particle entity a neighbour build reads.
pub(crate) type Parts<'a> = (
    bevy_ecs::entity::Entity,
    &'a grist_core::ParticleId,
    &'a grist_core::Position,
    &'a grist_core::Velocity,
    &'a grist_core::Omega,
    &'a grist_core::Radius,
    &'a grist_core::Mass,
    &'a crate::MaterialId,
);

impl Gathered {
    /// The row of a particle's components, with its slot before this build.
    pub(crate) fn of((entity, id, x, v, w, r, m, mat): Parts, old_slot: u32) -> Self {
        Self {
            entity,
            id: id.0,
            x: x.0,
            v: v.0,
            w: w.0,
            r: r.0,
            m: m.0,
            mat: mat.0,
            old_slot,
        }
    }
}

/// Rebuilds `state` from `rows` (any order). Returns, per row, its new slot.
pub(crate) fn rebuild(
    state: &mut ContactState,
    rows: &[Gathered],
    domain: &Domain,
    skin: f64,
    n_walls: usize,
    threads: Threads,
) -> Result<Vec<u32>, SimError> {
    rebuild_in(
        state,
        rows,
        domain,
        skin,
        n_walls,
        threads,
        Frame::of(rows, domain),
    )
}

/// What fixes the cells of a neighbour build, and so the slot order: the box the cells cover
/// (the particles' bounding box along non-periodic axes, m), the particle count that caps the
/// cells, and the largest radius (m), which sizes them. A process that holds part of a bed
/// (its own particles and ghost copies of their neighbours) builds in the frame of the whole
/// bed, so that its slots are in the whole bed's order, restricted to the particles it holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Frame {
    lo: DVec3,
    hi: DVec3,
    count: usize,
    r_max: f64,
}

impl Frame {
    /// The frame of a bed whose particle centres lie in `lo..hi` (m), `count` particles,
    /// the largest of radius `r_max` (m).
    pub(crate) fn new(lo: DVec3, hi: DVec3, count: usize, r_max: f64) -> Self {
        let (lo, hi) = if count == 0 {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            (lo, hi)
        };
        Self {
            lo,
            hi,
            count,
            r_max,
        }
    }

    /// The largest radius, m.
    pub(crate) fn r_max(&self) -> f64 {
        self.r_max
    }

    /// The frame of a build of `rows` alone (the domain's box when there are none).
    pub(crate) fn of(rows: &[Gathered], domain: &Domain) -> Self {
        let (lo, hi) = if rows.is_empty() {
            (domain.lo, domain.hi)
        } else {
            rows.iter()
                .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), g| {
                    (lo.min(g.x), hi.max(g.x))
                })
        };
        Self {
            lo,
            hi,
            count: rows.len(),
            r_max: rows.iter().map(|g| g.r).fold(0.0, f64::max),
        }
    }
}

/// [`rebuild`] in the cells of `frame` (a whole bed's, for a process holding part of it).
pub(crate) fn rebuild_in(
    state: &mut ContactState,
    rows: &[Gathered],
    domain: &Domain,
    skin: f64,
    n_walls: usize,
    threads: Threads,
    frame: Frame,
) -> Result<Vec<u32>, SimError> {
    rebuild_with_ghosts(state, rows, &[], domain, skin, n_walls, threads, frame)
}

/// [`rebuild_in`] of a process's part of a bed: `ghost[k]` says that row `k` is a ghost copy
/// of another process's particle (empty: none is). The list leaves out the pairs of two
/// ghosts, which no owned particle feels (a ghost that becomes owned brings its histories),
/// and [`ContactState::ghost`] marks the ghosts' slots.
pub(crate) fn rebuild_with_ghosts(
    state: &mut ContactState,
    rows: &[Gathered],
    ghost: &[bool],
    domain: &Domain,
    skin: f64,
    n_walls: usize,
    threads: Threads,
    frame: Frame,
) -> Result<Vec<u32>, SimError> {
    let n = rows.len();
    check_range(domain, frame.r_max, skin, frame.count)?;
    let bins = Bins::of(rows, domain, &frame, skin);
    let old = Old {
        first: std::mem::take(&mut state.first),
        nbr: std::mem::take(&mut state.nbr),
        shear: std::mem::take(&mut state.shear),
        wall_shear: std::mem::take(&mut state.wall_shear),
        n_walls: state.n_walls,
    };
    let (slot_of_row, old_slot) = fill_slots(state, rows, &bins.order, old.len());
    state.ghost.clear();
    if !ghost.is_empty() {
        state.ghost.resize(n, false);
        for (k, &s) in slot_of_row.iter().enumerate() {
            state.ghost[s as usize] = ghost[k];
        }
    }
    let search = Search {
        ghost: &state.ghost,
        b: &state.bodies,
        coords: &bins.coords,
        order: &bins.order,
        old_slot: &old_slot,
        cell_start: &bins.cell_start,
        grid: &bins.grid,
        image: domain.image(),
        skin,
        old_first: &old.first,
        old_nbr: &old.nbr,
        old_shear: &old.shear,
    };
    (state.first, state.nbr, state.shear) = search.all(n, threads);
    state.wall_shear = old.wall_history(&old_slot, n_walls);
    state.n_walls = n_walls;
    state.f.clear();
    state.f.resize(n, DVec3::ZERO);
    state.t.clear();
    state.t.resize(n, DVec3::ZERO);
    state.x_build.clear();
    state.x_build.extend(state.bodies.iter().map(|b| b.x));
    state.grid = Some(bins.grid);
    state.builds += 1;
    Ok(slot_of_row)
}

/// Refuses a periodic axis shorter than twice the contact range `2·r_max + skin` (a pair
/// would meet itself or the same partner twice).
fn check_range(domain: &Domain, r_max: f64, skin: f64, n: usize) -> Result<(), SimError> {
    match super::periodic_axis_too_short(domain, r_max, skin) {
        Some((a, range, l)) if n > 0 => Err(SimError::config(
            "domain",
            format!(
                "a periodic axis must be longer than twice the contact range 2·r_max + skin = {range:e} m (axis {a} is {l:e} m)"
            ),
        )),
        _ => Ok(()),
    }
}

/// The rows binned into the cells of a grid: the slot order is by cell, then by id.
struct Bins {
    grid: CellGrid,
    /// Each row's cell coordinates.
    coords: Vec<[i64; 3]>,
    /// `order[cell_start[c]..cell_start[c+1]]`: the rows of cell `c`.
    cell_start: Vec<u32>,
    /// The rows in slot order.
    order: Vec<u32>,
}

impl Bins {
    /// Bins `rows` into the cells of `frame` (side `2·r_max + skin`, m, over its box): a
    /// counting sort by cell, stable over rows in id order, so that the order does not depend
    /// on the order entities are stored in.
    fn of(rows: &[Gathered], domain: &Domain, frame: &Frame, skin: f64) -> Self {
        let n = rows.len();
        let cell = (2.0 * frame.r_max + skin).max(f64::MIN_POSITIVE);
        let grid = CellGrid::covering(domain, frame.lo, frame.hi, cell, (4 * frame.count).max(64));
        let coords: Vec<[i64; 3]> = rows.iter().map(|g| grid.coords(g.x)).collect();
        let mut by_id: Vec<u32> = (0..n as u32).collect();
        if !rows.windows(2).all(|w| w[0].id < w[1].id) {
            by_id.sort_unstable_by_key(|&k| rows[k as usize].id);
        }
        let mut cell_start = vec![0u32; grid.len() + 1];
        for c in &coords {
            cell_start[grid.index(*c) + 1] += 1;
        }
        for c in 0..grid.len() {
            cell_start[c + 1] += cell_start[c];
        }
        let mut order = vec![0u32; n];
        let mut fill = cell_start.clone();
        for &k in &by_id {
            let c = grid.index(coords[k as usize]);
            order[fill[c] as usize] = k;
            fill[c] += 1;
        }
        Self {
            grid,
            coords,
            cell_start,
            order,
        }
    }
}

/// The lists of the previous build, whose histories carry over.
struct Old {
    first: Vec<u32>,
    nbr: Vec<u32>,
    shear: Vec<DVec3>,
    wall_shear: Vec<DVec3>,
    n_walls: usize,
}

impl Old {
    /// Number of slots of the previous build.
    fn len(&self) -> usize {
        self.first.len().saturating_sub(1)
    }

    /// The wall histories of the new slots: each follows its particle from its old slot
    /// (none when the walls changed).
    fn wall_history(&self, old_slot: &[u32], n_walls: usize) -> Vec<DVec3> {
        let n = old_slot.len();
        let mut wall_shear = vec![DVec3::ZERO; n * n_walls];
        if self.n_walls != n_walls {
            return wall_shear;
        }
        for (s, &o) in old_slot.iter().enumerate() {
            if o != u32::MAX {
                let o = o as usize;
                wall_shear[s * n_walls..(s + 1) * n_walls]
                    .copy_from_slice(&self.wall_shear[o * n_walls..(o + 1) * n_walls]);
            }
        }
        wall_shear
    }
}

/// Fills the slots of `state` (ids, entities, bodies) in `order`. Returns each row's new
/// slot, and each slot's slot in the previous build of `old_len` slots (`u32::MAX` for a
/// particle that had none).
fn fill_slots(
    state: &mut ContactState,
    rows: &[Gathered],
    order: &[u32],
    old_len: usize,
) -> (Vec<u32>, Vec<u32>) {
    let n = rows.len();
    let mut slot_of_row = vec![0u32; n];
    let mut old_slot = vec![u32::MAX; n];
    state.ids.clear();
    state.entities.clear();
    state.bodies.clear();
    for (s, &k) in order.iter().enumerate() {
        let g = &rows[k as usize];
        slot_of_row[k as usize] = s as u32;
        if (g.old_slot as usize) < old_len {
            old_slot[s] = g.old_slot;
        }
        state.ids.push(g.id);
        state.entities.push(g.entity);
        state.bodies.push(Body {
            x: g.x,
            r: g.r,
            v: g.v,
            m: g.m,
            w: g.w,
            mat: g.mat,
        });
    }
    (slot_of_row, old_slot)
}

/// What the pair search reads.
struct Search<'a> {
    /// Whether each slot is a ghost (empty: none is).
    ghost: &'a [bool],
    b: &'a [Body],
    coords: &'a [[i64; 3]],
    order: &'a [u32],
    old_slot: &'a [u32],
    cell_start: &'a [u32],
    grid: &'a CellGrid,
    image: MinimumImage,
    skin: f64,
    old_first: &'a [u32],
    old_nbr: &'a [u32],
    old_shear: &'a [DVec3],
}

/// The pairs found for a range of slots.
#[derive(Default)]
struct SearchOut {
    range: (usize, usize),
    nbr: Vec<u32>,
    shear: Vec<DVec3>,
    /// End of each slot's list within `nbr`.
    ends: Vec<u32>,
}

impl Search<'_> {
    /// The pair search of `n` slots, in parallel over contiguous slot ranges, concatenated in
    /// slot order: the CSR offsets, the partners and their carried histories.
    fn all(&self, n: usize, threads: Threads) -> (Vec<u32>, Vec<u32>, Vec<DVec3>) {
        let chunks = if threads.is_serial() {
            1
        } else {
            threads.0 * 4
        };
        let mut outs: Vec<SearchOut> = (0..chunks)
            .map(|c| SearchOut {
                range: (n * c / chunks, n * (c + 1) / chunks),
                ..SearchOut::default()
            })
            .collect();
        threads.run_chunks(outs.iter_mut(), |out| self.run(out));
        let mut first = Vec::with_capacity(n + 1);
        first.push(0u32);
        let total: usize = outs.iter().map(|o| o.nbr.len()).sum();
        let mut nbr = Vec::with_capacity(total);
        let mut shear = Vec::with_capacity(total);
        for o in &outs {
            let base = nbr.len() as u32;
            first.extend(o.ends.iter().map(|e| base + e));
            nbr.extend_from_slice(&o.nbr);
            shear.extend_from_slice(&o.shear);
        }
        (first, nbr, shear)
    }

    fn run(&self, out: &mut SearchOut) {
        let mut stencil = [(0usize, 0usize); 18];
        let (mut count, mut cell) = (0, None);
        for s in out.range.0..out.range.1 {
            let xs = self.b[s].x;
            let rs = self.b[s].r + self.skin;
            // Slots are grouped by cell: the stencil changes only with the cell.
            let c = self.coords[self.order[s] as usize];
            if cell != Some(c) {
                count = self.grid.stencil_runs(c, &mut stencil);
                cell = Some(c);
            }
            let start = out.nbr.len();
            // A ghost lists no other ghost.
            let ghosts_only = self.ghost.get(s).copied().unwrap_or(false);
            // Every candidate written, the list's end moved past the near ones only: no
            // branch on the distance test, which goes either way.
            let ranges = stencil[..count].iter().map(|&(q0, q1)| {
                let (c0, c1) = (self.cell_start[q0] as usize, self.cell_start[q1] as usize);
                c0.max(s + 1)..c1.max(s + 1)
            });
            let candidates: usize = ranges.clone().map(|r| r.len()).sum();
            out.nbr.resize(start + candidates, 0);
            let mut end = start;
            for range in ranges {
                for t in range {
                    let d = self.image.apply(xs - self.b[t].x);
                    let cut = rs + self.b[t].r;
                    out.nbr[end] = t as u32;
                    let near = d.length_squared() < cut * cut;
                    end += (near && !(ghosts_only && self.ghost[t])) as usize;
                }
            }
            out.nbr.truncate(end);
            // Deterministic order within a particle's list (already sorted unless a periodic
            // wrap put a high cell first).
            if !out.nbr[start..].is_sorted() {
                out.nbr[start..].sort_unstable();
            }
            for &t in &out.nbr[start..] {
                out.shear.push(carried_shear(
                    (self.old_slot[s], self.old_slot[t as usize]),
                    self.old_first,
                    self.old_nbr,
                    self.old_shear,
                ));
            }
            out.ends.push(out.nbr.len() as u32);
        }
    }
}

/// The history of the pair of old slots `(a, b)` from `a`'s side, or zero when the pair was not
/// listed before (or either particle is new).
fn carried_shear((a, b): (u32, u32), first: &[u32], nbr: &[u32], shear: &[DVec3]) -> DVec3 {
    if a == u32::MAX || b == u32::MAX {
        return DVec3::ZERO;
    }
    let find = |i: u32, j: u32| {
        let range = first[i as usize] as usize..first[i as usize + 1] as usize;
        nbr[range.clone()]
            .binary_search(&j)
            .ok()
            .map(|p| shear[range.start + p])
    };
    if let Some(s) = find(a, b) {
        s
    } else if let Some(s) = find(b, a) {
        -s
    } else {
        DVec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grist_core::{CounterRng, RngStream};

    /// `n` beads of radii 0.2–0.5 mm at random in a 1 cm box, periodic along x and y.
    fn beads(n: usize, seed: u64) -> (Vec<Gathered>, Domain) {
        let domain = Domain::new(DVec3::ZERO, DVec3::splat(0.01), [true, true, false]);
        let mut rng = CounterRng::new(seed, 0, 0, RngStream::User);
        let mut u = move || rng.uniform();
        let rows = (0..n)
            .map(|k| Gathered {
                entity: bevy_ecs::entity::Entity::PLACEHOLDER,
                id: k as u64,
                x: DVec3::new(u(), u(), u()) * 0.01,
                v: DVec3::ZERO,
                w: DVec3::ZERO,
                r: 2e-4 + 3e-4 * u(),
                m: 1e-6,
                mat: 0,
                old_slot: u32::MAX,
            })
            .collect();
        (rows, domain)
    }

    /// The listed pairs by particle id, each once, smaller id first.
    fn listed(state: &ContactState) -> Vec<(u64, u64)> {
        let mut out: Vec<(u64, u64)> = state.pairs().map(|(i, j, _)| state.id_pair(i, j)).collect();
        out.sort_unstable();
        out
    }

    /// The linked-cell build lists exactly the pairs closer than `r_i + r_j + skin` across
    /// the periodic boundaries (minimum image), each once, as the all-pairs search does; and
    /// the same list on one and two threads.
    #[test]
    fn the_list_is_every_pair_within_range_once() {
        Threads(2).init_pool();
        let skin = 2e-4;
        let (rows, domain) = beads(600, 3);
        let mut state = ContactState::default();
        rebuild(&mut state, &rows, &domain, skin, 0, Threads(1)).unwrap();
        let got = listed(&state);
        let image = domain.image();
        let mut want = Vec::new();
        for a in 0..rows.len() {
            for b in a + 1..rows.len() {
                let d = image.apply(rows[a].x - rows[b].x).length();
                if d < rows[a].r + rows[b].r + skin {
                    want.push((rows[a].id, rows[b].id));
                }
            }
        }
        assert!(want.len() > 500, "{} pairs: too few to test", want.len());
        let mut unique = got.clone();
        unique.dedup();
        assert_eq!(unique.len(), got.len(), "a pair listed twice");
        assert_eq!(got, want);
        let mut two = ContactState::default();
        rebuild(&mut two, &rows, &domain, skin, 0, Threads(2)).unwrap();
        assert_eq!(
            (&two.ids, &two.first, &two.nbr),
            (&state.ids, &state.first, &state.nbr)
        );
    }

    /// The slots do not depend on the order the rows come in, and a rebuild carries each
    /// pair's tangential history to the pair's new place in the list.
    #[test]
    fn slots_are_canonical_and_history_follows_its_pair() {
        let (rows, domain) = beads(300, 4);
        let mut state = ContactState::default();
        let slots = rebuild(&mut state, &rows, &domain, 2e-4, 0, Threads(1)).unwrap();
        let mut reversed = rows.clone();
        reversed.reverse();
        let mut other = ContactState::default();
        rebuild(&mut other, &reversed, &domain, 2e-4, 0, Threads(1)).unwrap();
        assert_eq!((&other.ids, &other.nbr), (&state.ids, &state.nbr));
        // Mark each pair's history with its ids, move every bead a little, rebuild.
        let marks: Vec<(u64, u64)> = state
            .pairs()
            .map(|(i, j, _)| (state.ids[i], state.ids[j]))
            .collect();
        for (k, &(a, b)) in marks.iter().enumerate() {
            state.shear[k] = DVec3::new(a as f64, b as f64, 1.0);
        }
        let moved: Vec<Gathered> = rows
            .iter()
            .zip(&slots)
            .map(|(g, &s)| Gathered {
                x: domain.wrap(g.x + DVec3::new(3e-5, -2e-5, 1e-5)),
                old_slot: s,
                ..*g
            })
            .collect();
        rebuild(&mut state, &moved, &domain, 2e-4, 0, Threads(1)).unwrap();
        let mut carried = 0;
        for (i, j, k) in state.pairs() {
            let h = state.shear[k];
            if h != DVec3::ZERO {
                let (a, b) = (state.ids[i], state.ids[j]);
                // Listed the other way round now, the history is the opposite vector.
                let (fa, fb) = (a as f64, b as f64);
                let same = h == DVec3::new(fa, fb, 1.0);
                let swapped = h == -DVec3::new(fb, fa, 1.0);
                assert!(same || swapped, "{a}-{b}: {h}");
                carried += 1;
            }
        }
        assert!(carried > marks.len() / 2, "{carried} of {}", marks.len());
    }
}
