//! The decomposed code path on one process (`--procs 1x1x1`, the [`Alone`] transport), which
//! needs no MPI: the same state hash and thermo as the ordinary run, and the systems and
//! stages that do not run across processes refused by their path. The runs on 2 to 4 MPI
//! processes are `tests/mpi/run.sh` (under mpirun, in CI).

use std::{path::Path, sync::Arc};

use bevy_ecs::prelude::{ResMut, Resource};
use grist::core::ranks::{Alone, Ranks};
use grist::prelude::*;
use grist::scenario::{RunError, RunReport, Runner, Silent, SystemKind, compile::Context};

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("grist_decomposed_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn alone() -> Ranks {
    Ranks::new(Arc::new(Alone), Some([1, 1, 1]))
}

/// The settle bed of `tests/mpi/settle.ron`, cut to 300 steps.
fn settle_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mpi/settle.ron");
    std::fs::read_to_string(path)
        .unwrap()
        .replace("Run(steps: 600)", "Run(steps: 300)")
}

fn load(text: &str, out: &Path) -> grist::scenario::Loaded {
    let kinds = grist::scenario::Kinds::bundled();
    grist::scenario::load_str_with(Path::new("settle.ron"), text, Some(out), &kinds).unwrap()
}

/// `text` run the ordinary way on one thread (into `<tag>_one`) and on the decomposed path
/// of one process on `threads` threads (into `<tag>_alone`): the two reports.
fn both_ways(text: &str, tag: &str, threads: usize) -> (RunReport, RunReport) {
    let (a, b) = (
        temp_dir(&format!("{tag}_one")),
        temp_dir(&format!("{tag}_alone")),
    );
    let one = Runner::new(load(text, &a), 1)
        .unwrap()
        .run(&mut Silent)
        .unwrap();
    let mut runner = Runner::with_ranks(load(text, &b), threads, alone()).unwrap();
    (one, runner.run(&mut Silent).unwrap())
}

/// Removes the output folders of `reports`.
fn clean(reports: &[&RunReport]) {
    for r in reports {
        let _ = std::fs::remove_dir_all(&r.out_dir);
    }
}

/// The kinetic energy column of a thermo.csv.
fn energies(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    text.lines()
        .map(|l| l.split(',').nth(3).unwrap().to_owned())
        .collect()
}

#[test]
fn the_decomposed_path_on_one_process_gives_the_ordinary_runs_bits() {
    let text = settle_text().replace(
        "Run(steps: 300)",
        "Run(steps: 300), WriteParticles(path: \"bed.csv\")",
    );
    let (one, alone) = both_ways(&text, "settle", 2);
    let (a, b) = (&one.out_dir, &alone.out_dir);
    assert!(one.summary.particles > 10_000);
    assert_eq!(alone.summary.state_hash, one.summary.state_hash);
    assert_eq!(energies(b), energies(a));
    let bed = |d: &Path| std::fs::read(d.join("bed.csv")).unwrap();
    assert_eq!(bed(b), bed(a));
    clean(&[&one, &alone]);
}

/// The message of a refused decomposed build of `text` with `kinds`.
fn refusal(text: &str, kinds: &grist::scenario::Kinds) -> String {
    let out = temp_dir("refused");
    let loaded =
        grist::scenario::load_str_with(Path::new("settle.ron"), text, Some(&out), kinds).unwrap();
    match Runner::with_ranks(loaded, 1, alone()) {
        Err(e @ RunError::Invalid(_)) => {
            assert_eq!(e.exit_code(), 2);
            assert!(!out.exists(), "a refused run wrote {}", out.display());
            e.to_string()
        }
        Err(e) => panic!("expected a refusal, got {e}"),
        Ok(_) => panic!("a decomposed run of what cannot be decomposed was built"),
    }
}

/// A system kind of a user's own (`LocalOnly()`) whose plugin does not say that it runs
/// across processes ([`SimPlugin::across_ranks`]): it counts the steps it saw.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LocalOnlyDef {}

impl SystemKind for LocalOnlyDef {
    fn id(&self) -> Option<&str> {
        None
    }

    fn plugin(&self, _: &str, _: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        Some(Arc::new(LocalOnly))
    }
}

struct LocalOnly;

#[derive(Resource, Default)]
struct StepsSeen(u64);

impl SimPlugin for LocalOnly {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        sim.world_mut().init_resource::<StepsSeen>();
        sim.add_systems_in(SimStep, StepSystems::Measure, |mut n: ResMut<StepsSeen>| {
            n.0 += 1;
        });
        Ok(())
    }
}

#[test]
fn what_does_not_run_across_processes_is_refused_by_its_path() {
    let text = settle_text().replace(
        "Gravity(g: (0.0, 0.0, -9.81)),",
        "Gravity(g: (0.0, 0.0, -9.81)),\n        LocalOnly(),",
    );
    let kinds = grist::scenario::Kinds::bundled()
        .with::<LocalOnlyDef>("LocalOnly")
        .unwrap();
    let e = refusal(&text, &kinds);
    assert!(
        e.contains("`LocalOnly` does not run across processes yet"),
        "{e}"
    );
    assert!(e.contains("settle.ron:"), "no line:column in {e}");
}

/// Mesh walls on the decomposed path (tests/mpi/silo.ron: a turning STL silo, with its
/// outlet, inventory and DumpMesh): the ordinary run's bits, scalars (the load on the mesh
/// among them) and mesh dumps.
#[test]
fn mesh_walls_on_the_decomposed_path_give_the_ordinary_runs_bits() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mpi/silo.ron");
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("Run(steps: 3000)", "Run(steps: 400)")
        .replace("../../assets", assets.to_str().unwrap());
    let (one, alone) = both_ways(&text, "silo", 2);
    let scalars = &one.summary.global_scalars;
    assert!(scalars["silo.fz"].is_some_and(|f| f < 0.0), "{scalars:?}");
    assert_eq!(&alone.summary.global_scalars, scalars);
    assert_eq!(alone.summary.state_hash, one.summary.state_hash);
    let dump = |d: &Path| std::fs::read(d.join("mesh/mesh_250.vtp")).unwrap();
    assert_eq!(dump(&alone.out_dir), dump(&one.out_dir));
    clean(&[&one, &alone]);
}

/// A `Pour` on the decomposed path (tests/mpi/pour.ron: into a region that reaches into the
/// packed bed, next to an outlet and an inventory) places the particles of the ordinary run,
/// with their ids, and removes and counts the same ones: the same bits and scalars.
#[test]
fn a_pour_on_the_decomposed_path_places_the_ordinary_runs_particles() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mpi/pour.ron");
    let text = std::fs::read_to_string(path).unwrap().replace(
        "Run(steps: 600)",
        "Run(steps: 200), WriteParticles(path: \"bed.csv\")",
    );
    let (one, alone) = both_ways(&text, "pour", 1);
    let scalars = &one.summary.global_scalars;
    assert_eq!(scalars["insert[1].inserted"], Some(200.0));
    assert!(
        scalars["top.count"].is_some_and(|n| n > 10.0),
        "{scalars:?}"
    );
    assert!(
        scalars["upper.count"].is_some_and(|n| n > 50.0),
        "{scalars:?}"
    );
    assert_eq!(&alone.summary.global_scalars, scalars);
    assert_eq!(alone.summary.state_hash, one.summary.state_hash);
    let bed = |d: &Path| std::fs::read(d.join("bed.csv")).unwrap();
    assert_eq!(bed(&alone.out_dir), bed(&one.out_dir));
    clean(&[&one, &alone]);
}

/// The correlated walk next to contacts on the decomposed path (the extrapolation at a DEM
/// time step): the ordinary run's bits. On 2 to 4 processes, where beads move between them
/// with their fluctuations, `tests/mpi/run.sh` checks the same.
#[test]
fn a_correlated_walk_next_to_contacts_runs_on_the_decomposed_path() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mpi/drum_extrapolate.ron");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("dt: 7e-3,", "dt: 1e-5,")
        .replace("Run(time: 1.4), // 200 steps", "Run(steps: 100),")
        .replace(
            "        AddForceSteadyState(",
            "        Contacts(model: HertzMindlin, skin: 4e-4),\n        AddForceSteadyState(",
        );
    let kinds = grist::scenario::Kinds::bundled();
    let load =
        |out: &Path| grist::scenario::load_str_with(&path, &text, Some(out), &kinds).unwrap();
    let (a, b) = (temp_dir("walk_one"), temp_dir("walk_alone"));
    let one = Runner::new(load(&a), 1).unwrap().run(&mut Silent).unwrap();
    let mut runner = Runner::with_ranks(load(&b), 1, alone()).unwrap();
    let alone = runner.run(&mut Silent).unwrap();
    assert_eq!(one.summary.steps, 100);
    assert_eq!(alone.summary.state_hash, one.summary.state_hash);
    assert_eq!(alone.summary.global_scalars, one.summary.global_scalars);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A non-finite value in a decomposed run leaves `last_good.restart` of the step before,
/// replayed on the same processes (from the start, and from a periodic restart file), and
/// the file resumes, decomposed or not, to the run that never failed.
#[test]
fn a_non_finite_value_in_a_decomposed_run_leaves_the_last_good_step() {
    let periodic = settle_text().replace(
        "Gravity(g: (0.0, 0.0, -9.81)),",
        "Gravity(g: (0.0, 0.0, -9.81)),\n        Restart(every: 100, path: \"periodic.restart\"),",
    );
    let whole = temp_dir("nan_whole");
    let want = Runner::new(load(&periodic, &whole), 1)
        .unwrap()
        .run(&mut Silent)
        .unwrap()
        .summary
        .state_hash;
    for at in [60u64, 170] {
        let out = temp_dir(&format!("nan{at}"));
        let mut runner = Runner::with_ranks(load(&periodic, &out), 1, alone()).unwrap();
        runner.sim.add_systems_in(
            grist::core::SimStep,
            grist::core::StepSystems::PostForce,
            move |clock: bevy_ecs::system::Res<grist::core::SimClock>,
                  mut q: bevy_ecs::system::Query<(
                &grist::core::ParticleId,
                &mut grist::core::Velocity,
            )>| {
                if clock.step == at {
                    for (id, mut v) in &mut q {
                        if id.0 == 5 {
                            v.0.y = f64::NAN;
                        }
                    }
                }
            },
        );
        let e = runner.run(&mut Silent).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains(&format!("non-finite at step {at}"))
                && message.contains(&format!("last good step {} is saved in", at - 1)),
            "{message}"
        );
        let file = out.join(grist::scenario::LAST_GOOD_RESTART);
        assert!(!out.join(".replay").exists(), "scratch folder left behind");
        let kinds = grist::scenario::Kinds::bundled();
        for ranks in [None, Some(alone())] {
            let resumed = out.join("resumed");
            let mut again = Runner::resume_on(&file, Some(&resumed), 1, &kinds, ranks).unwrap();
            let got = again.run(&mut Silent).unwrap().summary.state_hash;
            assert_eq!(got, want, "fault at {at}");
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    let _ = std::fs::remove_dir_all(&whole);
}
