//! Linked-cell neighbour build: sort particles by cell, list every pair closer than
//! `r_i + r_j + skin`, and carry tangential history over from the previous list.

use glam::DVec3;
use grist_core::{Domain, SimError};

use super::state::ContactState;
use crate::grid::CellGrid;

/// One particle as gathered from its entity for a rebuild.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Gathered {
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

/// Rebuilds `state` from `rows` (any order). Returns, per row, its new slot.
pub(crate) fn rebuild(
    state: &mut ContactState,
    rows: &[Gathered],
    domain: &Domain,
    skin: f64,
    n_walls: usize,
) -> Result<Vec<u32>, SimError> {
    let n = rows.len();
    let r_max = rows.iter().map(|g| g.r).fold(0.0, f64::max);
    let cell = (2.0 * r_max + skin).max(f64::MIN_POSITIVE);
    let l = domain.length();
    for a in 0..3 {
        if domain.periodic[a] && cell >= 0.5 * l[a] && n > 0 {
            return Err(SimError::config(
                "domain",
                format!(
                    "a periodic axis must be longer than twice the contact range 2·r_max + skin = {cell:e} m (axis {a} is {:e} m)",
                    l[a]
                ),
            ));
        }
    }
    let (lo, hi) = rows
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), g| {
            (lo.min(g.x), hi.max(g.x))
        });
    let (lo, hi) = if n == 0 {
        (domain.lo, domain.hi)
    } else {
        (lo, hi)
    };
    let grid = CellGrid::covering(domain, lo, hi, cell, (4 * n).max(64));
    let coords: Vec<[i64; 3]> = rows.iter().map(|g| grid.coords(g.x)).collect();
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by_key(|&k| (grid.index(coords[k as usize]), rows[k as usize].id));

    let old_first = std::mem::take(&mut state.first);
    let old_nbr = std::mem::take(&mut state.nbr);
    let old_shear = std::mem::take(&mut state.shear);
    let old_wall_shear = std::mem::take(&mut state.wall_shear);
    let old_n_walls = state.n_walls;
    let old_len = old_first.len().saturating_sub(1);

    let mut slot_of_row = vec![0u32; n];
    let mut old_slot = vec![u32::MAX; n];
    state.ids.clear();
    state.x.clear();
    state.v.clear();
    state.w.clear();
    state.r.clear();
    state.m.clear();
    state.mat.clear();
    let mut cells = Vec::with_capacity(n);
    for (s, &k) in order.iter().enumerate() {
        let g = &rows[k as usize];
        slot_of_row[k as usize] = s as u32;
        old_slot[s] = if (g.old_slot as usize) < old_len {
            g.old_slot
        } else {
            u32::MAX
        };
        state.ids.push(g.id);
        state.x.push(g.x);
        state.v.push(g.v);
        state.w.push(g.w);
        state.r.push(g.r);
        state.m.push(g.m);
        state.mat.push(g.mat);
        cells.push(grid.index(coords[k as usize]));
    }
    let mut cell_start = vec![0u32; grid.len() + 1];
    for &c in &cells {
        cell_start[c + 1] += 1;
    }
    for c in 0..grid.len() {
        cell_start[c + 1] += cell_start[c];
    }

    let mut first = Vec::with_capacity(n + 1);
    let mut nbr = Vec::with_capacity(n * 8);
    let mut shear = Vec::with_capacity(n * 8);
    first.push(0u32);
    let mut stencil = [0usize; 27];
    for s in 0..n {
        let xs = state.x[s];
        let rs = state.r[s] + skin;
        let count = grid.stencil(coords[order[s] as usize], &mut stencil);
        let start = nbr.len();
        for &q in &stencil[..count] {
            for t in cell_start[q] as usize..cell_start[q + 1] as usize {
                if t <= s {
                    continue;
                }
                let d = domain.minimum_image(xs - state.x[t]);
                let cut = rs + state.r[t];
                if d.length_squared() < cut * cut {
                    nbr.push(t as u32);
                }
            }
        }
        // Deterministic order within a particle's list.
        nbr[start..].sort_unstable();
        for &t in &nbr[start..] {
            shear.push(carried_shear(
                (old_slot[s], old_slot[t as usize]),
                &old_first,
                &old_nbr,
                &old_shear,
            ));
        }
        first.push(nbr.len() as u32);
    }

    // Reverse lists.
    let mut rev_first = vec![0u32; n + 1];
    for &j in &nbr {
        rev_first[j as usize + 1] += 1;
    }
    for j in 0..n {
        rev_first[j + 1] += rev_first[j];
    }
    let mut fill = rev_first.clone();
    let mut rev_pair = vec![0u32; nbr.len()];
    for (k, &j) in nbr.iter().enumerate() {
        rev_pair[fill[j as usize] as usize] = k as u32;
        fill[j as usize] += 1;
    }

    // Wall history follows its particle.
    let mut wall_shear = vec![DVec3::ZERO; n * n_walls];
    if old_n_walls == n_walls {
        for s in 0..n {
            let o = old_slot[s];
            if o != u32::MAX {
                let o = o as usize;
                wall_shear[s * n_walls..(s + 1) * n_walls]
                    .copy_from_slice(&old_wall_shear[o * n_walls..(o + 1) * n_walls]);
            }
        }
    }

    state.reaction_f.clear();
    state.reaction_f.resize(nbr.len(), DVec3::ZERO);
    state.reaction_t.clear();
    state.reaction_t.resize(nbr.len(), DVec3::ZERO);
    state.first = first;
    state.nbr = nbr;
    state.shear = shear;
    state.rev_first = rev_first;
    state.rev_pair = rev_pair;
    state.wall_shear = wall_shear;
    state.n_walls = n_walls;
    state.f.clear();
    state.f.resize(n, DVec3::ZERO);
    state.t.clear();
    state.t.resize(n, DVec3::ZERO);
    state.x_build.clear();
    state.x_build.extend_from_slice(&state.x);
    state.grid = Some(grid);
    state.builds += 1;
    Ok(slot_of_row)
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
