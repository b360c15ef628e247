//! Adds a system kind of your own, `LinearDrag`, with saved state, and runs it from RON.
//!
//! The kind is the drag force of `custom_force.rs` with a keyword struct: registered with
//! `Kinds::with`, it is read, checked and located in `systems: [...]` like a bundled kind. Its
//! plugin keeps the energy the drag has dissipated, publishes it as `<id>.dissipated` and
//! saves it in restart files, so that a resumed run continues the sum.
//! Without arguments the example runs `examples/custom_kind/drag_fall.ron` and checks the
//! terminal velocity `m·g/c`; with arguments it is the `grist` command with the new kind:
//! `cargo run --example custom_kind -- check examples/custom_kind/drag_fall.ron`.

use std::sync::Arc;

use bevy_ecs::prelude::{Query, Res, ResMut, Resource, World};
use grist::core::{SaveState, saved::Unfit};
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
        Some(Arc::new(LinearDragPlugin {
            id: self.id.clone().unwrap_or_else(|| "drag".into()),
            drag: LinearDrag { c: self.c },
        }))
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

// ANCHOR: state
/// The energy the drag has dissipated so far, J, and its scalar.
#[derive(Resource, Clone, Copy)]
struct Dissipated {
    joules: f64,
    scalar: usize,
}

/// How [`Dissipated`] is saved in a restart file: its value, as layout version 1.
struct DissipatedState;

impl SaveState for DissipatedState {
    type Saved = f64;

    fn save(&self, world: &mut World) -> Result<f64, Unfit> {
        Ok(world.resource::<Dissipated>().joules)
    }

    fn check(&self, _: &mut World, joules: &f64) -> Result<(), Unfit> {
        match joules.is_finite() && *joules >= 0.0 {
            true => Ok(()),
            false => Err(format!("dissipated energy {joules} J").into()),
        }
    }

    fn restore(&self, world: &mut World, joules: f64) -> Result<(), SimError> {
        world.resource_mut::<Dissipated>().joules = joules;
        Ok(())
    }
}
// ANCHOR_END: state

/// Adds [`LinearDrag`] to the post-force phase; `id` names its scalar and saved state.
struct LinearDragPlugin {
    id: String,
    drag: LinearDrag,
}

// ANCHOR: plugin
impl SimPlugin for LinearDragPlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let world = sim.world_mut();
        let scalar = world
            .resource_mut::<GlobalScalars>()
            .register(format!("{}.dissipated", self.id));
        world.insert_resource(self.drag);
        world.insert_resource(Dissipated {
            joules: 0.0,
            scalar,
        });
        sim.save_state(format!("drag:{}", self.id), 1, DissipatedState)?;
        sim.add_systems_in(SimStep, StepSystems::PostForce, apply_drag);
        Ok(())
    }
}
// ANCHOR_END: plugin

/// The force, and the power it dissipates, `c·|v|²`, summed over the step.
fn apply_drag(
    mut particles: Query<(&Velocity, &mut Force)>,
    drag: Res<LinearDrag>,
    clock: Res<SimClock>,
    mut dissipated: ResMut<Dissipated>,
    mut scalars: ResMut<GlobalScalars>,
) {
    let mut power = 0.0;
    for (v, mut f) in &mut particles {
        f.0 -= drag.c * v.0;
        power += drag.c * v.0.length_squared();
    }
    dissipated.joules += power * clock.dt;
    scalars.set(dissipated.scalar, dissipated.joules);
}

/// The bundled scenario of this example.
pub fn scenario() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_kind/drag_fall.ron")
}

/// The bead's fall: its final and terminal velocities, m/s; the potential energy it lost, the
/// kinetic energy it gained and the energy the drag dissipated, J.
pub struct Fall {
    /// Final vertical velocity, m/s.
    pub v: f64,
    /// `-m·g/c`, m/s.
    pub terminal: f64,
    /// `m·g·(z₀ - z)`, J.
    pub potential: f64,
    /// `m·|v|²/2`, J.
    pub kinetic: f64,
    /// The `drag.dissipated` scalar, J.
    pub dissipated: f64,
}

/// The bead's height, m, mass, kg, and velocity, m/s.
fn bead(sim: &mut Simulation) -> (f64, f64, DVec3) {
    let world = sim.world_mut();
    let mut q = world.query::<(&Position, &Mass, &Velocity)>();
    let first = q.iter(world).next();
    first.map_or((0.0, 0.0, DVec3::ZERO), |(x, m, v)| (x.0.z, m.0, v.0))
}

/// Runs `drag_fall.ron` into `out`.
pub fn fall(out: &std::path::Path) -> anyhow::Result<Fall> {
    // ANCHOR: load
    let loaded = grist::scenario::load_with(&scenario(), Some(out), &kinds())?;
    let mut runner = Runner::new(loaded, 1)?;
    let (z0, _, _) = bead(&mut runner.sim);
    runner.run(&mut Silent)?;
    // ANCHOR_END: load
    let (z, m, v) = bead(&mut runner.sim);
    let scalars = runner.sim.world().resource::<GlobalScalars>();
    // c = 1e-4 kg/s and g = 9.81 m/s² in the scenario.
    Ok(Fall {
        v: v.z,
        terminal: -m * 9.81 / 1e-4,
        potential: m * 9.81 * (z0 - z),
        kinetic: 0.5 * m * v.length_squared(),
        dissipated: scalars.get("drag.dissipated").unwrap_or(f64::NAN),
    })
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
    let f = fall(&out)?;
    let _ = std::fs::remove_dir_all(&out);
    println!(
        "velocity {:.6} m/s, terminal m·g/c = {:.6} m/s",
        f.v, f.terminal
    );
    let balance = (f.potential - f.kinetic - f.dissipated) / f.potential;
    println!(
        "energy: {:.6e} J lost, {:.6e} J kinetic, {:.6e} J dissipated (balance {balance:.1e})",
        f.potential, f.kinetic, f.dissipated
    );
    anyhow::ensure!(
        (f.v - f.terminal).abs() < 1e-3 * f.terminal.abs(),
        "not at terminal velocity"
    );
    anyhow::ensure!(balance.abs() < 1e-3, "energy not conserved");
    Ok(())
}
