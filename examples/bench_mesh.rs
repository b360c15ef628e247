//! Benchmarks mesh walls: loading and binning a 10⁵-triangle STL, and the cost of a contact lookup.
//!
//! ```text
//! cargo run --release --example bench_mesh [-- SEGMENTS ROWS]
//! ```
//!
//! It writes a binary STL of a cylinder of radius 50 mm and height 100 mm drawn with `SEGMENTS`
//! around (default 500) and `ROWS` along (default 100), two triangles each: 10⁵ triangles. It
//! times reading it and binning it (`grist_io::stl::read_stl`, `TriMesh::new`), then the lookup
//! of a sphere of radius 1 mm against it (`TriMesh::touches`) at 10⁶ places near the wall
//! and in the bulk, and the same lookups against the same cylinder drawn with 48 segments and
//! one row (96 triangles): the two costs per lookup should be about the same.

use std::{f64::consts::TAU, hint::black_box, io::Write, time::Instant};

use glam::DVec3;
use grist::dem::mesh::TriMesh;

const R: f64 = 0.05;
const H: f64 = 0.1;

/// The cylinder's side as `segments × rows × 2` triangles, m.
fn cylinder(segments: usize, rows: usize) -> Vec<[DVec3; 3]> {
    let at = |k: usize, j: usize| {
        let a = TAU * (k % segments) as f64 / segments as f64;
        DVec3::new(R * a.cos(), R * a.sin(), H * j as f64 / rows as f64)
    };
    (0..segments)
        .flat_map(|k| (0..rows).map(move |j| (k, j)))
        .flat_map(|(k, j)| {
            let (a, b, c, d) = (at(k, j), at(k + 1, j), at(k + 1, j + 1), at(k, j + 1));
            [[a, b, c], [a, c, d]]
        })
        .collect()
}

/// Binary STL bytes of `tris` (f32, as the format has it).
fn binary_stl(tris: &[[DVec3; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        for v in [n, t[0], t[1], t[2]] {
            for c in v.to_array() {
                out.extend((c as f32).to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

/// Nanoseconds per lookup of `places` against `mesh`, the touches found and the mean number
/// of candidate triangles (those of the cells the sphere's box meets).
fn lookups(mesh: &TriMesh, places: &[DVec3]) -> (f64, usize, f64) {
    let (mut scratch, mut out, mut found, mut candidates) = (Vec::new(), Vec::new(), 0, 0);
    let t = Instant::now();
    for &x in places {
        mesh.touches(black_box(x), 1e-3, &mut scratch, &mut out);
        found += out.len();
        candidates += scratch.len();
    }
    let n = places.len() as f64;
    (
        t.elapsed().as_secs_f64() * 1e9 / n,
        found,
        candidates as f64 / n,
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (segments, rows) = match args.as_slice() {
        [s, r] => (*s, *r),
        _ => (500, 100),
    };
    let file = std::env::temp_dir().join(format!("grist_bench_mesh_{}.stl", std::process::id()));
    std::fs::File::create(&file)?.write_all(&binary_stl(&cylinder(segments, rows)))?;
    let t = Instant::now();
    let tris = grist::io::stl::read_stl(&file)?;
    let read = t.elapsed().as_secs_f64();
    let t = Instant::now();
    // As a run bins it for its largest radius, 1 mm.
    let fine = TriMesh::new(tris)?.fit_to_radius(1e-3);
    let bin = t.elapsed().as_secs_f64();
    std::fs::remove_file(&file)?;
    let bytes = 84 + 50 * fine.len();
    println!(
        "{} triangles ({:.1} MB binary): read {:.3} s, binned {:.3} s",
        fine.len(),
        bytes as f64 / 1e6,
        read,
        bin
    );
    let coarse = TriMesh::new(cylinder(48, 1))?.fit_to_radius(1e-3);
    // Half the places within 1.5 mm of the wall, half in the bulk, all inside.
    let places: Vec<DVec3> = (0..1_000_000u64)
        .map(|i| {
            let u = |k: u64| {
                ((i.wrapping_mul(2654435761).wrapping_add(k * 40503)) % 100_000) as f64 / 1e5
            };
            let rho = if i % 2 == 0 {
                R - 1.5e-3 * u(1)
            } else {
                R * 0.9 * u(1).sqrt()
            };
            let a = TAU * u(2);
            DVec3::new(rho * a.cos(), rho * a.sin(), 0.005 + 0.09 * u(3))
        })
        .collect();
    for (mesh, name) in [(&fine, "fine"), (&coarse, "coarse")] {
        let (ns, hits, candidates) = lookups(mesh, &places);
        println!(
            "{name}: {} triangles, lookup of a 1 mm sphere {ns:.1} ns, {candidates:.1} candidate triangles per lookup ({:.1} ns each), {hits} touches",
            mesh.len(),
            ns / candidates.max(1e-9)
        );
    }
    Ok(())
}
