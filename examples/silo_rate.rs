//! Prints a silo's discharge rate from the mass inside over time, and Beverloo's correlation for it.
//!
//! `cargo run --release --example silo_rate -- runs/silo/thermo.csv [liggghts.log] [T0 T1]
//! [--orifice MM]`
//! fits a straight line to the mass still inside the silo (`inside.mass` of Grist's
//! `thermo.csv`, or the last column of the thermo table of `peers/liggghts/in.silo`'s log)
//! between `T0` and `T1` s (default 0.7 and 1.6: the bundled silo's drain, after the pour,
//! while the bed stands 33 to 19 mm high, above the orifice's 12 mm), and prints minus its slope, the discharge rate `W` (kg/s), next to
//! `W = C·ρ_b·√g·(D − k·d)^(5/2)` for the bundled silo and beads.

/// `(time s, mass inside kg)` from Grist's `thermo.csv`.
pub fn grist_curve(csv: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("no column `{name}`"))
    };
    let (t, m) = (col("time")?, col("inside.mass")?);
    Ok(lines
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            Some((c.get(t)?.parse().ok()?, c.get(m)?.parse().ok()?))
        })
        .filter(|(_, m): &(f64, f64)| m.is_finite())
        .collect())
}

/// `(time s, mass inside kg)` from the thermo rows `step t atoms nin min` of LIGGGHTS' log.
pub fn liggghts_curve(log: &str) -> Vec<(f64, f64)> {
    log.lines()
        .filter_map(|l| {
            let c: Vec<f64> = l
                .split_whitespace()
                .map(|w| w.parse().ok())
                .collect::<Option<_>>()?;
            (c.len() == 5).then(|| (c[1], c[4]))
        })
        .collect()
}

/// Minus the least-squares slope of `curve` between `t0` and `t1` (kg/s), and the number of
/// points fitted.
pub fn rate(curve: &[(f64, f64)], t0: f64, t1: f64) -> (f64, usize) {
    let pts: Vec<_> = curve.iter().filter(|(t, _)| *t >= t0 && *t <= t1).collect();
    let n = pts.len() as f64;
    let (st, sm) = pts.iter().fold((0.0, 0.0), |(a, b), (t, m)| (a + t, b + m));
    let (tm, mm) = (st / n, sm / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), (t, m)| {
        (a + (t - tm) * (m - mm), b + (t - tm) * (t - tm))
    });
    (-num / den, pts.len())
}

/// Beverloo's `W = C·ρ_b·√g·(D − k·d)^(5/2)`, kg/s (SI units).
pub fn beverloo(c: f64, bulk_density: f64, orifice: f64, k: f64, d: f64) -> f64 {
    c * bulk_density * 9.81f64.sqrt() * (orifice - k * d).powf(2.5)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `--orifice MM`: the orifice's diameter across the corners of its 48-gon, mm.
    let mut across = 12.0;
    if let Some(k) = args.iter().position(|a| a == "--orifice") {
        across = args
            .get(k + 1)
            .and_then(|v| v.parse().ok())
            .ok_or("--orifice MM")?;
        args.drain(k..k + 2);
    }
    let (files, window): (Vec<&String>, Vec<f64>) = (
        args.iter().filter(|a| a.parse::<f64>().is_err()).collect(),
        args.iter().filter_map(|a| a.parse().ok()).collect(),
    );
    let (t0, t1) = match window.as_slice() {
        [a, b] => (*a, *b),
        _ => (0.7, 1.6),
    };
    let grist = grist_curve(&std::fs::read_to_string(
        files.first().ok_or("give thermo.csv")?,
    )?)?;
    let (w, n) = rate(&grist, t0, t1);
    println!("Grist     W = {w:.5} kg/s ({n} rows between {t0} and {t1} s)");
    if let Some(log) = files.get(1) {
        let (wl, nl) = rate(&liggghts_curve(&std::fs::read_to_string(log)?), t0, t1);
        println!(
            "LIGGGHTS  W = {wl:.5} kg/s ({nl} rows); Grist / LIGGGHTS = {:.4}",
            w / wl
        );
    }
    // The orifice is a 48-gon of `across` mm across its corners: the circle of its area is
    // 0.14 % narrower. Bulk density 0.6 of the beads' 2,500 kg/m³.
    let orifice = 1e-3
        * across
        * (48.0 / std::f64::consts::TAU * (std::f64::consts::TAU / 48.0).sin()).sqrt();
    println!(
        "orifice {:.3} mm (the circle of the 48-gon's area)",
        orifice * 1e3
    );
    for (c, k) in [
        (0.58, 1.5),
        (0.55, 1.5),
        (0.65, 1.5),
        (0.58, 1.4),
        (0.58, 2.0),
    ] {
        let b = beverloo(c, 1500.0, orifice, k, 0.002);
        println!(
            "Beverloo  C = {c}, k = {k}: W = {b:.5} kg/s (Grist / Beverloo = {:.3})",
            w / b
        );
    }
    Ok(())
}
