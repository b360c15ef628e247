//! Kill `grist run` with SIGKILL at random moments: every file it leaves behind (dumps, their
//! collections, `thermo.csv`, the residence CSV, state files, bed CSVs, restart files,
//! `summary.json`) must load or parse, and resuming from the newest restart file completes the
//! run as the one that was never killed. SIGTERM stops a run cleanly with a restart file. Files are written to a temporary name and renamed, and the CSVs grow by
//! whole rows, so a kill can only leave a `.<name>.tmp` file, which readers never open.

use std::{
    path::{Path, PathBuf},
    process::{Command, Stdio},
    time::Duration,
};

use grist::core::{CounterRng, RngStream};

const SCENARIO: &str = "tests/scenarios/good/kill_small.ron";

/// Every regular file below `dir` that is not a temporary.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            out.extend(files(&p));
        } else if !(name.starts_with('.') && name.ends_with(".tmp")) {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// A CSV with a header of `columns` names (when given) and whole rows of numbers.
fn check_csv(path: &Path, first: &str, columns: Option<usize>) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "{}: a cut row",
        path.display()
    );
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        return;
    };
    assert!(
        header.starts_with(first),
        "{}: header {header}",
        path.display()
    );
    let n = columns.unwrap_or_else(|| header.split(',').count());
    for (k, line) in lines.enumerate() {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols.len(), n, "{} row {}: {line}", path.display(), k + 2);
        for c in &cols[..n.min(11)] {
            assert!(
                c.parse::<f64>().is_ok(),
                "{} row {}: `{c}` is not a number",
                path.display(),
                k + 2
            );
        }
    }
}

/// Loads or parses `path` by its kind.
fn check(path: &Path) {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    match ext.as_deref() {
        Some("vtu") | Some("vti") => {
            vtkio::Vtk::import(path)
                .unwrap_or_else(|e| panic!("{}: not a VTK file: {e}", path.display()));
        }
        Some("pvd") => {
            let text = std::fs::read_to_string(path).unwrap();
            assert!(
                text.trim_end().ends_with("</VTKFile>"),
                "{}",
                path.display()
            );
            // Every dataset a collection lists was written before it.
            for part in text.split("file=\"").skip(1) {
                let file = part.split('"').next().unwrap();
                let data = path.parent().unwrap().join(file);
                assert!(data.is_file(), "{} lists missing {file}", path.display());
            }
        }
        Some("json") => {
            let text = std::fs::read_to_string(path).unwrap();
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("{}: {e}\n{text}", path.display()));
        }
        Some("restart") => {
            grist::scenario::restart::read(path).unwrap_or_else(|e| panic!("{e}"));
        }
        Some("state") => {
            grist::io::state::SteadyStateFile::read(path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
        Some("csv") if name == "thermo.csv" => check_csv(path, "step,time", None),
        Some("csv") if name == "residence.csv" => check_csv(path, "id,t_in", Some(4)),
        Some("csv") => check_csv(path, "id,x,y,z", Some(12)),
        _ => panic!("unexpected file {}", path.display()),
    }
}

/// The final state hash in `dir`'s `summary.json`.
fn state_hash(dir: &Path) -> String {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    s["state_hash"].as_str().unwrap().to_owned()
}

#[test]
fn files_left_by_a_killed_run_all_load() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let tmp = std::env::temp_dir().join(format!("grist_kill_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    // How long a whole run takes here, to spread the kills over it.
    let out = tmp.join("whole");
    let t = std::time::Instant::now();
    let status = Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&scenario)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let whole = t.elapsed().as_secs_f64();
    let whole_hash = state_hash(&out);
    let mut kinds = std::collections::BTreeSet::new();
    let (mut checked, mut resumed) = (0, 0);
    for k in 0..24u64 {
        let out = tmp.join(format!("kill_{k}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_grist"))
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(&scenario)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut rng = CounterRng::new(77, k, 0, RngStream::User);
        std::thread::sleep(Duration::from_secs_f64(rng.uniform() * whole * 1.1));
        // SIGKILL: no handler runs, the process stops wherever it is.
        let _ = child.kill();
        let _ = child.wait();
        for f in files(&out) {
            check(&f);
            kinds.insert(f.extension().unwrap().to_string_lossy().into_owned());
            checked += 1;
        }
        // The newest restart file finishes the run as the one never killed.
        let newest = out.join("restart/periodic.restart");
        if newest.is_file() {
            let o = Command::new(env!("CARGO_BIN_EXE_grist"))
                .args(["resume", "--quiet"])
                .arg(&newest)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            assert_eq!(
                state_hash(&out),
                whole_hash,
                "kill {k}: the resumed run differs"
            );
            resumed += 1;
        }
    }
    println!(
        "24 kills over a {whole:.2} s run: {checked} files left behind, all load ({kinds:?}); {resumed} resumed from the newest restart file to the uninterrupted state"
    );
    assert!(resumed >= 5, "only {resumed} kills left a restart file");
    assert!(
        kinds.len() >= 5,
        "the kills fell too early to test much: {kinds:?}"
    );
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn sigterm_writes_a_restart_file_and_the_resumed_run_completes_as_the_whole_one() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let tmp = std::env::temp_dir().join(format!("grist_sigterm_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let run = |out: &Path| {
        Command::new(env!("CARGO_BIN_EXE_grist"))
            .args(["run", "--quiet", "--out"])
            .arg(out)
            .arg(&scenario)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let whole = tmp.join("whole");
    assert!(run(&whole).wait().unwrap().success());
    let hash = |dir: &Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        (
            s["state_hash"].as_str().unwrap().to_owned(),
            s["status"].as_str().unwrap().to_owned(),
        )
    };
    // Stop a run part-way (the first delay that lands inside it).
    let out = tmp.join("stopped");
    let mut stopped = None;
    for delay in [0.15, 0.08, 0.25, 0.04] {
        let _ = std::fs::remove_dir_all(&out);
        let child = run(&out);
        std::thread::sleep(Duration::from_secs_f64(delay));
        let _ = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        if String::from_utf8_lossy(&o.stderr).contains("interrupted by a signal") {
            stopped = Some(o);
            break;
        }
    }
    let o = stopped.expect("no SIGTERM landed inside the run");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("interrupted by a signal") && stderr.contains("grist resume"),
        "{stderr}"
    );
    assert!(
        hash(&out).1.starts_with("failed: interrupted"),
        "{:?}",
        hash(&out)
    );
    for f in files(&out) {
        check(&f);
    }
    // The thermo table ends on the step the signal stopped the run after.
    let step: String = stderr
        .split("after step ")
        .nth(1)
        .map(|t| t.chars().take_while(char::is_ascii_digit).collect())
        .unwrap_or_default();
    let thermo = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    let last = thermo.lines().last().unwrap().split(',').next().unwrap();
    assert_eq!(last, step, "{stderr}\n{thermo}");
    // The scenario's `Restart` system names the file the interrupted run writes.
    let o = Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(["resume", "--quiet"])
        .arg(out.join("restart/periodic.restart"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(hash(&out).0, hash(&whole).0, "the resumed run differs");
    assert_eq!(hash(&out).1, "completed");
    std::fs::remove_dir_all(&tmp).unwrap();
}
