//! What a run writes, read back independently: every `.vtu` through VTK's own reader (Python
//! `vtk`; skipped with a printed reason when absent), `thermo.csv` against the dumps, and the
//! CLI against the library API.

use std::{collections::BTreeMap, path::Path, process::Command};

use grist::io::ParticleSnapshot;
use grist::scenario::{Runner, Silent};

const SCENARIO: &str = "tests/scenarios/good/every_kind.ron";

fn scenario() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO)
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("grist_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs the scenario through the library, step by step, keeping the snapshot at every dump.
fn run_with_snapshots(out: &Path) -> (Runner, BTreeMap<u64, ParticleSnapshot>) {
    let loaded = grist::scenario::load(&scenario(), Some(out)).unwrap();
    let mut runner = Runner::new(loaded, 1).unwrap();
    let mut snaps = BTreeMap::new();
    snaps.insert(0, ParticleSnapshot::gather(runner.sim.world_mut()));
    struct Keep<'a>(&'a mut Vec<u64>);
    impl grist::scenario::Progress for Keep<'_> {
        fn start(&mut self, _: u64, _: usize) {}
        fn step(&mut self, done: u64, _: f64, _: usize, _: f64) {
            self.0.push(done);
        }
        fn finish(&mut self) {}
    }
    // Run once for the files, then replay in memory for the snapshots (same seed, same bits).
    let mut steps = Vec::new();
    runner.run(&mut Keep(&mut steps)).unwrap();
    let replay = grist::scenario::load(&scenario(), Some(&out.join("replay"))).unwrap();
    let mut sim = replay.build(1).unwrap();
    for _ in 0..*steps.last().unwrap() {
        sim.step().unwrap();
        let step = sim.clock().step;
        if step.is_multiple_of(20) {
            snaps.insert(step, ParticleSnapshot::gather(sim.world_mut()));
        }
    }
    (runner, snaps)
}

#[test]
fn vtk_reads_every_dump_with_the_run_state() {
    let out = temp_dir("vtk");
    let (_runner, snaps) = run_with_snapshots(&out);
    let py = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk_read.py"))
        .arg(out.join("beads.pvd"))
        .output();
    let py = match py {
        Ok(o) if o.status.code() == Some(3) || o.status.code() == Some(127) => {
            println!(
                "SKIPPED: {} (.ci/run installs it with pip)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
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
    let read = read.as_array().unwrap();
    assert_eq!(read.len(), snaps.len(), "one dataset per dump");
    for (ds, (step, snap)) in read.iter().zip(&snaps) {
        assert!(
            ds["file"]
                .as_str()
                .unwrap()
                .ends_with(&format!("_{step}.vtu"))
        );
        let n = snap.len() as u64;
        assert_eq!(ds["points"].as_u64(), Some(n));
        assert_eq!(ds["cells"].as_u64(), Some(n));
        let f64s = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        assert_eq!(f64s(&ds["xyz"]), snap.position);
        let a = &ds["arrays"];
        let mut names: Vec<&str> = a.as_object().unwrap().keys().map(String::as_str).collect();
        names.sort_unstable();
        assert_eq!(names, ["f", "group", "id", "mass", "omega", "radius", "v"]);
        assert_eq!(f64s(&a["radius"]), snap.radius);
        assert_eq!(f64s(&a["mass"]), snap.mass);
        assert_eq!(f64s(&a["v"]), snap.velocity);
        assert_eq!(f64s(&a["omega"]), snap.omega);
        assert_eq!(f64s(&a["f"]), snap.force);
        let ids: Vec<u64> = a["id"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect();
        assert_eq!(ids, snap.id);
        let groups: Vec<u16> = a["group"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as u16)
            .collect();
        assert_eq!(groups, snap.group);
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// Kinetic energy `Σ ½·m·v² + ½·(2/5·m·r²)·ω²` of a dump, J.
fn dump_energy(s: &ParticleSnapshot) -> f64 {
    (0..s.len())
        .map(|k| {
            let v2: f64 = s.velocity[3 * k..3 * k + 3].iter().map(|x| x * x).sum();
            let w2: f64 = s.omega[3 * k..3 * k + 3].iter().map(|x| x * x).sum();
            0.5 * s.mass[k] * v2 + 0.5 * 0.4 * s.mass[k] * s.radius[k].powi(2) * w2
        })
        .sum()
}

#[test]
fn thermo_kinetic_energy_matches_the_dumps() {
    let out = temp_dir("thermo");
    let (_runner, snaps) = run_with_snapshots(&out);
    let csv = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..4],
        ["step", "time", "particles", "kinetic_energy"]
    );
    assert_eq!(header.last(), Some(&"wall_time"));
    let mut checked = 0;
    for line in lines {
        let cols: Vec<&str> = line.split(',').collect();
        let step: u64 = cols[0].parse().unwrap();
        let Some(snap) = snaps.get(&step) else {
            continue;
        };
        // The dump Grist wrote, read back.
        let file = out.join(format!("beads/beads_{step}.vtu"));
        let vtk = vtkio::Vtk::import(&file).unwrap();
        let vtkio::model::DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
            panic!("not an unstructured grid")
        };
        let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
            panic!("not inline")
        };
        let array = |name: &str| -> Vec<f64> {
            piece
                .data
                .point
                .iter()
                .find_map(|a| match a {
                    vtkio::model::Attribute::DataArray(d) if d.name == name => {
                        d.data.cast_into::<f64>()
                    }
                    _ => None,
                })
                .unwrap_or_else(|| panic!("no array `{name}`"))
        };
        let from_file = ParticleSnapshot {
            mass: array("mass"),
            radius: array("radius"),
            velocity: array("v"),
            omega: array("omega"),
            id: vec![0; piece.num_points()],
            ..Default::default()
        };
        assert_eq!(from_file.mass, snap.mass);
        assert_eq!(cols[2].parse::<usize>().unwrap(), from_file.len());
        let ke: f64 = cols[3].parse().unwrap();
        let from_dump = dump_energy(&from_file);
        let rel = (ke - from_dump).abs() / from_dump.abs().max(1e-300);
        assert!(
            rel < 1e-12,
            "step {step}: thermo {ke:e} vs dump {from_dump:e}"
        );
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} rows matched a dump");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn cli_and_library_give_the_same_state() {
    let out = temp_dir("cli");
    let status = Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(["run", SCENARIO, "--threads", "2", "--quiet", "--out"])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .unwrap();
    assert!(status.success());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    let lib_out = temp_dir("lib");
    let loaded = grist::scenario::load(&scenario(), Some(&lib_out)).unwrap();
    let mut runner = Runner::new(loaded, 1).unwrap();
    let report = runner.run(&mut Silent).unwrap();
    assert_eq!(summary["state_hash"], report.summary.state_hash.as_str());
    assert_eq!(summary["steps"], report.summary.steps);
    assert_eq!(
        summary["state_hash"].as_str().unwrap(),
        format!("{:016x}", runner.sim.state_hash())
    );
    // The last dumps are identical files.
    let a = std::fs::read(out.join("beads/beads_80.vtu")).unwrap();
    let b = std::fs::read(lib_out.join("beads/beads_80.vtu")).unwrap();
    assert!(a == b, "the final particle dumps differ");
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&lib_out).unwrap();
}

#[test]
fn write_particles_gives_back_the_final_state_to_the_bit_with_the_stage_groups() {
    let out = temp_dir("bed_csv");
    let loaded = grist::scenario::load(&scenario(), Some(&out)).unwrap();
    let groups = loaded.plan.groups.clone();
    let mut runner = Runner::new(loaded, 1).unwrap();
    runner.run(&mut Silent).unwrap();
    let snap = ParticleSnapshot::gather(runner.sim.world_mut());
    let csv = std::fs::read_to_string(out.join("bed_out.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("id,x,y,z,vx,vy,vz,omega_x,omega_y,omega_z,radius,group")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), snap.len());
    let green = groups.iter().position(|g| g == "green").unwrap() as u16 + 1;
    let mut coloured = 0;
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0].parse::<u64>().unwrap(), snap.id[k]);
        let num = |c: usize| row[c].parse::<f64>().unwrap().to_bits();
        for a in 0..3 {
            assert_eq!(num(1 + a), snap.position[3 * k + a].to_bits());
            assert_eq!(num(4 + a), snap.velocity[3 * k + a].to_bits());
            assert_eq!(num(7 + a), snap.omega[3 * k + a].to_bits());
        }
        assert_eq!(num(10), snap.radius[k].to_bits());
        // SetGroup ran after the last step: the snapshot has the group too.
        let name = match snap.group[k] {
            0 => "",
            g => groups[g as usize - 1].as_str(),
        };
        assert_eq!(row[11], name);
        coloured += (snap.group[k] == green) as usize;
    }
    assert!(coloured > 0, "SetGroup coloured no particle");
    let thermo = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    let header = thermo.lines().next().unwrap();
    for col in ["mix.lacey", "fall.exits", "fall.mean_residence_time"] {
        assert!(header.contains(col), "{col} not in {header}");
    }
    let residence = std::fs::read_to_string(out.join("residence.csv")).unwrap();
    assert!(residence.starts_with("id,t_in,t_out,residence_time\n"));
    std::fs::remove_dir_all(&out).unwrap();
}
