//! Triangle meshes as walls (LIGGGHTS `fix mesh/surface`): the triangles, binned for lookup,
//! and the contacts of a sphere with them, one per flat or convex patch.
//!
//! A sphere near a mesh is tested against the closest point of every triangle it may reach
//! (face, edge or vertex, [`closest::closest_point`]). Where triangles meet, several of them
//! can report a closest point for the same touch: two coplanar triangles both find the shared
//! edge under a sphere that sits on it, and the neighbour of the face a sphere rests on finds
//! the edge between them. Those are one contact. The rule that merges them is geometric and
//! needs no adjacency: the touches are taken nearest first, and a touch whose closest point
//! lies on or behind the tangent plane of a touch already kept is dropped (it belongs to the
//! same flat or convex patch). A concave corner keeps both of its touches, since each lies in
//! front of the other's tangent plane.

pub mod bins;
pub mod closest;
pub mod patches;
pub mod placement;

use glam::DVec3;

use bins::TriangleBins;
use closest::{Feature, closest_point};

/// A triangle mesh wall's geometry: its triangles (m) with their unit normals, binned.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    triangles: Vec<[DVec3; 3]>,
    normals: Vec<DVec3>,
    bins: TriangleBins,
    /// The cosine of the largest angle between two faces of one smooth surface.
    cos_curvature: f64,
}

/// The default largest angle between two faces of one smooth surface, degrees: a drum or a
/// hopper of 36 segments or more is smooth, a box's corner is not.
pub const CURVATURE_DEG: f64 = 10.0;

/// The contact of a sphere with one triangle of a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshTouch {
    /// Index of the triangle.
    pub triangle: u32,
    /// Which part of the triangle the contact point lies on.
    pub feature: Feature,
    /// The contact point on the triangle, m.
    pub point: DVec3,
    /// Overlap, m.
    pub overlap: f64,
    /// Unit normal from the contact point to the sphere's centre.
    pub normal: DVec3,
}

/// Why a triangle of a mesh was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BadTriangle {
    /// A vertex is NaN or infinite.
    #[error("triangle {index} has a non-finite vertex {vertex:?}")]
    NonFinite {
        /// Index of the triangle in the file.
        index: usize,
        /// The vertex, m.
        vertex: [f64; 3],
    },
    /// The three vertices are (nearly) on a line.
    #[error("triangle {index} is degenerate (area {area:e} m² against edges of {edge:e} m)")]
    Degenerate {
        /// Index of the triangle in the file.
        index: usize,
        /// Its area, m².
        area: f64,
        /// Its longest edge, m.
        edge: f64,
    },
}

impl TriMesh {
    /// The mesh of `triangles` (vertices in m). Refuses a non-finite vertex and a triangle
    /// whose area is below `1e-12` of its longest edge squared, naming the triangle.
    pub fn new(triangles: Vec<[DVec3; 3]>) -> Result<Self, BadTriangle> {
        let mut normals = Vec::with_capacity(triangles.len());
        for (index, t) in triangles.iter().enumerate() {
            if let Some(v) = t.iter().find(|v| !v.is_finite()) {
                return Err(BadTriangle::NonFinite {
                    index,
                    vertex: v.to_array(),
                });
            }
            let cross = (t[1] - t[0]).cross(t[2] - t[0]);
            let edge = [t[1] - t[0], t[2] - t[1], t[0] - t[2]]
                .iter()
                .map(|e| e.length())
                .fold(0.0, f64::max);
            let area = 0.5 * cross.length();
            if area.is_nan() || area <= 1e-12 * edge * edge {
                return Err(BadTriangle::Degenerate { index, area, edge });
            }
            normals.push(cross.normalize());
        }
        let bins = TriangleBins::new(&triangles);
        Ok(Self {
            triangles,
            normals,
            bins,
            cos_curvature: CURVATURE_DEG.to_radians().cos(),
        })
    }

    /// Binned for spheres up to radius `r` (m): cells no smaller than `2 r`, so that a
    /// sphere's lookup visits at most eight cells (the run does this with its largest
    /// radius). The touches are the same in any binning.
    pub fn fit_to_radius(mut self, r: f64) -> Self {
        if r.is_finite() && r > 0.0 {
            self.bins = TriangleBins::with_smallest_cell(&self.triangles, 2.0 * r);
        }
        self
    }

    /// With `degrees` as the largest angle between two faces of one smooth surface
    /// (LIGGGHTS' `curvature`): in a concave crease shallower than it, a sphere touching both
    /// faces gets one contact, the deeper; in a steeper one, one per face. Default
    /// [`CURVATURE_DEG`].
    pub fn with_curvature(mut self, degrees: f64) -> Self {
        self.cos_curvature = degrees.to_radians().cos();
        self
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The triangles, m.
    pub fn triangles(&self) -> &[[DVec3; 3]] {
        &self.triangles
    }

    /// The bounding box of the vertices, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.bins.bounds()
    }

    /// The largest distance of a vertex from `c` (m): the radius of the ball the mesh sweeps
    /// as it turns about `c`.
    pub fn radius_about(&self, c: DVec3) -> f64 {
        (self.triangles.iter().flatten()).fold(0.0, |m: f64, v| m.max((*v - c).length()))
    }

    /// The contacts of a sphere at `x` of radius `r` (m) with the mesh, one per flat or
    /// convex patch, nearest first, into `out` (cleared first; `scratch` holds the candidate
    /// triangles). Neither allocates once their capacity suffices.
    pub fn touches(&self, x: DVec3, r: f64, scratch: &mut Vec<u32>, out: &mut Vec<MeshTouch>) {
        self.bins
            .candidates(x - DVec3::splat(r), x + DVec3::splat(r), scratch);
        self.touches_among(x, r, scratch, out);
    }

    /// The triangles closer than `reach` (m) to `x` (m), into `out` (cleared first; `scratch`
    /// holds the candidates): a sphere of radius `r` that stays within `reach − r` of `x`
    /// can touch no other, and [`TriMesh::touches_among`] this list gives its touches.
    pub fn near(&self, x: DVec3, reach: f64, scratch: &mut Vec<u32>, out: &mut Vec<u32>) {
        out.clear();
        self.bins
            .candidates(x - DVec3::splat(reach), x + DVec3::splat(reach), scratch);
        for &k in scratch.iter() {
            let (t, n) = (&self.triangles[k as usize], self.normals[k as usize]);
            if Self::out_of_reach(x, reach, t, n) {
                continue;
            }
            if (x - closest_point(x, t, n).0).length() < reach {
                out.push(k);
            }
        }
    }

    /// Whether a sphere at `x` of radius `r` misses triangle `t` (unit normal `n`) by its
    /// box or by its plane: it cannot touch it.
    #[inline]
    fn out_of_reach(x: DVec3, r: f64, t: &[DVec3; 3], n: DVec3) -> bool {
        let (lo, hi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
        (lo - x).max_element() >= r || (x - hi).max_element() >= r || (x - t[0]).dot(n).abs() >= r
    }

    /// [`TriMesh::touches`] among the triangles `candidates` only (each listed once, all the
    /// sphere can reach among them: the bins' candidates, or a [`TriMesh::near`] list).
    pub fn touches_among(&self, x: DVec3, r: f64, candidates: &[u32], out: &mut Vec<MeshTouch>) {
        out.clear();
        for &k in candidates {
            let (t, n) = (&self.triangles[k as usize], self.normals[k as usize]);
            // A sphere whose box misses the triangle's, or as far from the triangle's plane as
            // its radius, cannot touch it.
            if Self::out_of_reach(x, r, t, n) {
                continue;
            }
            let h = (x - t[0]).dot(n);
            let (mut point, feature) = closest_point(x, t, n);
            // A centre over the triangle's boundary (a shared edge under a rolling sphere)
            // takes the face's projection, so that the contact is exactly the plane's and
            // not a normal tilted by the round-off of the edge point.
            let foot = x - n * h;
            if feature != Feature::Face && (point - foot).length_squared() <= (1e-10 * r).powi(2) {
                point = foot;
            }
            let d = (x - point).length();
            if d >= r {
                continue;
            }
            // A centre on the triangle itself: push it out along the face normal.
            let normal = if point == foot && h != 0.0 {
                n * h.signum()
            } else if d > 0.0 {
                (x - point) / d
            } else {
                n
            };
            out.push(MeshTouch {
                triangle: k,
                feature,
                point,
                overlap: r - d,
                normal,
            });
        }
        merge_patches(out, r, self.cos_curvature, |t| {
            let n = self.normals[t.triangle as usize];
            if (x - t.point).dot(n) < 0.0 { -n } else { n }
        });
    }
}

/// Keeps one touch per flat or convex patch, and per smooth concave crease: nearest first
/// (ties by triangle index), a touch is dropped when its point is on or behind the tangent
/// plane of a kept touch (a flat or convex patch), or when its triangle's face, turned
/// towards the sphere (`face`), is within the curvature angle of a kept touch's
/// (`cos_curvature`: the faces of a crease shallower than that angle, such as the facets of a
/// drum, are one surface, whichever of their edges the closest point lies on). The
/// tolerance, `1e-9 r`, is far above the round-off of a point computed in two triangles and
/// far below any real step of the surface.
fn merge_patches(
    touches: &mut Vec<MeshTouch>,
    r: f64,
    cos_curvature: f64,
    face: impl Fn(&MeshTouch) -> DVec3,
) {
    touches.sort_unstable_by(|a, b| {
        b.overlap
            .total_cmp(&a.overlap)
            .then(a.triangle.cmp(&b.triangle))
    });
    let tol = 1e-9 * r;
    let mut kept = 0;
    for j in 0..touches.len() {
        let t = touches[j];
        let n = face(&t);
        let merged = touches[..kept]
            .iter()
            .any(|k| (t.point - k.point).dot(k.normal) <= tol || n.dot(face(k)) >= cos_curvature);
        if !merged {
            touches[kept] = t;
            kept += 1;
        }
    }
    touches.truncate(kept);
}

#[cfg(test)]
mod tests;
