//! Hostile input for the loaders: mutated scenario files (and the CSV and state files they
//! read), mutated state files, mutated restart files and mutated STL files are fed to the
//! scenario loader and validator, the state-file reader, the restart reader and the STL
//! reader (with the mesh it makes) for a bounded time. None may panic, and none may ask for an allocation
//! without bound: a counting allocator fails the run on any single request above 1 GiB.
//!
//! The time is `GRIST_FUZZ_SECONDS` (default 10; `.ci/run` gives 30). Mutations are drawn
//! from a counter-based generator, so a failure is reproduced by its printed round number.

mod counting;

use std::{
    panic::{AssertUnwindSafe, catch_unwind},
    path::{Path, PathBuf},
    sync::atomic::Ordering,
    time::{Duration, Instant},
};

use counting::{LIMIT, REFUSED};
use grist::core::{CounterRng, RngStream};

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn seconds() -> f64 {
    std::env::var("GRIST_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0)
}

/// Extreme values a mutation may put in place of a number.
const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1e300",
    "-1e300",
    "1e12",
    "4294967296",
    "18446744073709551615",
    "NaN",
    "inf",
    "1e-300",
    "0.0",
    "99999999999",
    "-0",
    "1e9",
];

/// `text` with one to four random edits: a byte flipped, a span deleted or duplicated, a
/// number replaced by an extreme one, the tail cut off.
fn mutate(text: &[u8], rng: &mut CounterRng) -> Vec<u8> {
    let mut t = text.to_vec();
    let edits = 1 + (rng.uniform() * 4.0) as usize;
    for _ in 0..edits {
        if t.is_empty() {
            break;
        }
        let at = (rng.uniform() * t.len() as f64) as usize % t.len();
        match (rng.uniform() * 5.0) as usize {
            0 => t[at] ^= 1 << ((rng.uniform() * 8.0) as u32 % 8),
            1 => {
                let end = (at + 1 + (rng.uniform() * 40.0) as usize).min(t.len());
                t.drain(at..end);
            }
            2 => {
                let end = (at + 1 + (rng.uniform() * 40.0) as usize).min(t.len());
                let span: Vec<u8> = t[at..end].to_vec();
                t.splice(at..at, span);
            }
            3 => {
                // The number starting at or after `at`, if any.
                if let Some(s) = (at..t.len()).find(|&k| t[k].is_ascii_digit()) {
                    let e = (s..t.len())
                        .find(|&k| !(t[k].is_ascii_alphanumeric() || b".-+".contains(&t[k])))
                        .unwrap_or(t.len());
                    let n =
                        NUMBERS[(rng.uniform() * NUMBERS.len() as f64) as usize % NUMBERS.len()];
                    t.splice(s..e, n.bytes());
                }
            }
            _ => t.truncate(at),
        }
    }
    t
}

fn ron_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    v.sort();
    v
}

/// A small ASCII STL (a tetrahedron) for the mutations.
const STL_ASCII: &str = "solid tetra
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid tetra
";

/// The same tetrahedron as a binary STL.
fn binary_stl() -> Vec<u8> {
    let triangles = grist::io::stl::parse_stl(STL_ASCII.as_bytes().to_vec(), "tetra").unwrap();
    let mut bytes = vec![0u8; 80];
    bytes.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in &triangles {
        bytes.extend_from_slice(&[0u8; 12]);
        for c in t.iter().flat_map(|v| v.to_array()) {
            bytes.extend_from_slice(&(c as f32).to_le_bytes());
        }
        bytes.extend_from_slice(&[0u8; 2]);
    }
    bytes
}

#[test]
fn mutated_scenario_and_state_files_never_panic_nor_allocate_without_bound() {
    let scenarios: Vec<(PathBuf, Vec<u8>)> = ron_files(&root().join("assets/scenarios"))
        .into_iter()
        .chain(ron_files(&root().join("tests/scenarios/good")))
        .map(|p| {
            let text = std::fs::read(&p).unwrap();
            (p, text)
        })
        .collect();
    let state =
        std::fs::read(root().join("assets/scenarios/data/drum_sample/drum_steady.state")).unwrap();
    let out = std::env::temp_dir().join(format!("grist_fuzz_{}", std::process::id()));
    // A real restart file, from a short run of a small scenario.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(["run", "--quiet", "--out"])
        .arg(out.join("source"))
        .arg(root().join("tests/scenarios/good/restart_small.ron"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let restart_file = std::fs::read(out.join("source/restart/r.restart")).unwrap();
    // Its payload alone, re-sealed after mutation, so that the RON reader sees the damage
    // (a mutated envelope fails its checksum first).
    let payload = restart_file[20..restart_file.len() - 8].to_vec();
    let stls = [STL_ASCII.as_bytes().to_vec(), binary_stl()];
    let budget = Duration::from_secs_f64(seconds());
    let start = Instant::now();
    let (mut rounds, mut accepted, mut states_read, mut restarts_read) = (0u64, 0u64, 0u64, 0u64);
    let mut meshes_read = 0u64;
    while start.elapsed() < budget {
        let mut rng = CounterRng::new(2026, rounds, 0, RngStream::User);
        // A scenario, mutated, through the loader and the validator (which also reads the
        // CSV and state files it names).
        let (file, text) = &scenarios[rounds as usize % scenarios.len()];
        let bad = mutate(text, &mut rng);
        let text = String::from_utf8_lossy(&bad).into_owned();
        let result = catch_unwind(AssertUnwindSafe(|| {
            grist::scenario::load_str(file, &text, Some(&out)).is_ok()
        }));
        match result {
            Ok(ok) => accepted += ok as u64,
            Err(_) => panic!(
                "round {rounds}: the scenario loader panicked on a mutation of {}:\n{text}",
                file.display()
            ),
        }
        // A state file, mutated, through its reader.
        let bad = mutate(&state, &mut rng);
        let result = catch_unwind(AssertUnwindSafe(|| {
            grist::io::state::SteadyStateFile::from_bytes(&bad).is_ok()
        }));
        match result {
            Ok(ok) => states_read += ok as u64,
            Err(_) => panic!("round {rounds}: the state reader panicked"),
        }
        // A restart file, mutated, and a valid envelope around a mutated payload.
        let bad = mutate(&restart_file, &mut rng);
        let sealed = grist::io::state::seal_envelope(
            &grist::scenario::restart::MAGIC,
            grist::scenario::restart::VERSION,
            &mutate(&payload, &mut rng),
        );
        for bytes in [&bad, &sealed] {
            let result = catch_unwind(AssertUnwindSafe(|| {
                grist::scenario::restart::from_bytes(bytes).is_ok()
            }));
            match result {
                Ok(ok) => restarts_read += ok as u64,
                Err(_) => panic!("round {rounds}: the restart reader panicked"),
            }
        }
        // An STL file, ASCII and binary, mutated, through the reader and the mesh it makes.
        for stl in &stls {
            let bad = mutate(stl, &mut rng);
            let result = catch_unwind(AssertUnwindSafe(|| {
                grist::io::stl::parse_stl(bad, "fuzz.stl")
                    .ok()
                    .map(|t| grist::dem::mesh::TriMesh::new(t).is_ok())
            }));
            match result {
                Ok(read) => meshes_read += read.is_some() as u64,
                Err(_) => panic!("round {rounds}: the STL reader or the mesh panicked"),
            }
        }
        assert_eq!(
            REFUSED.load(Ordering::SeqCst),
            0,
            "round {rounds}: an allocation above {LIMIT} bytes was asked for (scenario {})",
            file.display()
        );
        rounds += 1;
    }
    let _ = std::fs::remove_dir_all(&out);
    println!(
        "{rounds} rounds in {:.0} s: {accepted} mutated scenarios still valid, {states_read} mutated state files, {restarts_read} restart payloads and {meshes_read} STL files still readable",
        start.elapsed().as_secs_f64()
    );
    assert!(rounds > 0);
}

/// What the keyword-pointing fuzz puts in place of each number: the non-finite values, a
/// negative, zero, the extremes of a double, a fraction where an integer may be expected and
/// an integer too large for any integer keyword.
const REPLACEMENTS: &[&str] = &[
    "NaN",
    "inf",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "0.5",
    "99999999999999999999999",
];

/// Whether `message` names `path` or a value that holds it (`insert[0].region` for
/// `insert[0].region.lo[2]`) between backticks.
fn names_path(message: &str, path: &str) -> bool {
    message.split('`').skip(1).step_by(2).any(|t| {
        !t.is_empty()
            && (t == path
                || path
                    .strip_prefix(t)
                    .is_some_and(|rest| rest.starts_with(['.', '['])))
    })
}

/// The first message `grist check` gives for `text` (as the scenario `file`), if it refuses it.
fn refusal(file: &Path, text: &str, out: &Path) -> Option<String> {
    let result = catch_unwind(AssertUnwindSafe(|| {
        grist::scenario::load_str(file, text, Some(out)).and_then(|l| l.build(1).map(|_| ()))
    }));
    match result {
        Ok(Ok(())) => None,
        Ok(Err(e)) => Some(e.diagnostics[0].message.clone()),
        Err(_) => panic!("{}: the loader panicked on\n{text}", file.display()),
    }
}

/// Replaces every number of every bundled and good scenario, one at a time, by each of
/// [`REPLACEMENTS`], and loads and builds the result (what `grist check` does): the
/// scenario is either valid or refused, and a refusal's first message names the keyword that
/// was changed (or a value that holds it), not another. The mutations are shared among the
/// machine's cores.
#[test]
fn a_bad_number_is_reported_under_its_own_keyword() {
    let files: Vec<(PathBuf, String)> = ron_files(&root().join("assets/scenarios"))
        .into_iter()
        .chain(ron_files(&root().join("tests/scenarios/good")))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect();
    let mut jobs = Vec::new();
    for (k, (file, text)) in files.iter().enumerate() {
        let numbers = grist::scenario::Locator::new(text).numbers();
        assert!(!numbers.is_empty(), "{}", file.display());
        for n in numbers {
            for r in REPLACEMENTS {
                jobs.push((k, n.clone(), *r));
            }
        }
    }
    let out = std::env::temp_dir().join(format!("grist_keyword_fuzz_{}", std::process::id()));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let refused = std::sync::atomic::AtomicUsize::new(0);
    let wrong = std::sync::Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    let Some((k, n, r)) = jobs.get(j) else {
                        break;
                    };
                    let (file, text) = &files[*k];
                    let mutated = format!("{}{r}{}", &text[..n.bytes.start], &text[n.bytes.end..]);
                    if let Some(first) = refusal(file, &mutated, &out) {
                        refused.fetch_add(1, Ordering::SeqCst);
                        if !names_path(&first, &n.path) {
                            let line = format!("{}: `{}` = {r}: {first}", file.display(), n.path);
                            wrong.lock().unwrap().push(line);
                        }
                    }
                }
            });
        }
    });
    let _ = std::fs::remove_dir_all(&out);
    let wrong = wrong.into_inner().unwrap();
    println!(
        "{} mutations of the numbers of {} scenarios in {:.0} s: {} refused, {} naming another keyword",
        jobs.len(),
        files.len(),
        start.elapsed().as_secs_f64(),
        refused.load(Ordering::SeqCst),
        wrong.len()
    );
    assert!(
        wrong.is_empty(),
        "{} refusals name another keyword:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    assert_eq!(REFUSED.load(Ordering::SeqCst), 0);
}
