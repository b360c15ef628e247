//! Restart files: a run resumed from the restart file its `WriteRestart` stage wrote at step
//! k ends, at step n, with every particle component, the contact state and every output
//! identical to the bit to the run that never stopped, on one and on two threads; truncated,
//! bit-flipped, wrong-version and wrong-magic restart files are refused with a clear error.

use std::{
    path::{Path, PathBuf},
    process::{Command, Output},
};

use grist::scenario::restart;

const SCENARIO: &str = "tests/scenarios/good/restart_small.ron";

fn grist(args: &[&str], extra: &[&Path]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_grist"));
    c.args(args);
    for p in extra {
        c.arg(p);
    }
    c.output().unwrap()
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grist_restart_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `thermo.csv` without its wall-time column.
fn thermo(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("thermo.csv"))
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_owned() + "\n")
        .collect()
}

fn state_hash(dir: &Path) -> String {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    s["state_hash"].as_str().unwrap().to_owned()
}

#[test]
fn a_resumed_run_is_the_run_that_never_stopped_on_one_and_two_threads() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let whole = temp("whole");
    let o = grist(
        &["run", "--quiet", "--threads", "1", "--out"],
        &[&whole, &scenario],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let saved = restart::read(&whole.join("restart/r.restart")).unwrap();
    assert_eq!((saved.world.step, saved.stage, saved.done), (230, 2, 0));
    // The periodic restart file holds the last multiple of 100 steps, in the middle of the
    // second Run stage.
    let periodic = restart::read(&whole.join("restart/periodic.restart")).unwrap();
    assert_eq!(
        (periodic.world.step, periodic.stage, periodic.done),
        (400, 2, 170)
    );
    let end = restart::read(&whole.join("end.restart")).unwrap();
    for (threads, from) in [("1", "r"), ("2", "r"), ("2", "periodic")] {
        let resumed = temp(&format!("resumed_{threads}_{from}"));
        let o = grist(
            &["resume", "--quiet", "--threads", threads, "--out"],
            &[&resumed, &whole.join(format!("restart/{from}.restart"))],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // Every component of every particle, in table order, and the contact state.
        let again = restart::read(&resumed.join("end.restart")).unwrap();
        assert_eq!(again.world.step, 460);
        assert_eq!(
            again.world.particles, end.world.particles,
            "{threads} thread(s): particles differ"
        );
        // Every plugin's section (the contact state, averages, forcing, mixing, residence,
        // outputs), compared as text: the steady-state test holds NaN (no previous sample)
        // in places.
        let keys = |w: &restart::WorldState| -> Vec<String> {
            w.sections.iter().map(|s| s.key.clone()).collect()
        };
        assert_eq!(keys(&again.world), keys(&end.world));
        // Two are compared below instead: the list of files written (the resumed run did not
        // write the restart file it started from) and `thermo.csv` (its wall-time column).
        let compared = again.world.sections.iter().zip(&end.world.sections);
        for (a, b) in compared.filter(|(a, _)| !["outputs", "thermo"].contains(&&*a.key)) {
            assert_eq!(a.data, b.data, "{threads} thread(s): `{}` differs", a.key);
        }
        assert_eq!(state_hash(&resumed), state_hash(&whole));
        assert_eq!(
            std::fs::read(resumed.join("end.csv")).unwrap(),
            std::fs::read(whole.join("end.csv")).unwrap()
        );
        assert_eq!(thermo(&resumed), thermo(&whole), "thermo.csv differs");
        assert_eq!(
            std::fs::read_to_string(resumed.join("particles.pvd")).unwrap(),
            std::fs::read_to_string(whole.join("particles.pvd")).unwrap()
        );
        std::fs::remove_dir_all(&resumed).unwrap();
    }
    println!(
        "resumed at step 230 (1 and 2 threads) and 400 (periodic, 2 threads): {} particles identical at step 460",
        end.world.particles.len()
    );
    std::fs::remove_dir_all(&whole).unwrap();
}

#[test]
fn damaged_restart_files_are_refused_with_a_clear_error() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let dir = temp("damaged");
    let o = grist(&["run", "--quiet", "--out"], &[&dir, &scenario]);
    assert!(o.status.success());
    let good = std::fs::read(dir.join("restart/r.restart")).unwrap();
    let mut version = good.clone();
    // A restart file of the layout before the plugins' sections.
    version[8] = 1;
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x20;
    let mut magic = good.clone();
    magic[0] = b'X';
    let cases: [(&str, Vec<u8>, &str); 5] = [
        (
            "truncated",
            good[..good.len() / 3].to_vec(),
            "truncated or padded",
        ),
        ("flipped", flipped, "corrupt (checksum mismatch)"),
        (
            "version",
            version,
            "of layout version 1; this build reads version 2",
        ),
        ("magic", magic, "not a Grist restart file (bad magic)"),
        (
            "state",
            std::fs::read(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("assets/scenarios/data/drum_sample/drum_steady.state"),
            )
            .unwrap(),
            "not a Grist restart file (bad magic)",
        ),
    ];
    // Files that pass their checksum but do not fit their scenario: a particle's contact
    // slot out of range (the DEM's own check), a section missing, one of another scenario,
    // one of another version.
    let edited = |edit: &dyn Fn(&mut restart::WorldState)| {
        let mut r = restart::from_bytes(&good).unwrap();
        edit(&mut r.world);
        restart::to_bytes(&r).unwrap()
    };
    let slot = edited(&|w| {
        let dem = w.sections.iter_mut().find(|s| s.key == "dem").unwrap();
        // The first particle's `(id, material, slot)`.
        let text = &dem.data;
        let at = text.find("particles:[(").unwrap() + "particles:[(".len();
        let end = at + text[at..].find(')').unwrap();
        let (id, material, _) = {
            let f: Vec<&str> = text[at..end].split(',').collect();
            (f[0], f[1], f[2])
        };
        let text = format!("{}{id},{material},1000000{}", &text[..at], &text[end..]);
        dem.data = text;
    });
    let missing = edited(&|w| w.sections.retain(|s| s.key != "thermo"));
    let other = edited(&|w| w.sections[1].key = "euler:nope".into());
    let newer = edited(&|w| w.sections[0].version = 9);
    let cases: Vec<(&str, Vec<u8>, &str)> = cases
        .into_iter()
        .chain([
            (
                "unfit",
                slot,
                "does not fit its scenario: state of `dem`: a particle slot beyond",
            ),
            (
                "missing",
                missing,
                "does not fit its scenario: it holds no state of `thermo`",
            ),
            (
                "other",
                other,
                "it holds state of `euler:nope`, which this scenario does not have",
            ),
            (
                "newer",
                newer,
                "its state of `dem` is of version 9; this build reads version 1",
            ),
        ])
        .collect();
    for (name, bytes, message) in cases {
        if !["unfit", "missing", "other", "newer"].contains(&name) {
            let e = restart::from_bytes(&bytes).unwrap_err();
            assert!(e.to_string().contains(message), "{name}: {e}");
        }
        let file = dir.join(format!("{name}.restart"));
        std::fs::write(&file, &bytes).unwrap();
        let o = grist(&["resume", "--quiet", "--out"], &[&dir.join("x"), &file]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(message) && stderr.contains(&*file.to_string_lossy()),
            "{name}: {stderr}"
        );
        assert!(!dir.join("x").exists(), "{name}: output written");
    }
    // What is not a regular file is refused at once, never read until memory runs out.
    for (file, message) in [
        (Path::new("/dev/zero"), "is not a regular file"),
        (dir.as_path(), "is a folder, not a file"),
    ] {
        let o = grist(&["resume", "--quiet", "--out"], &[&dir.join("x"), file]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {stderr}", file.display());
        assert!(stderr.contains(message), "{stderr}");
        assert!(!dir.join("x").exists(), "output written");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Sets particle 5's velocity to NaN during step `at` (before the non-finite check).
fn fault_at(
    at: u64,
) -> impl FnMut(
    bevy_ecs::system::Res<grist::core::SimClock>,
    bevy_ecs::system::Query<(&grist::core::ParticleId, &mut grist::core::Velocity)>,
) {
    move |clock, mut particles| {
        if clock.step == at {
            for (id, mut v) in &mut particles {
                if id.0 == 5 {
                    v.0.y = f64::NAN;
                }
            }
        }
    }
}

/// A value that becomes non-finite at step n stops the run with an error that names the
/// restart file of step n − 1, built by replaying from the newest restart file (or from the
/// start when there is none yet); resuming it without the fault ends as the run that never
/// failed.
#[test]
fn a_non_finite_value_leaves_a_restart_file_of_the_last_good_step() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let whole = temp("nan_whole");
    let o = grist(
        &["run", "--quiet", "--threads", "2", "--out"],
        &[&whole, &scenario],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let end = restart::read(&whole.join("end.restart")).unwrap();
    // Step 57: before any restart file (replayed from the start); step 337: after the
    // periodic one of step 300.
    for (at, stage, done) in [(57u64, 0usize, 56u64), (337, 2, 106)] {
        let dir = temp(&format!("nan_{at}"));
        let loaded = grist::scenario::load(&scenario, Some(&dir)).unwrap();
        let mut runner = grist::scenario::Runner::new(loaded, 2).unwrap();
        runner.sim.add_systems_in(
            grist::core::SimStep,
            grist::core::StepSystems::PostForce,
            fault_at(at),
        );
        let e = runner.run(&mut grist::scenario::Silent).unwrap_err();
        let file = dir.join(grist::scenario::LAST_GOOD_RESTART);
        let message = e.to_string();
        assert!(
            message.contains(&format!(
                "particle 5: velocity became non-finite at step {at}"
            )) && message.contains(&format!("last good step {} is saved in", at - 1))
                && message.contains(&*file.to_string_lossy()),
            "{message}"
        );
        assert_eq!(e.exit_code(), 1);
        let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        assert!(summary.contains("last good step"), "{summary}");
        assert!(!dir.join(".replay").exists(), "scratch folder left behind");
        // The thermo table ends on the last good step.
        let thermo = std::fs::read_to_string(dir.join("thermo.csv")).unwrap();
        let last = thermo.lines().last().unwrap().split(',').next().unwrap();
        assert_eq!(last, (at - 1).to_string(), "{thermo}");
        let saved = restart::read(&file).unwrap();
        assert_eq!(
            (saved.world.step, saved.stage, saved.done),
            (at - 1, stage, done)
        );
        assert_eq!(saved.out_dir, dir);
        // Resumed without the fault, the run ends as the one that never failed.
        let o = grist(&["resume", "--quiet", "--threads", "1"], &[&file]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let again = restart::read(&dir.join("end.restart")).unwrap();
        assert_eq!(again.world.particles, end.world.particles, "fault at {at}");
        assert_eq!(state_hash(&dir), state_hash(&whole));
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::remove_dir_all(&whole).unwrap();
}
