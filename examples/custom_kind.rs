//! Adds a system kind of your own, `LinearDrag`, and runs it from a RON scenario file.
//!
//! The kind is the drag force of `custom_force.rs` with a keyword struct: registered with
//! `Kinds::with`, it is read, checked and located in `systems: [...]` like a bundled kind.
//! Without arguments the example runs `examples/custom_kind/drag_fall.ron` and checks the
//! terminal velocity `m·g/c`; with arguments it is the `grist` command with the new kind:
//! `cargo run --example custom_kind -- check examples/custom_kind/drag_fall.ron`.

use std::sync::Arc;

use bevy_ecs::prelude::{Query, Res, Resource};
use grist::prelude::*;
use grist::scenario::{Kinds, Runner, Silent, SystemKind, compile::Context};

// ANCHOR: kind
/// `LinearDrag(id, c)`: the force `f = -c·v` on every particle (`PostForce`).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearDragDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// Drag coefficient, kg/s (≥ 0).
    pub c: f64,
}

impl SystemKind for LinearDragDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }

    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        if !(self.c.is_finite() && self.c >= 0.0) {
            cx.problem(
                format!("{at}.c"),
                format!("must be >= 0 kg/s, got {}", self.c),
            );
            return None;
        }
        Some(Arc::new(LinearDragPlugin(LinearDrag { c: self.c })))
    }
}

/// The bundled kinds and `LinearDrag`.
pub fn kinds() -> Kinds {
    Kinds::bundled()
        .with::<LinearDragDef>("LinearDrag")
        .expect("`LinearDrag` is a new name")
}
// ANCHOR_END: kind

/// Linear drag: `f = -c·v`, with `c` in kg/s.
#[derive(Resource, Clone, Copy)]
struct LinearDrag {
    c: f64,
}

/// Adds [`LinearDrag`] to the post-force phase.
struct LinearDragPlugin(LinearDrag);

impl SimPlugin for LinearDragPlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        sim.world_mut().insert_resource(self.0);
        sim.add_systems_in(SimStep, StepSystems::PostForce, apply_drag);
        Ok(())
    }
}

fn apply_drag(mut particles: Query<(&Velocity, &mut Force)>, drag: Res<LinearDrag>) {
    for (v, mut f) in &mut particles {
        f.0 -= drag.c * v.0;
    }
}

/// The bundled scenario of this example.
pub fn scenario() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_kind/drag_fall.ron")
}

/// Runs `drag_fall.ron` into `out` and returns the bead's final and terminal velocities, m/s.
pub fn fall(out: &std::path::Path) -> anyhow::Result<(f64, f64)> {
    // ANCHOR: load
    let loaded = grist::scenario::load_with(&scenario(), Some(out), &kinds())?;
    let mut runner = Runner::new(loaded, 1)?;
    runner.run(&mut Silent)?;
    // ANCHOR_END: load
    let world = runner.sim.world_mut();
    let mut q = world.query::<(&Velocity, &Mass)>();
    let (v, m) = q
        .iter(world)
        .next()
        .map(|(v, m)| (v.0.z, m.0))
        .unwrap_or_default();
    // c = 1e-4 kg/s and g = 9.81 m/s² in the scenario.
    Ok((v, -m * 9.81 / 1e-4))
}

// ANCHOR: main
/// With arguments, the `grist` command with `LinearDrag` added; without, the check.
pub fn main() -> std::process::ExitCode {
    if std::env::args().len() > 1 {
        return grist::cli::main(&kinds());
    }
    // ANCHOR_END: main
    match check() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Runs the scenario and checks the terminal velocity (also called by `tests/examples.rs`).
pub fn check() -> anyhow::Result<()> {
    let out = std::env::temp_dir().join(format!("grist_custom_kind_{}", std::process::id()));
    let (v, terminal) = fall(&out)?;
    let _ = std::fs::remove_dir_all(&out);
    println!("velocity {v:.6} m/s, terminal m·g/c = {terminal:.6} m/s");
    anyhow::ensure!(
        (v - terminal).abs() < 1e-3 * terminal.abs(),
        "not at terminal velocity"
    );
    Ok(())
}
