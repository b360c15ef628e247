//! `GristPlugin` in a headless App: N ticks of `FixedUpdate` give the state of
//! `Simulation::run` for the same scenario to the bit; without the driver the tool steps and
//! scrubs; bad input is an error, never a panic.

use std::path::{Path, PathBuf};

use bevy_app::App;
use bevy_time::{TimePlugin, TimeUpdateStrategy};
use grist_bevy::{GristDriver, GristPlugin, Snapshot};
use grist_scenario::restart;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/scenarios")
        .join(name)
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grist_bevy_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A headless App whose every update runs `FixedUpdate` exactly once.
fn app(plugin: GristPlugin) -> App {
    let mut app = App::new();
    app.add_plugins(TimePlugin);
    app.insert_resource(TimeUpdateStrategy::FixedTimesteps(1));
    app.add_plugins(plugin);
    app
}

fn clock(app: &App) -> u64 {
    app.world().resource::<grist_core::SimClock>().step
}

#[test]
fn ticks_of_the_app_are_simulation_run_to_the_bit() {
    let file = scenario("good/restart_small.ron");
    let (a, b) = (temp("app"), temp("sim"));
    let mut app = app(GristPlugin::scenario(&file)
        .unwrap()
        .out_dir(&a)
        .threads(2)
        .steps_per_tick(7));
    for _ in 0..20 {
        app.update();
    }
    let steps = clock(&app);
    assert!(steps >= 7 * 19 && steps.is_multiple_of(7), "{steps} steps");
    assert!(grist_bevy::error(app.world()).is_none());

    let loaded = grist_scenario::load(&file, Some(&b)).unwrap();
    let mut sim = loaded.build(1).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    sim.world_mut().resource_mut::<grist_io::OutputFiles>().root = b.clone();
    sim.run(steps).unwrap();

    let world = app.world_mut();
    assert_eq!(grist_core::state_hash(world), sim.state_hash());
    // Every component of every particle, and the contact histories.
    let (x, y) = (
        restart::capture(world).unwrap(),
        restart::capture(sim.world_mut()).unwrap(),
    );
    assert_eq!(x.particles, y.particles);
    // Every plugin's section as serialised (the entity handles of the two worlds differ),
    // but the list of files written (the App's go to its own folder, checked below) and
    // `thermo.csv` (its wall-time column).
    let text = |w: &restart::WorldState| -> Vec<(String, String)> {
        w.sections
            .iter()
            .map(|s| (s.key.clone(), s.data.clone()))
            .collect()
    };
    let (x, y) = (text(&x), text(&y));
    for (a, b) in x
        .iter()
        .zip(&y)
        .filter(|(a, _)| !["outputs", "thermo"].contains(&&*a.0))
    {
        assert!(a == b, "saved state of `{}` differs", a.0);
    }
    // The scenario's dumps went to the App's output folder, from step 0 on, as `grist run`
    // writes them.
    let pvd = std::fs::read_to_string(a.join("particles.pvd")).unwrap();
    assert!(pvd.contains("file=\"particles/particles_0.vtu\""), "{pvd}");
    println!("{steps} steps in 20 ticks: identical to Simulation::run");
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn a_tool_without_the_driver_steps_pauses_and_scrubs() {
    let file = scenario("good/restart_small.ron");
    let dir = temp("tool");
    let mut app = app(GristPlugin::scenario(&file)
        .unwrap()
        .out_dir(&dir)
        .without_driver());
    app.update();
    assert_eq!(clock(&app), 0, "no driver, no step");
    assert!(app.world().get_resource::<GristDriver>().is_none());
    // ANCHOR: scrub
    let world = app.world_mut();
    for _ in 0..40 {
        grist_bevy::step(world).unwrap();
    }
    let at_40 = Snapshot::take(world).unwrap();
    for _ in 0..60 {
        grist_bevy::step(world).unwrap();
    }
    let hash_100 = grist_core::state_hash(world);
    // Back to step 40 and forward again: the same step 100, to the bit.
    at_40.restore(world).unwrap();
    assert_eq!(world.resource::<grist_core::SimClock>().step, 40);
    for _ in 0..60 {
        grist_bevy::step(world).unwrap();
    }
    assert_eq!(grist_core::state_hash(world), hash_100);
    // ANCHOR_END: scrub
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_driver_pauses_and_takes_its_steps_per_tick() {
    let dir = temp("pause");
    let mut app = app(GristPlugin::scenario(scenario("good/restart_small.ron"))
        .unwrap()
        .out_dir(&dir)
        .steps_per_tick(3));
    app.update();
    app.update();
    let before = clock(&app);
    app.world_mut().resource_mut::<GristDriver>().paused = true;
    app.update();
    assert_eq!(clock(&app), before);
    app.world_mut().resource_mut::<GristDriver>().paused = false;
    app.update();
    assert_eq!(clock(&app), before + 3);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_input_is_an_error_never_a_panic() {
    // A scenario error carries the file, line and column.
    let bad = scenario("bad/cell_size_zero.ron");
    let e = GristPlugin::scenario(&bad).err().expect("refused");
    let message = e.to_string();
    assert!(message.contains("cell_size_zero.ron:"), "{message}");
    // A simulation that does not build: the App keeps running, the driver takes no step and
    // the error is there to read.
    let mut app = app(GristPlugin::new(|| {
        grist_core::Simulation::builder().dt(-1.0)
    }));
    app.update();
    assert_eq!(clock_or_zero(&app), 0);
    let e = grist_bevy::error(app.world()).expect("error kept");
    assert!(e.to_string().contains("dt"), "{e}");
}

fn clock_or_zero(app: &App) -> u64 {
    app.world()
        .get_resource::<grist_core::SimClock>()
        .map_or(0, |c| c.step)
}
