//! The static Cartesian grid of Euler cells (SPEC section 2).

use bevy_ecs::world::World;
use glam::{DVec3, UVec3};
use grist_core::Region;
use grist_core::SimError;
use grist_dem::insert::Insertions;

use crate::average::CellSize;

/// A grid over the box `[lo, lo + n·h]`: `n` cells per axis of edge `h`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EulerGrid {
    /// Lower corner, m.
    pub lo: DVec3,
    /// Cell edge per axis, m.
    pub h: DVec3,
    /// Cells per axis.
    pub n: UVec3,
}

impl EulerGrid {
    /// The grid over `[lo, hi]` with cells of edge at least `h0` (m): `n = floor(L/h0 + 1e-6)`
    /// per axis, `h = L/n`, so cells are never smaller than asked. A cell larger than the box
    /// along an axis is refused (it would have to shrink). `field` names the keyword in
    /// errors.
    pub fn new(lo: DVec3, hi: DVec3, h0: f64, field: &str) -> Result<Self, SimError> {
        Self::over(lo, hi, h0, field, "the grid box")
    }

    /// As [`EulerGrid::new`]; `what` names the box in errors (`` `domain` ``, `` `<id>.region` ``).
    fn over(lo: DVec3, hi: DVec3, h0: f64, field: &str, what: &str) -> Result<Self, SimError> {
        if !(h0.is_finite() && h0 > 0.0) {
            return Err(SimError::config(
                field,
                format!("cell size must be > 0 m, got {h0}"),
            ));
        }
        let l = hi - lo;
        if !(l.is_finite() && l.min_element() > 0.0) {
            return Err(SimError::config(
                field,
                format!("{what} must have a finite extent with hi > lo"),
            ));
        }
        let cells = (l / h0 + 1e-6).floor();
        if let Some(a) = (0..3).find(|&a| cells[a] < 1.0) {
            return Err(SimError::config(
                field,
                format!(
                    "a cell of {h0} m is larger than {what} along {} ({} m): cells are never made smaller than asked; choose cells of at most {} m",
                    ["x", "y", "z"][a],
                    l[a],
                    l.min_element()
                ),
            ));
        }
        let total = cells.x * cells.y * cells.z;
        if total > u32::MAX as f64 {
            return Err(SimError::config(
                field,
                format!(
                    "{total:e} cells of {h0} m in {what}: more than 2^32 - 1; choose larger cells"
                ),
            ));
        }
        let n = cells.as_uvec3();
        Ok(Self {
            lo,
            h: l / cells,
            n,
        })
    }

    /// Refuses this grid when its cells, at `bytes_per_cell` each, need more than the memory
    /// cap ([`grist_core::memory`]); the error names `field`.
    pub fn check_memory(&self, field: &str, bytes_per_cell: f64) -> Result<(), SimError> {
        grist_core::memory::check(
            field,
            &format!(
                "{} cells ({} x {} x {}) of {:.0} bytes",
                self.len(),
                self.n.x,
                self.n.y,
                self.n.z,
                bytes_per_cell
            ),
            self.len() as f64 * bytes_per_cell,
        )
    }

    /// The grid a system `at` asks for in `world`: over `region`'s bounding box (the domain
    /// without one), with cells of `cell_size` (a relative size is a multiple of the largest
    /// diameter any insertion of the world produces).
    pub fn for_world(
        world: &World,
        cell_size: CellSize,
        region: Option<&Region>,
        at: &str,
    ) -> Result<Self, SimError> {
        let (key, h0) = match cell_size {
            CellSize::Absolute(h) => ("cell_size_absolute", h),
            CellSize::Relative(f) => {
                let r = world
                    .get_resource::<Insertions>()
                    .map(|i| {
                        i.commands
                            .iter()
                            .map(|c| c.max_radius())
                            .fold(0.0, f64::max)
                    })
                    .unwrap_or(0.0);
                if r <= 0.0 {
                    return Err(SimError::config(
                        format!("{at}.cell_size_relative"),
                        "no particles are inserted to take the diameter from; use cell_size_absolute",
                    ));
                }
                ("cell_size_relative", f * 2.0 * r)
            }
        };
        let (lo, hi, what) = match region {
            Some(r) => {
                let (lo, hi) = r.bounds();
                (lo, hi, format!("`{at}.region`"))
            }
            None => {
                let d = world.resource::<grist_core::Domain>();
                (d.lo, d.hi, "`domain`".to_owned())
            }
        };
        Self::over(lo, hi, h0, &format!("{at}.{key}"), &what)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        (self.n.x * self.n.y * self.n.z) as usize
    }

    /// Whether the grid has no cells (never, for a grid built by [`EulerGrid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Upper corner, m.
    pub fn hi(&self) -> DVec3 {
        self.lo + self.h * self.n.as_dvec3()
    }

    /// Cell volume, m³.
    pub fn cell_volume(&self) -> f64 {
        self.h.x * self.h.y * self.h.z
    }

    /// Linear index `i + nx·(j + ny·k)` of cell `c`.
    pub fn index(&self, c: UVec3) -> usize {
        (c.x + self.n.x * (c.y + self.n.y * c.z)) as usize
    }

    /// Coordinates of cell `index`.
    pub fn coords(&self, index: usize) -> UVec3 {
        let i = index as u32;
        UVec3::new(
            i % self.n.x,
            (i / self.n.x) % self.n.y,
            i / (self.n.x * self.n.y),
        )
    }

    /// Centre of cell `index`, m: `lo + (c + ½)·h`.
    pub fn center(&self, index: usize) -> DVec3 {
        self.lo + (self.coords(index).as_dvec3() + 0.5) * self.h
    }

    /// The cell holding `x` (half-open cells; the upper faces of the grid belong to the last
    /// cells), or `None` outside the grid.
    pub fn cell_of(&self, x: DVec3) -> Option<usize> {
        self.finder().cell_of(x)
    }

    /// A cell lookup with the divisions done once, for loops over many particles.
    pub fn finder(&self) -> CellFinder {
        CellFinder {
            lo: self.lo,
            inv_h: self.h.recip(),
            n: self.n,
        }
    }

    /// Whether two grids are the same mesh: equal `lo`, `h` and `n`, exactly.
    pub fn same_mesh(&self, other: &Self) -> bool {
        self == other
    }
}

/// [`EulerGrid::cell_of`] with the inverse cell edge precomputed.
#[derive(Clone, Copy, Debug)]
pub struct CellFinder {
    lo: DVec3,
    inv_h: DVec3,
    n: UVec3,
}

impl CellFinder {
    /// The cell holding `x`, or `None` outside the grid.
    #[inline]
    pub fn cell_of(&self, x: DVec3) -> Option<usize> {
        self.coords_of(x).map(|c| self.index(c))
    }

    /// The grid coordinates of the cell holding `x`, or `None` outside the grid.
    #[inline]
    pub fn coords_of(&self, x: DVec3) -> Option<UVec3> {
        let s = (x - self.lo) * self.inv_h;
        let n = self.n.as_dvec3();
        if !(s.cmpge(DVec3::ZERO).all() && s.cmple(n).all()) {
            return None;
        }
        // s ≥ 0 here, so truncation is the floor (and needs no libm call).
        Some(s.as_uvec3().min(self.n - 1))
    }

    /// The linear index of the cell at grid coordinates `c` ([`EulerGrid::index`]).
    #[inline]
    pub fn index(&self, c: UVec3) -> usize {
        (c.x + self.n.x * (c.y + self.n.y * c.z)) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_never_smaller_than_asked() {
        let e = EulerGrid::new(DVec3::ZERO, DVec3::new(1.0, 0.25, 0.1), 0.3, "g").unwrap_err();
        assert!(
            e.to_string()
                .contains("a cell of 0.3 m is larger than the grid box along y (0.25 m)"),
            "{e}"
        );
        let g = EulerGrid::new(DVec3::ZERO, DVec3::new(1.0, 0.35, 0.3), 0.3, "g").unwrap();
        assert_eq!(g.n, UVec3::new(3, 1, 1));
        assert!(g.h.min_element() >= 0.3 - 1e-15);
        let g = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.9), 0.3, "g").unwrap();
        assert_eq!(
            g.n,
            UVec3::splat(3),
            "L/h0 = 3 up to rounding gives 3 cells"
        );
        for k in 0..g.len() {
            assert_eq!(g.index(g.coords(k)), k);
            assert_eq!(g.cell_of(g.center(k)), Some(k));
        }
        assert_eq!(g.cell_of(DVec3::splat(0.9)), Some(g.len() - 1));
        assert_eq!(g.cell_of(DVec3::splat(-1e-9)), None);
    }
}
