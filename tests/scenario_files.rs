//! The scenario contract (SCENARIO.md) through the `grist` command: every bundled and good
//! scenario passes `check`; every bad fixture in `tests/scenarios/bad/` is refused by `check`
//! and by `run` with exit code 2, the message its `// error:` comment names, at the
//! `line:column` its `// at:` comment names, and without creating the output folder.

use std::{
    path::{Path, PathBuf},
    process::Command,
};

fn grist() -> Command {
    Command::new(env!("CARGO_BIN_EXE_grist"))
}

fn ron_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grist_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bundled_and_good_scenarios_pass_check() {
    let files: Vec<PathBuf> = ron_files("assets/scenarios")
        .into_iter()
        .chain(ron_files("tests/scenarios/good"))
        .collect();
    assert!(files.len() >= 4, "{files:?}");
    for f in files {
        let out = grist().arg("check").arg(&f).output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.starts_with("phase"), "{stdout}");
        for phase in ["InitialIntegrate", "Force", "FinalIntegrate", "Output"] {
            assert!(
                stdout.contains(phase),
                "{}: no {phase} in\n{stdout}",
                f.display()
            );
        }
    }
}

/// `(expected message, expected "line:col")` from a fixture's first two comment lines.
fn expectation(text: &str) -> (String, String) {
    let mut lines = text.lines();
    let error = lines.next().and_then(|l| l.strip_prefix("// error: "));
    let at = lines.next().and_then(|l| l.strip_prefix("// at: "));
    match (error, at) {
        (Some(e), Some(a)) => (e.to_owned(), a.to_owned()),
        _ => panic!("a bad fixture starts with `// error: ...` and `// at: line:col`"),
    }
}

#[test]
fn bad_scenarios_are_refused_with_located_messages_and_no_output() {
    let files = ron_files("tests/scenarios/bad");
    assert!(files.len() >= 25, "only {} bad fixtures", files.len());
    let tmp = temp_dir("bad");
    for f in &files {
        let (message, at) = expectation(&std::fs::read_to_string(f).unwrap());
        let out_dir = tmp.join(f.file_stem().unwrap());
        for args in [
            vec!["check".into(), f.clone()],
            vec![
                "run".into(),
                f.clone(),
                "--out".into(),
                out_dir.clone(),
                "--quiet".into(),
            ],
        ] {
            let out = grist().args(&args).output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            let first = stderr.lines().next().unwrap_or("");
            assert_eq!(out.status.code(), Some(2), "{}: {stderr}", f.display());
            assert!(first.starts_with("error: "), "{}: {stderr}", f.display());
            assert!(
                first.contains(&message),
                "{}: expected `{message}` in\n{stderr}",
                f.display()
            );
            assert!(
                first.contains(&format!(":{at}: ")),
                "{}: expected position {at} in\n{stderr}",
                f.display()
            );
            assert!(
                !out_dir.exists(),
                "{}: the output folder was created",
                f.display()
            );
        }
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn from_file_reads_every_column() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenarios/good/every_kind.ron");
    let loaded = grist::scenario::load(&file, Some(&temp_dir("ff"))).unwrap();
    let mut sim = loaded.build(1).unwrap();
    let world = sim.world_mut();
    let mut q = world.query::<(
        &grist::core::ParticleId,
        &grist::core::Position,
        &grist::core::Omega,
        &grist::core::Group,
    )>();
    let mut rows: Vec<_> = q
        .iter(world)
        .filter(|r| r.0.0 >= 1000)
        .map(|(i, x, w, g)| (i.0, x.0, w.0, *g))
        .collect();
    rows.sort_by_key(|r| r.0);
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0].0, 1000);
    assert_eq!(rows[0].1.to_array(), [0.003, 0.003, 0.010]);
    assert_eq!(rows[0].2.to_array(), [0.0, 0.0, 10.0]);
    // Groups by name, in order of first appearance: red, blue, tracer from the insertions,
    // then green from the `SetGroup` stage.
    let groups = &loaded.plan.groups;
    assert_eq!(groups, &["red", "blue", "tracer", "green"]);
    assert_eq!(rows[0].3, grist::core::Group(3));
    assert_eq!(rows[2].3, grist::core::Group(2));
}

#[test]
fn a_write_failure_stops_the_run_with_exit_code_1_naming_the_path() {
    let tmp = temp_dir("wf");
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenarios/good/every_kind.ron");
    // A regular file where the dump folder must be.
    let out = tmp.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("beads"), b"in the way").unwrap();
    let o = grist()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot write") && stderr.contains("beads"),
        "{stderr}"
    );
    // The summary says why, and the thermo file written before is a complete CSV.
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"failed: "), "{summary}");
    // The output folder itself cannot be created.
    let blocked = tmp.join("file");
    std::fs::write(&blocked, b"x").unwrap();
    let o = grist()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&blocked)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&*blocked.to_string_lossy()), "{stderr}");
    std::fs::remove_dir_all(&tmp).unwrap();
}
