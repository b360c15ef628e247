//! The silo's outlet and inventory: every bead poured is still in the domain or was removed,
//! the inventory counts the beads inside, and a run resumed from its restart file (on one or
//! two threads) continues to the same bits, tallies included.

use std::{path::Path, process::Command};

/// `grist run`/`resume` with `args`, which must succeed.
fn grist(args: &[&str], out: &Path, input: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(args)
        .arg("--out")
        .arg(out)
        .arg(input)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The rows of `thermo.csv` as (header, rows of values), without the wall time.
fn thermo(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("thermo.csv")).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect::<Vec<_>>());
    let mut header = lines.next().unwrap();
    header.pop();
    let rows = lines.map(|mut r| {
        r.pop();
        r
    });
    (header, rows.collect())
}

#[test]
fn every_bead_poured_is_inside_or_removed_and_a_resumed_run_continues_to_the_same_bits() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("grist_silo_{}", std::process::id()));
    let whole = tmp.join("whole");
    grist(
        &["run", "--quiet"],
        &whole,
        &root.join("tests/scenarios/good/silo_small.ron"),
    );
    let (header, rows) = thermo(&whole);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let num = |r: &[String], name: &str| r[col(name)].parse::<f64>().unwrap();
    let last = rows.last().unwrap();
    assert!(
        num(last, "outlet.count") > 50.0,
        "beads left through the orifice"
    );
    for r in rows.iter().skip(1) {
        let (inserted, left, removed) = (
            num(r, "insert[0].inserted"),
            num(r, "particles"),
            num(r, "outlet.count"),
        );
        assert_eq!(inserted, left + removed, "step {}", r[0]);
        assert!(num(r, "inside.count") <= left);
        // Beads of 0.95–1.05 mm radius and 2,500 kg/m³.
        let ball = |r: f64| 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let (lo, hi) = (ball(0.95e-3), ball(1.05e-3));
        let mass = num(r, "outlet.mass");
        assert!(
            mass >= lo * removed && mass <= hi * removed,
            "step {}",
            r[0]
        );
    }
    let end = grist::scenario::restart::read(&whole.join("end.restart")).unwrap();
    for threads in ["1", "2"] {
        let resumed = tmp.join(format!("resumed_{threads}"));
        grist(
            &["resume", "--quiet", "--threads", threads],
            &resumed,
            &whole.join("mid.restart"),
        );
        let again = grist::scenario::restart::read(&resumed.join("end.restart")).unwrap();
        assert_eq!(
            again.world.particles, end.world.particles,
            "{threads} thread(s)"
        );
        let (_, tail) = thermo(&resumed);
        assert_eq!(tail.last(), rows.last(), "{threads} thread(s): the tallies");
        assert_eq!(
            std::fs::read(resumed.join("end.csv")).unwrap(),
            std::fs::read(whole.join("end.csv")).unwrap()
        );
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}
