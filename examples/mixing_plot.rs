//! Plots the drum's Lacey mixing index against time, DEM against extrapolation.
//!
//! It draws the Lacey mixing index against time of two runs (full DEM and steady-state
//! extrapolation) from their `thermo.csv` files into an SVG, and prints when each reaches 0.8.
//!
//! ```text
//! cargo run --release --example mixing_plot -- \
//!     out/drum_dem_mixing/thermo.csv out/drum_extrapolate/thermo.csv drum_mixing.svg
//! ```

use std::{error::Error, fmt::Write as _};

/// The column the mixing systems of the drum scenarios write.
const COLUMN: &str = "mixing.lacey";

/// The Lacey level whose arrival time the pipeline compares.
const LEVEL: f64 = 0.8;

// ANCHOR: curve
/// `(time, value)` of column `column` of a `thermo.csv` text, skipping rows where it is not
/// yet computed (NaN).
pub fn curve(csv: &str, column: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let find = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("no column `{name}` in the header {header:?}"))
    };
    let (t, c) = (find("time")?, find(column)?);
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let cols: Vec<&str> = line.split(',').collect();
        let num = |i: usize| {
            cols.get(i)
                .and_then(|s| s.parse::<f64>().ok())
                .ok_or_else(|| format!("row {}: column {i} is not a number", k + 2))
        };
        let (time, value) = (num(t)?, num(c)?);
        if value.is_finite() {
            out.push((time, value));
        }
    }
    Ok(out)
}

/// The time at which `curve` first reaches `level`, interpolated linearly between the two
/// samples around the crossing; `None` if it never does.
pub fn time_to_reach(curve: &[(f64, f64)], level: f64) -> Option<f64> {
    let k = curve.iter().position(|&(_, m)| m >= level)?;
    if k == 0 {
        return Some(curve[0].0);
    }
    let ((t0, m0), (t1, m1)) = (curve[k - 1], curve[k]);
    Some(t0 + (level - m0) / (m1 - m0) * (t1 - t0))
}
// ANCHOR_END: curve

/// An SVG line chart of `series` (`label`, colour, points), index 0 to 1 against time, with
/// a dashed line at `LEVEL`.
pub fn svg(series: &[(&str, &str, &[(f64, f64)])]) -> String {
    let (w, h, left, bottom, top, right) = (640.0, 400.0, 60.0, 50.0, 20.0, 20.0);
    let t_max = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.0))
        .fold(0.0, f64::max)
        .max(1e-9);
    let px = |t: f64| left + t / t_max * (w - left - right);
    let py = |m: f64| h - bottom - m.clamp(-0.05, 1.05) * (h - bottom - top);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    for k in 0..=5 {
        let m = k as f64 / 5.0;
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{y:.1}" x2="{x2}" y2="{y:.1}" stroke="#ddd"/><text x="{tx}" y="{ty:.1}" text-anchor="end">{m:.1}</text>"##,
            y = py(m),
            x2 = w - right,
            tx = left - 6.0,
            ty = py(m) + 4.0
        );
    }
    for k in 0..=5 {
        let t = t_max * k as f64 / 5.0;
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{y}" text-anchor="middle">{t:.0}</text>"#,
            x = px(t),
            y = h - bottom + 18.0
        );
    }
    let _ = writeln!(
        s,
        r##"<line x1="{left}" y1="{y:.1}" x2="{x2}" y2="{y:.1}" stroke="#888" stroke-dasharray="5,4"/>"##,
        y = py(LEVEL),
        x2 = w - right
    );
    let _ = writeln!(
        s,
        r#"<text x="{x}" y="{y}" text-anchor="middle">time (s)</text><text x="16" y="{yl}" transform="rotate(-90 16 {yl})" text-anchor="middle">Lacey index</text>"#,
        x = (w + left) / 2.0,
        y = h - 10.0,
        yl = (h - bottom + top) / 2.0
    );
    for (k, (label, colour, points)) in series.iter().enumerate() {
        let path: Vec<String> = points
            .iter()
            .map(|&(t, m)| format!("{:.1},{:.1}", px(t), py(m)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline fill="none" stroke="{colour}" stroke-width="2" points="{}"/>"#,
            path.join(" ")
        );
        let reach = time_to_reach(points, LEVEL).map_or("never reaches 0.8".to_owned(), |t| {
            format!("0.8 at {t:.2} s")
        });
        let y = top + 20.0 + 20.0 * k as f64;
        let _ = writeln!(
            s,
            r#"<line x1="{x0}" y1="{y}" x2="{x1}" y2="{y}" stroke="{colour}" stroke-width="2"/><text x="{xt}" y="{yt}">{label} ({reach})</text>"#,
            x0 = left + 20.0,
            x1 = left + 50.0,
            xt = left + 58.0,
            yt = y + 4.0
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Reads the two files named on the command line (or the drum scenarios' default outputs),
/// writes the chart and prints the arrival times.
pub fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: &str| args.get(k).cloned().unwrap_or(default.to_owned());
    let dem_file = arg(0, "out/drum_dem_mixing/thermo.csv");
    let ext_file = arg(1, "out/drum_extrapolate/thermo.csv");
    let out = arg(2, "out/drum_mixing.svg");
    let read = |f: &str| -> Result<Vec<(f64, f64)>, Box<dyn Error>> {
        let text = std::fs::read_to_string(f).map_err(|e| format!("cannot read `{f}`: {e}"))?;
        Ok(curve(&text, COLUMN).map_err(|e| format!("{f}: {e}"))?)
    };
    let (dem, ext) = (read(&dem_file)?, read(&ext_file)?);
    let chart = svg(&[
        ("full DEM", "#1f77b4", &dem),
        ("steady-state extrapolation", "#d62728", &ext),
    ]);
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&out, chart)?;
    let (a, b) = (time_to_reach(&dem, LEVEL), time_to_reach(&ext, LEVEL));
    println!("Lacey {LEVEL} reached: DEM {a:?} s, extrapolation {b:?} s");
    if let (Some(a), Some(b)) = (a, b) {
        println!("extrapolation / DEM = {:.3}", b / a);
    }
    println!("chart written to {out}");
    Ok(())
}
