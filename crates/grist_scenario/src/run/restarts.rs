//! The restart side of a [`Runner`]: resuming from a restart file, writing restart files
//! (by stage, periodically, on a signal), and the replay that saves the last good step.

use std::path::Path;

use grist_core::SimError;
use grist_io::OutputFiles;

use super::{LAST_GOOD_RESTART, RunError, Runner, Silent};
use crate::{ScenarioError, restart};

impl Runner {
    /// The run saved in the restart file `file`, rebuilt from its scenario on `threads`
    /// threads and set to the saved state; it writes into `out` (default: the folder the
    /// original run wrote into), where it first rewrites the CSVs as they were.
    pub fn resume(file: &Path, out: Option<&Path>, threads: usize) -> Result<Self, RunError> {
        Self::resume_with(file, out, threads, &crate::Kinds::bundled())
    }

    /// As [`Runner::resume`], the saved scenario read with the system kinds `kinds`.
    pub fn resume_with(
        file: &Path,
        out: Option<&Path>,
        threads: usize,
        kinds: &crate::Kinds,
    ) -> Result<Self, RunError> {
        Self::resume_on(file, out, threads, kinds, None)
    }

    /// As [`Runner::resume_with`], decomposed over the processes of `ranks` when given: a
    /// restart file written by any number of processes resumes on any other number.
    pub fn resume_on(
        file: &Path,
        out: Option<&Path>,
        threads: usize,
        kinds: &crate::Kinds,
        ranks: Option<grist_core::ranks::Ranks>,
    ) -> Result<Self, RunError> {
        let invalid = |m: String| {
            RunError::Invalid(ScenarioError::located(
                file,
                &crate::locate::Locator::default(),
                vec![crate::compile::Problem {
                    file: Some(file.to_path_buf()),
                    path: None,
                    position: None,
                    message: m,
                }],
            ))
        };
        let saved = restart::read(file).map_err(|e| invalid(e.to_string()))?;
        let out = out.map_or_else(|| saved.out_dir.clone(), Path::to_path_buf);
        let loaded = crate::load_str_with(
            &saved.scenario_file,
            &saved.scenario_text,
            Some(&out),
            kinds,
        )?;
        let mut builder = loaded.builder(threads).resuming();
        if let Some(r) = ranks {
            builder = builder.ranks(r);
        }
        let sim = builder.build().map_err(|e| loaded.locate(e))?;
        let mut runner = Self {
            loaded,
            sim,
            start: Some((saved.stage, saved.done)),
            interrupt: None,
            threads,
            last_restart: Some(file.to_path_buf()),
            stop_at: None,
        };
        if saved.stage > runner.loaded.plan.stages.len() {
            return Err(invalid(format!(
                "restart file `{}` continues at stage {} of a scenario with {}",
                file.display(),
                saved.stage,
                runner.loaded.plan.stages.len()
            )));
        }
        let restored = restart::check(runner.sim.world_mut(), &saved.world).map_err(|m| {
            invalid(format!(
                "restart file `{}` does not fit its scenario: {m}",
                file.display()
            ))
        })?;
        std::fs::create_dir_all(&out).map_err(|e| grist_io::atomic::output_error(&out, e))?;
        let world = runner.sim.world_mut();
        world.resource_mut::<OutputFiles>().root = out;
        let applied = restart::apply(world, &saved.world, restored);
        // The processes of a decomposed run go on only if every one restored its state.
        if let Some(ranks) = world.get_resource::<grist_core::ranks::Ranks>()
            && ranks.any(applied.is_err())
            && applied.is_ok()
        {
            let m = "another process could not restore the restart file";
            return Err(SimError::config("restart", m).into());
        }
        applied?;
        Ok(runner)
    }

    /// Stops the run after the step during which `flag` becomes true, writing a restart file
    /// first (the `Restart` system's, or `interrupted.restart` in the output folder).
    pub fn interrupt_on(&mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) {
        self.interrupt = Some(flag);
    }

    /// After a step: the interrupted run's restart file and error, if the flag is set.
    pub(super) fn check_interrupt(&mut self, stage: usize, done: u64) -> Result<(), SimError> {
        let Some(flag) = &self.interrupt else {
            return Ok(());
        };
        let raised = flag.load(std::sync::atomic::Ordering::SeqCst);
        // The processes of a decomposed run stop together when any of them got the signal.
        let raised = match self.ranks() {
            Some(r) => r.any(raised),
            None => raised,
        };
        if !raised {
            return Ok(());
        }
        let world = self.sim.world();
        let path = world
            .get_resource::<restart::PeriodicRestart>()
            .map_or_else(
                || self.loaded.plan.out_dir.join("interrupted.restart"),
                |p| p.path.clone(),
            );
        let step = world.resource::<grist_core::SimClock>().step;
        self.write_restart(&path, stage, done)?;
        Err(SimError::Interrupted {
            step,
            restart: path.display().to_string(),
        })
    }

    /// Writes a restart file at `path` that continues at stage `stage` with `done` of its
    /// steps done.
    pub(super) fn write_restart(
        &mut self,
        path: &Path,
        stage: usize,
        done: u64,
    ) -> Result<(), SimError> {
        let world = self.sim.world_mut();
        let saved = restart::Restart {
            scenario_file: self.loaded.file.clone(),
            scenario_text: self.loaded.text.clone(),
            out_dir: self.loaded.plan.out_dir.clone(),
            stage,
            done,
            world: restart::capture(world)?,
        };
        // A decomposed run's restart file is written once, by rank 0 (every process took
        // part in gathering it).
        let root = grist_core::ranks::writes_once(world);
        let written = match root {
            true => restart::to_bytes(&saved).and_then(|b| grist_io::write_atomic(path, &b)),
            false => Ok(()),
        };
        self.agreed(written)?;
        let world = self.sim.world_mut();
        world.resource_mut::<OutputFiles>().record(path);
        self.last_restart = Some(path.to_path_buf());
        Ok(())
    }

    /// After the step that left the run at stage `stage` with `done` of its steps done:
    /// writes the periodic restart, ends a replay at its step, stops on a signal. `Ok(true)`
    /// ends the run.
    pub(super) fn after_step(&mut self, stage: usize, done: u64) -> Result<bool, SimError> {
        self.periodic_restart(stage, done)?;
        if self.replay_done(stage, done)? {
            return Ok(true);
        }
        self.check_interrupt(stage, done)?;
        Ok(false)
    }

    /// A replay that has reached its step writes its restart file; `Ok(true)` ends it.
    pub(super) fn replay_done(&mut self, stage: usize, done: u64) -> Result<bool, SimError> {
        let Some((step, path)) = self.stop_at.clone() else {
            return Ok(false);
        };
        if self.sim.clock().step != step {
            return Ok(false);
        }
        self.write_restart(&path, stage, done)?;
        Ok(true)
    }

    /// The step at which a non-finite value stopped the run, if one did: of this process's
    /// error, or in a decomposed run of any process's (a collective: every process of a
    /// decomposed run stops at the same step, with the error agreed).
    pub(super) fn non_finite_step(&self, cause: &SimError) -> Option<u64> {
        let mine = match cause {
            SimError::NonFinite { step, .. } => Some(*step),
            _ => None,
        };
        let Some(ranks) = self.ranks() else {
            return mine;
        };
        // 0 for none, the step + 1 for a non-finite value.
        let all = ranks.gather_words(&[mine.map_or(0, |s| s + 1)]);
        all.iter().map(|w| w[0]).find(|&w| w > 0).map(|w| w - 1)
    }

    /// After `cause`, a non-finite value at step `n` (`non_finite`, on this process or, in a
    /// decomposed run, on another): rebuilds the run from its newest restart file, or from
    /// the start, replays it to step `n − 1` in a scratch folder and writes
    /// [`LAST_GOOD_RESTART`] of that step into the output folder. A run is deterministic, so
    /// the replay reproduces the good steps to the bit; it costs the steps since the newest
    /// restart file (a `Restart` system bounds it). A decomposed run replays on the same
    /// processes. If the replay fails, the run's error is returned with the reason as a
    /// warning.
    pub(super) fn save_last_good(&mut self, cause: SimError, non_finite: Option<u64>) -> SimError {
        let Some(step) = non_finite else {
            return cause;
        };
        let out = self.loaded.plan.out_dir.clone();
        let path = out.join(LAST_GOOD_RESTART);
        match self.replay_to(step - 1, &path) {
            Ok(()) => {
                self.sim
                    .world_mut()
                    .resource_mut::<OutputFiles>()
                    .record(&path);
                SimError::Saved {
                    cause: Box::new(cause),
                    step: step - 1,
                    restart: path.display().to_string(),
                }
            }
            Err(e) => {
                self.sim
                    .world_mut()
                    .resource_mut::<grist_core::SimStatus>()
                    .warnings
                    .push(format!("the last good step was not saved: {e}"));
                cause
            }
        }
    }

    /// Replays this run to `step` in a scratch folder and writes the restart file `path`
    /// (on the same processes, in a decomposed run).
    pub(super) fn replay_to(&mut self, step: u64, path: &Path) -> Result<(), RunError> {
        let out = self.loaded.plan.out_dir.clone();
        let scratch = out.join(".replay");
        let ranks = self.ranks().cloned();
        // One process clears the scratch folder, before any writes into it.
        let root = ranks.as_ref().is_none_or(|r| r.is_root());
        if root {
            let _ = std::fs::remove_dir_all(&scratch);
        }
        let together = || ranks.as_ref().map(|r| r.any(false));
        together();
        let result = self.replay_in(&scratch, step, path);
        together();
        if root {
            let _ = std::fs::remove_dir_all(&scratch);
        }
        result
    }

    /// The replay of [`Runner::replay_to`], writing its outputs into `scratch`.
    fn replay_in(&mut self, scratch: &Path, step: u64, path: &Path) -> Result<(), RunError> {
        let out = self.loaded.plan.out_dir.clone();
        let ranks = self.ranks().cloned();
        let mut replay = match &self.last_restart {
            Some(file) => {
                Self::resume_on(file, Some(scratch), self.threads, &self.loaded.kinds, ranks)?
            }
            None => {
                let loaded = crate::load_str_with(
                    &self.loaded.file,
                    &self.loaded.text,
                    Some(scratch),
                    &self.loaded.kinds,
                )?;
                let mut replay = match ranks {
                    Some(r) => Self::with_ranks(loaded, self.threads, r)?,
                    None => Self::new(loaded, self.threads)?,
                };
                std::fs::create_dir_all(scratch)
                    .map_err(|e| grist_io::atomic::output_error(scratch, e))?;
                replay.sim.world_mut().resource_mut::<OutputFiles>().root = scratch.to_path_buf();
                replay
            }
        };
        // The restart file continues in this run's folder, not the scratch one.
        replay.loaded.plan.out_dir = out;
        replay.stop_at = Some((step, path.to_path_buf()));
        replay.stages(&mut Silent)?;
        // The last good step has its row in this run's table.
        grist_io::thermo::append_row_of(replay.sim.world_mut(), self.sim.world_mut());
        if replay.sim.clock().step != step {
            return Err(SimError::config(
                "restart",
                format!(
                    "the replay ended at step {} before step {step}",
                    replay.sim.clock().step
                ),
            )
            .into());
        }
        Ok(())
    }

    /// Writes the periodic restart file (a `Restart` system) when its interval divides the
    /// step just taken; `stage` and `done` say where a resumed run continues.
    pub(super) fn periodic_restart(&mut self, stage: usize, done: u64) -> Result<(), SimError> {
        let world = self.sim.world();
        let Some(p) = world.get_resource::<restart::PeriodicRestart>() else {
            return Ok(());
        };
        if !world
            .resource::<grist_core::SimClock>()
            .step
            .is_multiple_of(p.every)
        {
            return Ok(());
        }
        let path = p.path.clone();
        self.write_restart(&path, stage, done)
    }
}
