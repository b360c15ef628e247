//! A uniform grid over a mesh's bounding box holding, per cell, the triangles whose bounding
//! boxes meet it: the candidates for a sphere are the triangles of the cells its box meets.

use glam::DVec3;

/// Most cells a mesh's grid may have.
const MAX_CELLS: f64 = (1u64 << 22) as f64;

/// Triangles per cell the grid aims at (on average over the cells a surface passes).
const CELL_EDGES_PER_TRIANGLE: f64 = 1.5;

/// Triangle indices binned by cell (compressed rows: `start[c]..start[c + 1]` of `members`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleBins {
    lo: DVec3,
    hi: DVec3,
    inv_h: DVec3,
    n: [usize; 3],
    start: Vec<u32>,
    members: Vec<u32>,
    /// Per triangle, the first cell of its range per axis.
    first: Vec<[u32; 3]>,
}

impl TriangleBins {
    /// Bins `triangles` (m) in cells of about one and a half mean triangle widths (at most
    /// 2²² cells).
    pub fn new(triangles: &[[DVec3; 3]]) -> Self {
        Self::with_smallest_cell(triangles, 0.0)
    }

    /// [`TriangleBins::new`] with cells of at least `h_min` (m): for spheres of radius
    /// `h_min / 2`, whose box then meets at most two cells along each axis.
    pub fn with_smallest_cell(triangles: &[[DVec3; 3]], h_min: f64) -> Self {
        let (lo, hi) = triangles.iter().flatten().fold(
            (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        );
        let (lo, hi) = if triangles.is_empty() {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            (lo, hi)
        };
        // A triangle's size is its width, its height over its longest edge: a long thin
        // triangle (the side of a cylinder) spans many small cells, rather than every cell
        // holding every triangle of a few large ones.
        let extent = |t: &[DVec3; 3]| {
            let long = [t[1] - t[0], t[2] - t[1], t[0] - t[2]].map(|e| e.length());
            (t[1] - t[0]).cross(t[2] - t[0]).length() / long[0].max(long[1]).max(long[2])
        };
        let mean = triangles.iter().map(extent).sum::<f64>() / triangles.len().max(1) as f64;
        let size = (hi - lo).max(DVec3::splat(1e-300));
        let mut h = (CELL_EDGES_PER_TRIANGLE * mean)
            .max(h_min)
            .max(size.max_element() * 1e-6);
        let cells = |h: f64| {
            (0..3)
                .map(|a| (size[a] / h).ceil().max(1.0))
                .product::<f64>()
        };
        while cells(h) > MAX_CELLS {
            h *= 1.25;
        }
        let n = [0, 1, 2].map(|a| (size[a] / h).ceil().max(1.0) as usize);
        let inv_h = DVec3::new(
            n[0] as f64 / size.x,
            n[1] as f64 / size.y,
            n[2] as f64 / size.z,
        );
        let mut bins = Self {
            lo,
            hi,
            inv_h,
            n,
            start: Vec::new(),
            members: Vec::new(),
            first: Vec::new(),
        };
        bins.fill(triangles);
        bins
    }

    /// Counts, then places, each triangle in every cell its bounding box meets.
    fn fill(&mut self, triangles: &[[DVec3; 3]]) {
        let cells = self.n[0] * self.n[1] * self.n[2];
        let mut count = vec![0u32; cells + 1];
        let boxes: Vec<_> = triangles
            .iter()
            .map(|t| self.cell_box(t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])))
            .collect();
        for b in &boxes {
            self.each_cell(*b, |_, c| count[c + 1] += 1);
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let mut next = count.clone();
        let mut members = vec![0; count[cells] as usize];
        for (k, b) in boxes.iter().enumerate() {
            self.each_cell(*b, |_, c| {
                members[next[c] as usize] = k as u32;
                next[c] += 1;
            });
        }
        self.members = members;
        self.start = count;
        let first = |b: &Option<([usize; 3], [usize; 3])>| {
            b.map_or([u32::MAX; 3], |b| b.0.map(|c| c as u32))
        };
        self.first = boxes.iter().map(first).collect();
    }

    /// The bounding box of the binned vertices, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        (self.lo, self.hi)
    }

    /// The cell range `[first, last]` per axis meeting the box `[lo, hi]` (clamped to the
    /// grid), or `None` when the box misses the grid.
    fn cell_box(&self, lo: DVec3, hi: DVec3) -> Option<([usize; 3], [usize; 3])> {
        if self.n.contains(&0)
            || (0..3).any(|a| hi[a] < self.lo[a] || lo[a] > self.hi[a])
            || lo.is_nan()
            || hi.is_nan()
        {
            return None;
        }
        // `as usize` truncates, which for the non-negative values left by `max` is the floor
        // (and takes NaN to 0): no call to `floor` on CPUs without SSE4.1's rounding.
        let cell = |x: f64, a: usize| {
            (((x - self.lo[a]) * self.inv_h[a]).max(0.0) as usize).min(self.n[a] - 1)
        };
        Some((
            [cell(lo.x, 0), cell(lo.y, 1), cell(lo.z, 2)],
            [cell(hi.x, 0), cell(hi.y, 1), cell(hi.z, 2)],
        ))
    }

    /// Calls `f` with the coordinates and the index of every cell of the range.
    fn each_cell(
        &self,
        range: Option<([usize; 3], [usize; 3])>,
        mut f: impl FnMut([usize; 3], usize),
    ) {
        let Some((first, last)) = range else {
            return;
        };
        for k in first[2]..=last[2] {
            for j in first[1]..=last[1] {
                let row = self.n[0] * (j + self.n[1] * k);
                for i in first[0]..=last[0] {
                    f([i, j, k], row + i);
                }
            }
        }
    }

    /// The triangles whose cells meet the box `[lo, hi]` (m), each once, into `out` (cleared
    /// first), in no particular order. A triangle is taken only in the first cell, per axis,
    /// that both its range and the box's range hold: no duplicates, with no sort.
    pub fn candidates(&self, lo: DVec3, hi: DVec3, out: &mut Vec<u32>) {
        out.clear();
        let range = self.cell_box(lo, hi);
        let Some((from, _)) = range else {
            return;
        };
        self.each_cell(range, |at, c| {
            let (s, e) = (self.start[c] as usize, self.start[c + 1] as usize);
            for &k in &self.members[s..e] {
                let first = self.first[k as usize];
                if (0..3).all(|a| at[a] == (first[a] as usize).max(from[a])) {
                    out.push(k);
                }
            }
        });
    }
}
