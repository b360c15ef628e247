//! Running a scenario's stages, with progress reporting and the run summary.

use std::{path::PathBuf, time::Instant};

use grist_core::{GlobalScalars, SimError, Simulation};
use grist_io::{InitialOutput, OutputFiles, Summary, ThermoTable};

use std::path::Path;

use crate::{Loaded, ScenarioError, stage::Resolved};

mod restarts;

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scenario is invalid; nothing was written (exit code 2).
    #[error("{0}")]
    Invalid(#[from] ScenarioError),
    /// The run failed; what was written before stays valid (exit code 1).
    #[error("error: {0}")]
    Failed(#[from] SimError),
}

impl RunError {
    /// The process exit code SCENARIO.md assigns: 2 for invalid input, 1 for a failed run.
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Invalid(_) => 2,
            RunError::Failed(_) => 1,
        }
    }
}

/// Receives the progress of a run.
pub trait Progress {
    /// The run starts: `total` steps in all stages, `particles` at step 0.
    fn start(&mut self, total: u64, particles: usize);
    /// A step was taken: `done` of `total` steps, simulated time `time` (s), the particle
    /// count, and particle-steps so far.
    fn step(&mut self, done: u64, time: f64, particles: usize, particle_steps: f64);
    /// The run ended (successfully or not).
    fn finish(&mut self);
}

/// A [`Progress`] that reports nothing.
pub struct Silent;

impl Progress for Silent {
    fn start(&mut self, _: u64, _: usize) {}
    fn step(&mut self, _: u64, _: f64, _: usize, _: f64) {}
    fn finish(&mut self) {}
}

/// What a completed run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// The summary written to `summary.json`.
    pub summary: Summary,
    /// The output folder.
    pub out_dir: PathBuf,
}

/// A built scenario and its simulation, ready to run its stages.
pub struct Runner {
    /// The scenario.
    pub loaded: Loaded,
    /// The simulation.
    pub sim: Simulation,
    /// Where the stages start: stage index and steps of it already done (a resumed run).
    start: Option<(usize, u64)>,
    /// Set (by a signal handler) to stop the run after the current step with a restart file.
    interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Threads of the compute pool (a replay uses as many, to reproduce the run's bits).
    threads: usize,
    /// The newest restart file of this run (or the one it resumed from): where a replay to
    /// the last good step starts.
    last_restart: Option<PathBuf>,
    /// A replay: stop after this step, writing a restart file at this path.
    stop_at: Option<(u64, PathBuf)>,
}

/// The restart file a run that met a non-finite value writes, in its output folder.
pub const LAST_GOOD_RESTART: &str = "last_good.restart";

impl Runner {
    /// Builds the simulation of `loaded` on `threads` threads; nothing is written yet.
    pub fn new(loaded: Loaded, threads: usize) -> Result<Self, RunError> {
        let sim = loaded.build(threads)?;
        Self::of(loaded, sim, threads)
    }

    /// Builds the simulation of `loaded` on `threads` threads, decomposed over the processes
    /// of `ranks` (issue 19).
    pub fn with_ranks(
        loaded: Loaded,
        threads: usize,
        ranks: grist_core::ranks::Ranks,
    ) -> Result<Self, RunError> {
        let sim = (loaded.builder(threads).ranks(ranks).build()).map_err(|e| loaded.locate(e))?;
        Self::of(loaded, sim, threads)
    }

    fn of(loaded: Loaded, sim: Simulation, threads: usize) -> Result<Self, RunError> {
        Ok(Self {
            loaded,
            sim,
            start: None,
            interrupt: None,
            threads,
            last_restart: None,
            stop_at: None,
        })
    }

    /// Creates the output folder, writes the step-0 output, runs every stage in order and
    /// writes `summary.json` (also after a failure, with the reason).
    pub fn run(&mut self, progress: &mut dyn Progress) -> Result<RunReport, RunError> {
        let out = self.loaded.plan.out_dir.clone();
        std::fs::create_dir_all(&out).map_err(|e| grist_io::atomic::output_error(&out, e))?;
        let started = Instant::now();
        self.sim.world_mut().resource_mut::<OutputFiles>().root = out.clone();
        if let Some(mut t) = self.sim.world_mut().get_resource_mut::<ThermoTable>() {
            t.started = started;
        }
        let total: u64 = self
            .loaded
            .plan
            .stages
            .iter()
            .map(|s| match s {
                Resolved::Run(n) => *n,
                Resolved::RunUntil { max_steps, .. } => *max_steps,
                Resolved::SaveState { .. }
                | Resolved::WriteParticles(_)
                | Resolved::WriteRestart(_)
                | Resolved::SetGroup { .. } => 0,
            })
            .sum();
        let steps_before = self.sim.clock().step;
        // A decomposed run resumed holds the whole restored bed on every process until its
        // first step makes each process's part.
        let particles = match (self.start, self.ranks()) {
            (Some(_), Some(_)) => {
                grist_core::simulation::local_particle_count(self.sim.world_mut())
            }
            _ => self.sim.particle_count(),
        };
        progress.start(total, particles);
        let result = self.stages(progress).map_err(|e| {
            // The last completed step has its row; a step that met a non-finite value did
            // not complete (its state is in `last_good.restart`).
            let non_finite = self.non_finite_step(&e);
            if non_finite.is_none() {
                grist_io::thermo::finish_row(self.sim.world_mut());
            }
            self.save_last_good(e, non_finite)
        });
        progress.finish();
        let time = self.sim.clock().time();
        let world = self.sim.world_mut();
        if let Some(short) = world
            .get_resource::<grist_dem::insert::Insertions>()
            .map(|i| i.shortfalls(time))
        {
            world
                .resource_mut::<grist_core::SimStatus>()
                .warnings
                .extend(short);
        }
        let wall = started.elapsed().as_secs_f64();
        let status = match &result {
            Ok(()) => "completed".to_owned(),
            Err(e) => format!("failed: {e}"),
        };
        let summary = self.summary(status, wall, steps_before);
        // A decomposed run's summary is written once, by rank 0.
        let written = match self.ranks() {
            Some(r) if !r.is_root() => Ok(()),
            _ => summary.write(&out.join("summary.json")),
        };
        result?;
        written?;
        Ok(RunReport {
            summary,
            out_dir: out,
        })
    }

    fn stages(&mut self, progress: &mut dyn Progress) -> Result<(), SimError> {
        let world = self.sim.world_mut();
        // A resumed run already wrote its step-0 output.
        if self.start.is_none()
            && world
                .resource::<bevy_ecs::schedule::Schedules>()
                .contains(InitialOutput)
        {
            world.run_schedule(InitialOutput);
            grist_core::simulation::agree_on_status(world);
        }
        if let Some(e) = &world.resource::<grist_core::SimStatus>().error {
            return Err(e.clone());
        }
        let stages = self.loaded.plan.stages.clone();
        let mut done = 0u64;
        let mut particle_steps = 0.0;
        let (first, mut already) = self.start.unwrap_or((0, 0));
        if self.replay_done(first, already)? {
            return Ok(());
        }
        for (index, stage) in stages.iter().enumerate().skip(first) {
            let skip = std::mem::take(&mut already);
            let mut tally = (&mut done, &mut particle_steps);
            let ended = match stage {
                Resolved::Run(n) => self.run_steps(index, skip, *n, &mut tally, progress)?,
                Resolved::RunUntil { system, max_steps } => {
                    let limit = (system.as_str(), *max_steps);
                    self.run_until(index, skip, limit, &mut tally, progress)?
                }
                Resolved::SaveState { source, path } => {
                    let saved = self.save_state(source, path);
                    self.agreed(saved)?
                }
                Resolved::WriteParticles(path) => {
                    let groups = &self.loaded.plan.groups;
                    let world = self.sim.world_mut();
                    let written = grist_io::particles_csv::write_particles_csv(world, groups, path);
                    self.agreed(written)?;
                    self.sim
                        .world_mut()
                        .resource_mut::<OutputFiles>()
                        .record(path);
                    false
                }
                Resolved::WriteRestart(path) => {
                    self.write_restart(path, index + 1, 0)?;
                    false
                }
                Resolved::SetGroup { group, region } => self.set_group(group, region),
            };
            if ended {
                return Ok(());
            }
        }
        Ok(())
    }

    /// Steps `skip..n` of the `Run` stage `index`; `true` when the run ends within them.
    fn run_steps(
        &mut self,
        index: usize,
        skip: u64,
        n: u64,
        (done, particle_steps): &mut (&mut u64, &mut f64),
        progress: &mut dyn Progress,
    ) -> Result<bool, SimError> {
        for k in skip..n {
            self.one_step(done, particle_steps, progress)?;
            if k + 1 == n {
                grist_io::thermo::finish_row(self.sim.world_mut());
            }
            if self.after_step(index, k + 1)? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Steps `skip..max_steps` of the `RunUntil` stage `index`, until `system` converges (a
    /// warning when it does not); `true` when the run ends within them.
    fn run_until(
        &mut self,
        index: usize,
        skip: u64,
        (system, max_steps): (&str, u64),
        (done, particle_steps): &mut (&mut u64, &mut f64),
        progress: &mut dyn Progress,
    ) -> Result<bool, SimError> {
        let name = format!("{system}.converged");
        for k in skip..max_steps {
            self.one_step(done, particle_steps, progress)?;
            let scalars = self.sim.world().resource::<GlobalScalars>();
            let converged = scalars.get(&name) == Some(1.0);
            if converged || k + 1 == max_steps {
                grist_io::thermo::finish_row(self.sim.world_mut());
            }
            // A run resumed after the flip goes on with the next stage.
            let at = if converged {
                (index + 1, 0)
            } else {
                (index, k + 1)
            };
            if self.after_step(at.0, at.1)? {
                return Ok(true);
            }
            if converged {
                return Ok(false);
            }
        }
        let step = self.sim.clock().step;
        self.sim
            .world_mut()
            .resource_mut::<grist_core::SimStatus>()
            .warnings
            .push(format!(
                "RunUntil: `{system}` did not converge within {max_steps} steps (step {step})"
            ));
        Ok(false)
    }

    /// The `SaveState` stage: the time averages of `source` to `path` (every process of a
    /// decomposed run holds the same averages; rank 0 writes them).
    fn save_state(&mut self, source: &str, path: &Path) -> Result<bool, SimError> {
        let world = self.sim.world_mut();
        let root = grist_core::ranks::writes_once(world);
        let mut q = world.query::<&grist_euler::EulerField>();
        let field = q
            .iter(world)
            .find(|f| f.config.id == *source)
            .ok_or_else(|| SimError::config("stages.source", format!("no system `{source}`")))?;
        if root {
            grist_io::state::save_state(field, path)?;
        }
        world.resource_mut::<OutputFiles>().record(path);
        Ok(false)
    }

    /// `result` of a stage, agreed by the processes of a decomposed run (a collective): an
    /// error on any process (a write on rank 0) becomes every process's, so that none steps on
    /// alone. One process: `result` itself.
    fn agreed<T>(&mut self, result: Result<T, SimError>) -> Result<T, SimError> {
        let world = self.sim.world_mut();
        if !world.contains_resource::<grist_core::ranks::Ranks>() {
            return result;
        }
        if let Err(e) = &result {
            world
                .resource_mut::<grist_core::SimStatus>()
                .fail(e.clone());
        }
        grist_core::simulation::agree_on_status(world);
        match &world.resource::<grist_core::SimStatus>().error {
            Some(e) => Err(e.clone()),
            None => result,
        }
    }

    /// The `SetGroup` stage: every particle in `region` joins `group`.
    fn set_group(&mut self, group: &str, region: &grist_core::Region) -> bool {
        let k = self.loaded.plan.groups.iter().position(|g| g == group);
        // The compiler created every stage's group.
        let g = grist_core::Group(k.map_or(0, |k| k as u16 + 1));
        let world = self.sim.world_mut();
        let mut q = world.query::<(&grist_core::Position, &mut grist_core::Group)>();
        for (x, mut tag) in q.iter_mut(world) {
            if region.contains(x.0) {
                *tag = g;
            }
        }
        false
    }

    fn one_step(
        &mut self,
        done: &mut u64,
        particle_steps: &mut f64,
        progress: &mut dyn Progress,
    ) -> Result<(), SimError> {
        self.sim.step()?;
        *done += 1;
        let particles = self.sim.particle_count();
        *particle_steps += particles as f64;
        progress.step(*done, self.sim.clock().time(), particles, *particle_steps);
        Ok(())
    }

    /// The processes of a decomposed run, if it is one.
    pub fn ranks(&self) -> Option<&grist_core::ranks::Ranks> {
        self.sim.world().get_resource()
    }

    fn summary(&mut self, status: String, wall: f64, steps_before: u64) -> Summary {
        let processes = self.process_loads();
        let s = &self.loaded.plan.scenario;
        let clock = self.sim.clock();
        let particles = self.sim.particle_count();
        let steps = clock.step - steps_before;
        let world = self.sim.world_mut();
        let mut files: Vec<String> = world
            .resource::<OutputFiles>()
            .files
            .iter()
            .map(|p| p.to_string_lossy().replace('\\', "/"))
            .collect();
        files.push("summary.json".into());
        let warnings = world.resource::<grist_core::SimStatus>().warnings.clone();
        let global_scalars = world
            .resource::<GlobalScalars>()
            .iter()
            .map(|(n, v)| (n.to_owned(), v.is_finite().then_some(v)))
            .collect();
        Summary {
            name: s.name.clone(),
            seed: s.seed,
            status,
            steps,
            simulated_time: clock.time(),
            wall_seconds: wall,
            particles,
            particle_steps_per_second: particles as f64 * steps as f64 / wall.max(1e-9),
            state_hash: format!("{:016x}", self.sim.state_hash()),
            global_scalars,
            files,
            warnings,
            processes,
        }
    }

    /// Each process's particles, ghosts, traffic and phase times, in rank order (a collective
    /// of a decomposed run; empty for one process).
    fn process_loads(&mut self) -> Vec<grist_io::summary::ProcessLoad> {
        let world = self.sim.world_mut();
        let Some(ranks) = world.get_resource::<grist_core::ranks::Ranks>().cloned() else {
            return Vec::new();
        };
        let ghosts = (world.get_resource::<grist_dem::contact::ranked::Halo>())
            .map_or(0, |h| h.ghosts() as u64);
        let particles = grist_core::simulation::local_particle_count(world) as u64;
        let (bytes, messages) = ranks.traffic.totals();
        let times = world.resource::<grist_core::phase_times::PhaseTimes>();
        let mut mine = vec![particles, ghosts, bytes, messages];
        mine.push(ranks.traffic.seconds().to_bits());
        mine.extend(times.seconds.map(f64::to_bits));
        let names: Vec<String> = times.named().map(|(name, _)| name).collect();
        (ranks.gather_words(&mine).iter())
            .map(|w| grist_io::summary::ProcessLoad {
                particles: w[0],
                ghosts: w[1],
                bytes_sent: w[2],
                messages_sent: w[3],
                communication_seconds: f64::from_bits(w[4]),
                phase_seconds: grist_io::summary::PhaseSeconds(
                    (names.iter().cloned())
                        .zip(w[5..].iter().map(|&b| f64::from_bits(b)))
                        .collect(),
                ),
            })
            .collect()
    }
}
