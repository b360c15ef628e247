//! A linked-cell grid over the domain: cell lookup and the 27-cell stencil, with periodic wrap.

use glam::DVec3;
use grist_core::Domain;

/// Uniform cells of edge at least `min_size` covering the domain. Along non-periodic axes a
/// point outside the domain falls into the nearest edge cell, which keeps every pair closer
/// than one cell edge in the same or an adjacent cell.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CellGrid {
    lo: DVec3,
    inv_h: DVec3,
    n: [i64; 3],
    periodic: [bool; 3],
    /// The axes from fastest to slowest in the linear cell index: the axis with the fewest
    /// cells varies fastest, so that a cell's neighbours along the other two lie as few
    /// cells (and slots) away as the grid allows. Grids saved before the field index x
    /// fastest.
    #[serde(default = "x_fastest")]
    order: [usize; 3],
}

/// The index order of grids saved before [`CellGrid`] chose its order: x, then y, then z.
fn x_fastest() -> [usize; 3] {
    [0, 1, 2]
}

impl CellGrid {
    /// Cells of edge `>= min_size` (m) over `domain`.
    pub fn new(domain: &Domain, min_size: f64) -> Self {
        Self::covering(domain, domain.lo, domain.hi, min_size, 1 << 26)
    }

    /// Cells of edge `>= min_size` (m) spanning the domain along periodic axes and
    /// `[lo, hi]` (typically the particles' bounding box) along the others, with at most about
    /// `max_cells` cells (coarser cells are still correct, only slower).
    pub fn covering(
        domain: &Domain,
        lo: DVec3,
        hi: DVec3,
        min_size: f64,
        max_cells: usize,
    ) -> Self {
        let mut origin = domain.lo;
        let mut l = domain.length();
        for a in 0..3 {
            if !domain.periodic[a] {
                origin[a] = lo[a];
                l[a] = (hi[a] - lo[a]).max(min_size);
            }
        }
        let mut n = [1i64; 3];
        for a in 0..3 {
            let k = (l[a] / min_size).floor();
            n[a] = if k.is_finite() {
                (k as i64).clamp(1, 1 << 20)
            } else {
                1
            };
        }
        let max_cells = max_cells.max(1) as i64;
        while n[0] * n[1] * n[2] > max_cells {
            let a = (0..3).max_by_key(|&a| n[a]).unwrap_or(0);
            n[a] = (n[a] / 2).max(1);
        }
        let inv_h = DVec3::new(n[0] as f64 / l[0], n[1] as f64 / l[1], n[2] as f64 / l[2]);
        let mut order = x_fastest();
        order.sort_by_key(|&a| n[a]);
        Self {
            lo: origin,
            inv_h,
            n,
            periodic: domain.periodic,
            order,
        }
    }

    /// Total number of cells.
    pub fn len(&self) -> usize {
        (self.n[0] * self.n[1] * self.n[2]) as usize
    }

    /// Whether the grid has no cells (never: there is at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Integer cell coordinates of `x`, clamped (non-periodic) or wrapped (periodic).
    #[inline]
    pub fn coords(&self, x: DVec3) -> [i64; 3] {
        let mut c = [0i64; 3];
        for a in 0..3 {
            let i = ((x[a] - self.lo[a]) * self.inv_h[a]).floor();
            let i = if i.is_finite() { i as i64 } else { 0 };
            c[a] = if self.periodic[a] {
                i.rem_euclid(self.n[a])
            } else {
                i.clamp(0, self.n[a] - 1)
            };
        }
        c
    }

    /// Linear index `a + na·(b + nb·c)` of cell coordinates, with `a` the fastest axis of
    /// the grid's order and `c` the slowest.
    #[inline]
    pub fn index(&self, c: [i64; 3]) -> usize {
        let [a, b, s] = self.order;
        (c[a] + self.n[a] * (c[b] + self.n[b] * c[s])) as usize
    }

    /// Linear index of the cell holding `x`.
    #[inline]
    pub fn cell_of(&self, x: DVec3) -> usize {
        self.index(self.coords(x))
    }

    /// The distinct coordinates within one cell of `c` along each axis (at most three each),
    /// and how many: periodic axes wrap, non-periodic axes stop at the edge.
    #[inline]
    fn near_coords(&self, c: [i64; 3]) -> ([[i64; 3]; 3], [usize; 3]) {
        let mut axis = [[0i64; 3]; 3];
        let mut len = [0usize; 3];
        for a in 0..3 {
            for d in -1..=1 {
                let v = c[a] + d;
                let q = if self.periodic[a] {
                    v.rem_euclid(self.n[a])
                } else if (0..self.n[a]).contains(&v) {
                    v
                } else {
                    continue;
                };
                if !axis[a][..len[a]].contains(&q) {
                    axis[a][len[a]] = q;
                    len[a] += 1;
                }
            }
        }
        (axis, len)
    }

    /// The cells within one cell of `c` (itself included) as runs of consecutive cell
    /// indices `start..end`, written into `out`; returns how many. The cells of a run are
    /// neighbours along the fastest axis, whose particles are consecutive in a build's slot
    /// order, so a pair search visits one range per run (at most 18, usually 9) instead of
    /// one per cell. The runs hold the cells of [`Self::stencil`], each once.
    #[inline]
    pub fn stencil_runs(&self, c: [i64; 3], out: &mut [(usize, usize); 18]) -> usize {
        let (axis, len) = self.near_coords(c);
        let [a, b, s] = self.order;
        let mut xs = axis[a];
        xs[..len[a]].sort_unstable();
        // The fastest axis's coordinates as runs of consecutive values (a periodic wrap
        // splits one).
        let mut runs = [(0i64, 0i64); 3];
        let mut n_runs = 0;
        for &x in &xs[..len[a]] {
            if n_runs > 0 && runs[n_runs - 1].1 == x {
                runs[n_runs - 1].1 = x + 1;
            } else {
                runs[n_runs] = (x, x + 1);
                n_runs += 1;
            }
        }
        let mut count = 0;
        for &z in &axis[s][..len[s]] {
            for &y in &axis[b][..len[b]] {
                let row = self.n[a] * (y + self.n[b] * z);
                for &(lo, hi) in &runs[..n_runs] {
                    out[count] = ((row + lo) as usize, (row + hi) as usize);
                    count += 1;
                }
            }
        }
        count
    }

    /// The distinct cells within one cell of `c` (itself included), written into `out`;
    /// returns how many. Periodic axes wrap; non-periodic axes stop at the edge. Distinct
    /// coordinates are found per axis (at most three each), so their product has no repeats.
    #[inline]
    pub fn stencil(&self, c: [i64; 3], out: &mut [usize; 27]) -> usize {
        let (axis, len) = self.near_coords(c);
        let [a, b, s] = self.order;
        let mut count = 0;
        for &z in &axis[s][..len[s]] {
            for &y in &axis[b][..len[b]] {
                let row = self.n[a] * (y + self.n[b] * z);
                for &x in &axis[a][..len[a]] {
                    out[count] = (row + x) as usize;
                    count += 1;
                }
            }
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The runs of `stencil_runs` hold exactly the cells of `stencil`, each once, on grids of
    /// 1, 2, 3 and 5 cells along each axis (so every index order), periodic or not, from
    /// every cell; the index is one to one onto `0..len`, with the fewest cells fastest.
    #[test]
    fn runs_cover_the_stencil_once() {
        let sizes = [1i64, 2, 3, 5];
        for shape in sizes
            .iter()
            .flat_map(|&a| sizes.iter().flat_map(move |&b| sizes.map(|c| [a, b, c])))
        {
            for periodic in [
                [false; 3],
                [true; 3],
                [true, false, true],
                [false, true, false],
            ] {
                let hi = DVec3::new(shape[0] as f64, shape[1] as f64, shape[2] as f64);
                let grid = CellGrid::new(&Domain::new(DVec3::ZERO, hi, periodic), 1.0);
                assert_eq!(grid.n, shape);
                assert!(grid.n[grid.order[0]] <= grid.n[grid.order[1]]);
                assert!(grid.n[grid.order[1]] <= grid.n[grid.order[2]]);
                let mut seen = vec![false; grid.len()];
                for coords in (0..shape[2]).flat_map(|z| {
                    (0..shape[1]).flat_map(move |y| (0..shape[0]).map(move |x| [x, y, z]))
                }) {
                    let at = &mut seen[grid.index(coords)];
                    assert!(!*at, "{coords:?} shares its index");
                    *at = true;
                    let mut cells = [0usize; 27];
                    let k = grid.stencil(coords, &mut cells);
                    let mut want = cells[..k].to_vec();
                    want.sort_unstable();
                    let mut runs = [(0usize, 0usize); 18];
                    let r = grid.stencil_runs(coords, &mut runs);
                    let mut got: Vec<usize> = runs[..r].iter().flat_map(|&(a, b)| a..b).collect();
                    got.sort_unstable();
                    assert_eq!(
                        got, want,
                        "{shape:?}, periodic {periodic:?}, cell {coords:?}"
                    );
                    assert!(runs[..r].iter().all(|&(a, b)| a < b));
                }
            }
        }
    }
}
