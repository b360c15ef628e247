//! Euler output read back independently: `.vti` dumps through VTK's own reader (Python `vtk`;
//! skipped with a printed reason when absent), steady-state detection through `thermo.csv` and
//! `RunUntil`, and state files: exact round trip, refusal of damaged files.

use std::{path::Path, process::Command};

use grist::euler::EulerField;
use grist::io::{problem::FileProblem, state::SteadyStateFile};
use grist::scenario::{Runner, Silent};

fn scenario(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/scenarios/good/{name}.ron"))
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("grist_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(name: &str, out: &Path) -> Runner {
    let loaded = grist::scenario::load(&scenario(name), Some(out)).unwrap();
    let mut runner = Runner::new(loaded, 1).unwrap();
    runner.run(&mut Silent).unwrap();
    runner
}

fn field<'a>(runner: &'a mut Runner, id: &str) -> &'a EulerField {
    let world = runner.sim.world_mut();
    let mut q = world.query::<&EulerField>();
    let e = q
        .iter(world)
        .position(|f| f.config.id == id)
        .expect("no such field");
    q.iter(world).nth(e).unwrap()
}

#[test]
fn vtk_reads_the_euler_dumps_with_the_field_values() {
    let out = temp_dir("vti");
    let mut runner = run("euler_small", &out);
    for id in ["now", "mean"] {
        let py = Command::new("python3")
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk_read.py"))
            .arg(out.join(format!("{id}.pvd")))
            .output();
        let py = match py {
            Ok(o) if o.status.code() == Some(3) => {
                println!("SKIPPED: {}", String::from_utf8_lossy(&o.stderr).trim());
                return;
            }
            Ok(o) => o,
            Err(e) => {
                println!("SKIPPED: python3 not runnable: {e}");
                return;
            }
        };
        assert!(
            py.status.success(),
            "{}",
            String::from_utf8_lossy(&py.stderr)
        );
        let read: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
        let last = read.as_array().unwrap().last().unwrap().clone();
        assert!(
            last["file"]
                .as_str()
                .unwrap()
                .ends_with(&format!("{id}_80.vti"))
        );
        let f = field(&mut runner, id);
        let g = f.grid;
        let dims: Vec<u64> = last["dims"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect();
        assert_eq!(dims, [g.n.x as u64 + 1, g.n.y as u64 + 1, g.n.z as u64 + 1]);
        assert_eq!(last["cells"].as_u64(), Some(g.len() as u64));
        for a in 0..3 {
            let o = last["origin"][a].as_f64().unwrap();
            let h = last["spacing"][a].as_f64().unwrap();
            assert!(
                (o - g.lo[a]).abs() <= 1e-7 * g.h[a],
                "origin {o} vs {}",
                g.lo[a]
            );
            assert!(
                (h - g.h[a]).abs() <= 1e-7 * g.h[a],
                "spacing {h} vs {}",
                g.h[a]
            );
        }
        let arrays = last["arrays"].as_object().unwrap();
        for (p, &o) in f.layout.properties.iter().zip(&f.layout.offsets) {
            let nc = p.components();
            let values: Vec<f64> = arrays[p.name()]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(values.len(), g.len() * nc);
            for c in 0..g.len() {
                for a in 0..nc {
                    assert_eq!(values[c * nc + a], f.value(c, o + a), "{id}.{}", p.name());
                }
            }
            if let Some(t) = &f.temporal {
                let var = arrays[&format!("{}_var", p.name())].as_array().unwrap();
                for c in 0..g.len() {
                    for a in 0..nc {
                        assert_eq!(var[c * nc + a].as_f64().unwrap(), t.variance(c, o + a));
                    }
                }
            }
        }
        assert!(arrays.contains_key("count"));
        let nonzero = arrays["vf"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|v| v.as_f64().unwrap() > 0.0)
            .count();
        assert!(nonzero > 0, "{id}: every cell empty");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn run_until_stops_where_the_converged_flag_flips_and_the_state_round_trips() {
    let out = temp_dir("steady");
    let mut runner = run("steady_small", &out);
    let steps = runner.sim.clock().step;
    assert!(steps < 60_000, "the resting bed never converged");
    assert_eq!(steps % 500, 0, "stops on an evaluation step");
    let csv = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "bed.converged")
        .expect("no bed.converged column");
    assert!(header.contains(&"bed.vf.ratio") && header.contains(&"bed.mass.proposed_variance"));
    let rows: Vec<(u64, f64)> = lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0].parse().unwrap(), c[col].parse().unwrap_or(f64::NAN))
        })
        .collect();
    let (last_step, last) = *rows.last().unwrap();
    assert_eq!(
        (last_step, last),
        (steps, 1.0),
        "the last row is the converged step"
    );
    assert!(
        rows[..rows.len() - 1].iter().all(|r| r.1 != 1.0),
        "converged only at the end"
    );
    println!("steady_small converged at step {steps}");

    let f = field(&mut runner, "bed");
    let saved = SteadyStateFile::read(&out.join("state/bed.state")).unwrap();
    let live = SteadyStateFile::of(f).unwrap();
    assert_eq!(saved, live, "the state file round-trips exactly");
    assert!(saved.converged);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&saved.temporal.acc), bits(&live.temporal.acc));

    let bytes = std::fs::read(out.join("state/bed.state")).unwrap();
    let refuse = |b: Vec<u8>, what: &str| {
        let e = SteadyStateFile::from_bytes(&b).unwrap_err();
        assert!(e.to_string().contains(what), "expected `{what}` in `{e}`");
        e
    };
    let e = refuse(bytes[..bytes.len() - 9].to_vec(), "truncated");
    assert!(matches!(e, FileProblem::Length { .. }), "{e:?}");
    refuse(bytes[..10].to_vec(), "not a Grist state file");
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 0x10;
    assert_eq!(refuse(flipped, "checksum"), FileProblem::Checksum);
    let mut version = bytes.clone();
    version[8] = 9;
    refuse(version, "version 9");
    let mut magic = bytes.clone();
    magic[0] = b'X';
    refuse(magic, "bad magic");
    let e = SteadyStateFile::read(&out.join("missing.state")).unwrap_err();
    assert!(e.to_string().contains("missing.state"), "{e}");
    std::fs::remove_dir_all(&out).unwrap();
}
