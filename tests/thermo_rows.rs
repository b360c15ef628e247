//! `thermo.csv` has a row on the last step of every run stage, whatever `thermo_every` is
//! (as LIGGGHTS prints thermo on a run's last step), never two rows for one step; and a
//! `Pour` that falls short says so on stderr and in `summary.json`, and publishes
//! `insert[k].inserted`.

use std::{
    path::{Path, PathBuf},
    process::Command,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grist_thermo_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The header and the rows of a `thermo.csv`, each row as its fields.
fn table(out: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

fn steps(rows: &[Vec<String>]) -> Vec<u64> {
    rows.iter().map(|r| r[0].parse().unwrap()).collect()
}

/// `text` run through the library into `out`.
fn run(text: &str, out: &Path) -> grist::scenario::RunReport {
    let file = root().join("tests/scenarios/good/thermo.ron");
    let loaded = grist::scenario::load_str(&file, text, Some(out)).unwrap();
    let mut runner = grist::scenario::Runner::new(loaded, 1).unwrap();
    runner.run(&mut grist::scenario::Silent).unwrap()
}

#[test]
fn a_run_until_that_converges_between_rows_leaves_a_row_with_converged_one() {
    let text = std::fs::read_to_string(root().join("tests/scenarios/good/steady_small.ron"))
        .unwrap()
        .replace("thermo_every: 500", "thermo_every: 7000");
    let out = temp_dir("until");
    let report = run(&text, &out);
    let (header, rows) = table(&out);
    let steps = steps(&rows);
    let last = *steps.last().unwrap();
    assert!(report.summary.status == "completed", "{:?}", report.summary);
    assert!(last < 60_000, "the bed did not converge: {steps:?}");
    assert_ne!(
        last % 7000,
        0,
        "converged on a row of the interval: pick another"
    );
    assert_eq!(last, report.summary.steps, "{steps:?}");
    let k = header.iter().position(|h| h == "bed.converged").unwrap();
    assert_eq!(rows.last().unwrap()[k].parse::<f64>().unwrap(), 1.0);
    let mut unique = steps.clone();
    unique.dedup();
    assert_eq!(unique, steps, "a step has two rows");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn every_run_stage_ends_on_a_row_and_no_step_has_two() {
    let text = std::fs::read_to_string(root().join("tests/scenarios/good/euler_small.ron"))
        .unwrap()
        .replace("thermo_every: 20", "thermo_every: 1000")
        .replace(
            "stages: [Run(steps: 80)]",
            "stages: [Run(steps: 140), Run(steps: 60), Run(steps: 800), Run(steps: 3)]",
        );
    let out = temp_dir("stages");
    run(&text, &out);
    let (_, rows) = table(&out);
    // Step 0, the end of each stage (1000 is also on the interval: one row).
    assert_eq!(steps(&rows), [0, 140, 200, 1000, 1003]);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_pour_that_falls_short_warns_and_publishes_what_it_inserted() {
    // 20,000 beads a second for 5 ms into a slab that holds a few hundred at most.
    let text = std::fs::read_to_string(root().join("tests/scenarios/good/euler_small.ron"))
        .unwrap()
        .replace(
            "Pack(region: Box(lo: (0, 0, 0.0005), hi: (0.01, 0.01, 0.006)), count: 200, radius: Uniform(3e-4, 4e-4), material: \"glass\", velocity: (0.1, 0.0, -0.2)),",
            "Pour(region: Box(lo: (0, 0, 0.008), hi: (0.01, 0.01, 0.0088)), rate: 2e5, until: 5e-3, radius: Constant(4e-4), material: \"glass\"),",
        )
        .replace("stages: [Run(steps: 80)]", "stages: [Run(steps: 2500)]");
    assert!(text.contains("Pour("));
    let dir = temp_dir("pour");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("pour.ron");
    std::fs::write(&file, &text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let warning = stderr
        .lines()
        .find(|l| l.contains("insert[0]: less insertions than requested"))
        .unwrap_or_else(|| panic!("no shortfall warning in\n{stderr}"));
    // 2e5/s × 5 ms = 1000 due.
    assert!(warning.contains("of the 1000 particles due"), "{warning}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("less insertions than requested"),
        "{summary}"
    );
    let (header, rows) = table(&out);
    let k = header
        .iter()
        .position(|h| h == "insert[0].inserted")
        .unwrap();
    let inserted: f64 = rows.last().unwrap()[k].parse().unwrap();
    let particles: f64 = rows.last().unwrap()[2].parse().unwrap();
    assert_eq!(inserted, particles, "every particle comes from the pour");
    assert!(inserted > 0.0 && inserted < 1000.0, "{inserted}");
    assert!(
        warning.contains(&format!("poured {inserted} of")),
        "{warning}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
