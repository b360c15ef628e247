//! Writes the bundled silo's STL file: a flat-bottomed cylinder with a circular orifice, in millimetres.
//!
//! `cargo run --example silo_stl` regenerates `assets/scenarios/data/silo/silo_mm.stl` (a test
//! checks that the committed file is what this writes); `cargo run --example silo_stl -- PATH
//! RADIUS HEIGHT ORIFICE SEGMENTS` writes another silo (millimetres, the orifice a diameter).

use std::f64::consts::TAU;

/// The bundled silo: radius 18 mm, height 80 mm, an orifice 12 mm across, 48 segments.
pub const BUNDLED: Silo = Silo {
    radius: 18.0,
    height: 80.0,
    orifice: 12.0,
    segments: 48,
};

/// A flat-bottomed cylindrical silo along z, its floor at z = 0 and its axis through the
/// origin, open at the top, with a centred circular orifice; lengths in the file's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Silo {
    /// Radius of the wall.
    pub radius: f64,
    /// Height of the wall.
    pub height: f64,
    /// Diameter of the orifice.
    pub orifice: f64,
    /// Segments of each circle (the circles are regular polygons with this many corners).
    pub segments: usize,
}

impl Silo {
    /// The triangles, each with the normal that faces the grains (inwards, upwards).
    pub fn triangles(&self) -> Vec<([f64; 3], [[f64; 3]; 3])> {
        // ANCHOR: triangles
        let n = self.segments;
        let at = |r: f64, k: usize, z: f64| {
            let a = TAU * (k % n) as f64 / n as f64;
            [r * a.cos(), r * a.sin(), z]
        };
        let (r, h, ri) = (self.radius, self.height, 0.5 * self.orifice);
        let mut out = Vec::with_capacity(4 * n);
        for k in 0..n {
            let (a0, a1) = (at(r, k, 0.0), at(r, k + 1, 0.0));
            let (b0, b1) = (at(r, k, h), at(r, k + 1, h));
            let mid = TAU * (k as f64 + 0.5) / n as f64;
            let inward = [-mid.cos(), -mid.sin(), 0.0];
            out.push((inward, [a0, b1, a1]));
            out.push((inward, [a0, b0, b1]));
            let (i0, i1) = (at(ri, k, 0.0), at(ri, k + 1, 0.0));
            out.push(([0.0, 0.0, 1.0], [i0, a0, a1]));
            out.push(([0.0, 0.0, 1.0], [i0, a1, i1]));
        }
        // ANCHOR_END: triangles
        out
    }

    /// The ASCII STL text of [`Silo::triangles`].
    pub fn ascii_stl(&self) -> String {
        let mut s = String::from("solid silo\n");
        let v = |p: [f64; 3]| format!("{:.6} {:.6} {:.6}", p[0], p[1], p[2]);
        for (n, t) in self.triangles() {
            s += &format!("  facet normal {}\n    outer loop\n", v(n));
            for p in t {
                s += &format!("      vertex {}\n", v(p));
            }
            s += "    endloop\n  endfacet\n";
        }
        s + "endsolid silo\n"
    }
}

/// The path of the bundled file, from the repository's root.
pub const PATH: &str = "assets/scenarios/data/silo/silo_mm.stl";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, silo) = match args.as_slice() {
        [] => (PATH.to_owned(), BUNDLED),
        [path, r, h, d, n] => (
            path.clone(),
            Silo {
                radius: r.parse()?,
                height: h.parse()?,
                orifice: d.parse()?,
                segments: n.parse()?,
            },
        ),
        _ => return Err("usage: silo_stl [PATH RADIUS HEIGHT ORIFICE SEGMENTS]".into()),
    };
    std::fs::write(&path, silo.ascii_stl())?;
    println!(
        "{path}: {} triangles, radius {} height {} orifice {} (file units)",
        silo.triangles().len(),
        silo.radius,
        silo.height,
        silo.orifice
    );
    Ok(())
}
