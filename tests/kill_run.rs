//! Kill `grist run` with SIGKILL at random moments: every file it leaves behind (dumps, their
//! collections, `thermo.csv`, the residence CSV, state files, bed CSVs, `summary.json`) must
//! load or parse. Files are written to a temporary name and renamed, and the CSVs grow by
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
    let mut kinds = std::collections::BTreeSet::new();
    let mut checked = 0;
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
    }
    println!("24 kills over a {whole:.2} s run: {checked} files left behind, all load ({kinds:?})");
    assert!(
        kinds.len() >= 5,
        "the kills fell too early to test much: {kinds:?}"
    );
    std::fs::remove_dir_all(&tmp).unwrap();
}
