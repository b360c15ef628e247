//! The mesh contacts against a plane wall, across shared edges, at convex edges and vertices,
//! and in a concave corner; the bins against brute force; the refusals.

use super::*;
use crate::{material::MaterialId, wall::Wall};

/// A square of side 2 m in the plane `z = 0` as two triangles sharing the diagonal
/// `(-1, -1)`–`(1, 1)`, normals up.
fn square() -> TriMesh {
    let (a, b, c, d) = (
        DVec3::new(-1.0, -1.0, 0.0),
        DVec3::new(1.0, -1.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(-1.0, 1.0, 0.0),
    );
    TriMesh::new(vec![[a, b, c], [a, c, d]]).unwrap()
}

fn touches(mesh: &TriMesh, x: DVec3, r: f64) -> Vec<MeshTouch> {
    let (mut scratch, mut out) = (Vec::new(), Vec::new());
    mesh.touches(x, r, &mut scratch, &mut out);
    out
}

/// Over the whole square, on the diagonal too, a sphere gets one touch with the plane wall's
/// overlap and normal (to 1e-12 relative).
#[test]
fn a_flat_mesh_touches_as_a_plane_wall_does() {
    let mesh = square();
    let plane = Wall::plane("floor", DVec3::ZERO, DVec3::Z, MaterialId(0));
    let r = 5e-4;
    for i in 0..=40 {
        for (y, z) in [(0.0, 4e-4), (0.3, 4.9999e-4), (-0.7, 1e-4)] {
            let s = -0.9 + 1.8 * i as f64 / 40.0;
            // Along the diagonal (both triangles claim it) and across it.
            for x in [DVec3::new(s, s, z), DVec3::new(s, y, z)] {
                let got = touches(&mesh, x, r);
                let want = plane.touch(x, r).unwrap();
                assert_eq!(got.len(), 1, "{x}: {got:?}");
                let rel = (got[0].overlap - want.overlap).abs() / want.overlap;
                assert!(
                    rel < 1e-12,
                    "{x}: overlap {} against {}",
                    got[0].overlap,
                    want.overlap
                );
                assert!((got[0].normal - want.normal).length() < 1e-12, "{x}");
            }
        }
    }
}

/// A sphere rolling across the shared edge: the overlap along the path has no jump (each
/// step changes it by what the path's own slope gives, here nothing).
#[test]
fn rolling_across_a_shared_edge_gives_no_bump() {
    let mesh = square();
    let r = 5e-4;
    let mut last = None;
    for i in 0..=2000 {
        let s = -1e-3 + 2e-3 * i as f64 / 2000.0;
        // Crosses the diagonal x = y at s = 0.
        let x = DVec3::new(0.2 + s, 0.2 - s, 4.5e-4);
        let got = touches(&mesh, x, r);
        assert_eq!(got.len(), 1, "{x}");
        if let Some(prev) = last {
            let jump: f64 = got[0].overlap - prev;
            assert!(jump.abs() < 1e-18, "{x}: jump {jump}");
        }
        last = Some(got[0].overlap);
    }
}

/// A ridge (two faces meeting at a convex edge along x) and a pyramid's apex: a sphere beyond
/// the edge or the apex gets one touch, at the closest point.
#[test]
fn a_convex_edge_and_a_vertex_give_one_touch_at_the_closest_point() {
    let ridge = TriMesh::new(vec![
        [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, -1.0),
        ],
        [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, -1.0, -1.0),
        ],
    ])
    .unwrap();
    let x = DVec3::new(0.1, 0.0, 0.3);
    let got = touches(&ridge, x, 0.4);
    assert_eq!(got.len(), 1, "{got:?}");
    assert!((got[0].point - DVec3::new(0.1, 0.0, 0.0)).length() < 1e-15);
    assert!((got[0].overlap - 0.1).abs() < 1e-15);
    let apex = DVec3::new(0.0, 0.0, 1.0);
    let base = [
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::new(0.0, -1.0, 0.0),
    ];
    let pyramid =
        TriMesh::new((0..4).map(|k| [base[k], base[(k + 1) % 4], apex]).collect()).unwrap();
    let x = DVec3::new(0.0, 0.0, 1.2);
    let got = touches(&pyramid, x, 0.25);
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].point, apex);
    assert!((got[0].normal - DVec3::Z).length() < 1e-15);
}

/// A sphere in a valley (two faces at a concave edge) touches both faces.
#[test]
fn a_concave_corner_keeps_both_touches() {
    let valley = TriMesh::new(vec![
        [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
        ],
        [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, -1.0, 1.0),
        ],
    ])
    .unwrap();
    let got = touches(&valley, DVec3::new(0.0, 0.0, 0.5), 0.4);
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(got.iter().all(|t| t.feature == Feature::Face));
}

/// A sphere in a shallow crease (two faces at `degrees` to each other) gets one touch below
/// the curvature angle, the deeper face's, and one per face above it.
#[test]
fn a_crease_shallower_than_the_curvature_is_one_surface() {
    let crease = |degrees: f64| {
        let s = (0.5 * degrees).to_radians().tan();
        TriMesh::new(vec![
            [
                DVec3::new(-1.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(0.0, 1.0, s),
            ],
            [
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(-1.0, 0.0, 0.0),
                DVec3::new(0.0, -1.0, s),
            ],
        ])
        .unwrap()
    };
    let x = DVec3::new(0.0, 0.01, 0.3);
    let got = touches(&crease(5.0), x, 0.32);
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].triangle, 0, "the deeper face");
    assert_eq!(touches(&crease(20.0), x, 0.32).len(), 2);
    assert_eq!(touches(&crease(5.0).with_curvature(1.0), x, 0.32).len(), 2);
}

/// A closed mesh (a cube of 12 triangles, 1 m): the bins' candidates hold every triangle a
/// sphere overlaps, wherever the sphere is.
#[test]
fn the_bins_miss_no_triangle_a_sphere_reaches() {
    let v = |i: usize| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64);
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let tris: Vec<[DVec3; 3]> = quads
        .iter()
        .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
        .collect();
    let mesh = TriMesh::new(tris.clone()).unwrap();
    let mut scratch = Vec::new();
    for i in 0..1000 {
        let u = |k: u64| ((i as u64 * 2654435761 + k * 40503) % 1000) as f64 / 1000.0;
        let x = DVec3::new(u(1), u(2), u(3)) * 1.6 - DVec3::splat(0.3);
        let r = 0.05 + 0.2 * u(4);
        mesh.bins
            .candidates(x - DVec3::splat(r), x + DVec3::splat(r), &mut scratch);
        let mut once = scratch.clone();
        once.sort_unstable();
        once.dedup();
        assert_eq!(
            once.len(),
            scratch.len(),
            "{x} r {r}: a triangle listed twice"
        );
        for (k, t) in tris.iter().enumerate() {
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
            let (q, _) = closest_point(x, t, n);
            if (x - q).length() < r {
                assert!(
                    scratch.contains(&(k as u32)),
                    "{x} r {r}: triangle {k} missed"
                );
            }
        }
    }
}

/// A non-finite vertex and a zero-area triangle are refused with the triangle's index.
#[test]
fn bad_triangles_are_refused_by_index() {
    let ok = [DVec3::ZERO, DVec3::X, DVec3::Y];
    let nan = [DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::Y];
    let flat = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
    assert!(matches!(
        TriMesh::new(vec![ok, nan]),
        Err(BadTriangle::NonFinite { index: 1, .. })
    ));
    let e = TriMesh::new(vec![ok, ok, flat]).unwrap_err();
    assert!(matches!(e, BadTriangle::Degenerate { index: 2, .. }), "{e}");
    assert!(e.to_string().contains("triangle 2"), "{e}");
}
