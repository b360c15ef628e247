//! The point of a triangle closest to a point, and which feature of the triangle it lies on
//! (its face, one of its edges, or one of its vertices).

use glam::DVec3;

/// The part of a triangle a closest point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// The interior of the face.
    Face,
    /// Edge `k`, from vertex `k` to vertex `(k + 1) % 3`.
    Edge(u8),
    /// Vertex `k`.
    Vertex(u8),
}

/// The point of the triangle `t` closest to `p`, and its feature. `normal` is the triangle's
/// unit normal: a point over the face is projected along it, so that a face contact is
/// exactly as a plane's (`p − ((p − a)·n) n`), not a barycentric sum.
///
/// The regions are those of the triangle's Voronoi diagram: the vertex regions first (where
/// both edge directions from a vertex point away from `p`), then the edges (where `p`
/// projects onto the edge and lies outside the face's prism), then the face.
#[inline]
pub fn closest_point(p: DVec3, t: &[DVec3; 3], normal: DVec3) -> (DVec3, Feature) {
    let [a, b, c] = *t;
    let (ab, ac) = (b - a, c - a);
    let ap = p - a;
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    (p - normal * (p - a).dot(normal), Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> ([DVec3; 3], DVec3) {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        (t, DVec3::Z)
    }

    /// A point over the face projects onto it; over an edge or a vertex region it goes to
    /// the edge's nearest point or the vertex.
    #[test]
    fn each_voronoi_region_gives_its_feature() {
        let (t, n) = tri();
        let cases = [
            (
                DVec3::new(0.2, 0.2, 0.5),
                DVec3::new(0.2, 0.2, 0.0),
                Feature::Face,
            ),
            (
                DVec3::new(0.5, -1.0, 0.3),
                DVec3::new(0.5, 0.0, 0.0),
                Feature::Edge(0),
            ),
            (
                DVec3::new(1.0, 1.0, -0.2),
                DVec3::new(0.5, 0.5, 0.0),
                Feature::Edge(1),
            ),
            (
                DVec3::new(-1.0, 0.5, 0.0),
                DVec3::new(0.0, 0.5, 0.0),
                Feature::Edge(2),
            ),
            (DVec3::new(-1.0, -1.0, 1.0), DVec3::ZERO, Feature::Vertex(0)),
            (DVec3::new(2.0, -0.5, 0.0), DVec3::X, Feature::Vertex(1)),
            (DVec3::new(-0.1, 3.0, 0.0), DVec3::Y, Feature::Vertex(2)),
        ];
        for (p, q, f) in cases {
            let (got, feature) = closest_point(p, &t, n);
            assert_eq!(feature, f, "{p}");
            assert!((got - q).length() < 1e-15, "{p}: {got} against {q}");
        }
    }

    /// Against brute force: no point of a fine sampling of the triangle is closer to `p`
    /// than the closest point found (for 2,000 points around a skewed triangle).
    #[test]
    fn no_sampled_point_of_the_triangle_is_closer() {
        let t = [
            DVec3::new(0.1, -0.3, 0.2),
            DVec3::new(1.3, 0.2, -0.1),
            DVec3::new(-0.4, 0.9, 0.4),
        ];
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        let mut state = 12345u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let samples: Vec<DVec3> = (0..=60)
            .flat_map(|i| (0..=60 - i).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (u, v) = (i as f64 / 60.0, j as f64 / 60.0);
                t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v
            })
            .collect();
        for _ in 0..2000 {
            let p = DVec3::new(uniform(), uniform(), uniform()) * 4.0 - DVec3::splat(2.0);
            let (q, _) = closest_point(p, &t, n);
            let d = (p - q).length();
            let best = samples
                .iter()
                .map(|s| (p - *s).length())
                .fold(f64::MAX, f64::min);
            assert!(d <= best + 1e-12, "{p}: {d} > {best}");
            // On the triangle: in its plane, with barycentric coordinates in [0, 1].
            let (e1, e2, w) = (t[1] - t[0], t[2] - t[0], q - t[0]);
            let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
            let det = d11 * d22 - d12 * d12;
            let u = (d22 * w.dot(e1) - d12 * w.dot(e2)) / det;
            let v = (d11 * w.dot(e2) - d12 * w.dot(e1)) / det;
            assert!(w.dot(n).abs() < 1e-12, "{p}: {q} off the plane");
            assert!(
                u >= -1e-12 && v >= -1e-12 && u + v <= 1.0 + 1e-12,
                "{p}: {q} outside"
            );
            // And no farther than the sampling's spacing (1/60 of the longest edge) allows.
            assert!(d >= best - 0.03, "{p}: {d} against {best}");
        }
    }
}
