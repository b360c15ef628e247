//! A non-finite value on one process of a decomposed run stops every process and leaves `last_good.restart`.
//!
//! For `tests/mpi/run.sh` (needs the `mpi` feature; run it under `mpirun`): runs SCENARIO
//! into OUT with particle 5's velocity made NaN at step AT by the process that owns it, and
//! exits 1 if every process stopped at step AT with the same error and `last_good.restart` of
//! step AT − 1 was written, replayed on the same processes (3 otherwise). Rank 0 prints the
//! error.
//!
//! ```sh
//! cargo build --release --features mpi --example nan_on_one_process
//! mpirun -np 2 target/release/examples/nan_on_one_process tests/mpi/settle.ron out 350
//! grist resume out/last_good.restart   # continues as the run that never failed
//! ```

use std::{path::PathBuf, process::ExitCode};

use bevy_ecs::prelude::*;
use grist::core::{ParticleId, SimClock, SimError, SimStep, StepSystems, Velocity};
use grist::scenario::{RunError, Runner, Silent};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let [_, scenario, out, at] = &args[..] else {
        eprintln!("usage: nan_on_one_process SCENARIO OUT AT");
        return ExitCode::from(2);
    };
    let Ok(at) = at.parse::<u64>() else {
        eprintln!("AT must be a step number, not `{at}`");
        return ExitCode::from(2);
    };
    let session = match grist::processes::session(None) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let root = session.ranks.as_ref().is_none_or(|r| r.is_root());
    let result = run(scenario.into(), out.into(), at, session.ranks.clone());
    let code = match &result {
        Err(RunError::Failed(SimError::Saved { step, .. })) if Some(*step) == at.checked_sub(1) => {
            1
        }
        _ => 3,
    };
    if root {
        match result {
            Ok(_) => eprintln!("the run met no non-finite value"),
            Err(e) => eprintln!("{e}"),
        }
    }
    if let Some(ranks) = &session.ranks {
        // Every process has its result before any exits.
        ranks.any(false);
    }
    ExitCode::from(code)
}

/// The run of `scenario` into `out` with the fault at step `at`.
fn run(
    scenario: PathBuf,
    out: PathBuf,
    at: u64,
    ranks: Option<grist::core::ranks::Ranks>,
) -> Result<grist::scenario::RunReport, RunError> {
    let loaded = grist::scenario::load(&scenario, Some(&out))?;
    let mut runner = match ranks {
        Some(r) => Runner::with_ranks(loaded, 1, r)?,
        None => Runner::new(loaded, 1)?,
    };
    let fault = move |clock: Res<SimClock>, mut particles: Query<(&ParticleId, &mut Velocity)>| {
        if clock.step == at {
            for (id, mut v) in &mut particles {
                if id.0 == 5 {
                    v.0.y = f64::NAN;
                }
            }
        }
    };
    runner
        .sim
        .add_systems_in(SimStep, StepSystems::PostForce, fault);
    runner.run(&mut Silent)
}
