//! The timestep: two schedules and the chained system sets that order every system.

use bevy_ecs::{
    resource::Resource,
    schedule::{
        IntoScheduleConfigs, LogLevel, Schedule, ScheduleBuildSettings, ScheduleLabel,
        SingleThreadedExecutor, SystemSet,
    },
};

/// Simulation time: the step counter is the source of truth, `time = step·dt`.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct SimClock {
    /// Number of completed steps (during a step: the number of the step being computed).
    pub step: u64,
    /// Timestep, s.
    pub dt: f64,
}

impl SimClock {
    /// Simulated time `step·dt`, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }
}

/// The schedule run once per timestep.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct SimStep;

/// The schedule run once when the simulation is built (LAMMPS `setup()`): walls and grids,
/// initial insertion, a first neighbour build and force evaluation, so that the first half kick
/// sees real forces.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct SimStartup;

/// The phases of one timestep, run in this order (with the LAMMPS stage each mirrors):
///
/// 0. `First`: advance [`SimClock`].
/// 1. `InitialIntegrate` (LAMMPS `initial_integrate`): half kick, drift (translation and
///    rotation) with the periodic wrap, then the forces and torques cleared for this step's
///    phases to add into.
/// 2. `PostIntegrate` (LAMMPS `post_integrate`): moving-wall update.
/// 3. `Neighbor` (LAMMPS `pre_neighbor`), in two sub-phases (`grist_dem::NeighborSystems`):
///    `Insert`, pouring; `Lists`, the neighbour rebuild when a particle has moved more than
///    half the skin.
/// 4. `Force` (LAMMPS `force`): contact forces (particle and wall).
/// 5. `PostForce` (LAMMPS `post_force`): gravity, steady-state forcing, other body forces.
/// 6. `FinalIntegrate` (LAMMPS `final_integrate`): second half kick, non-finite check.
/// 7. `Measure` (LAMMPS `end_of_step`): Euler and temporal averaging (each averaging system
///    bins the particles into its cells when it evaluates), global scalars.
/// 8. `Output`: dumps, time series, restart files.
/// 9. `Last`: diagnostics, counters.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StepSystems {
    /// Advance the clock.
    First,
    /// Half kick and drift.
    InitialIntegrate,
    /// Wall motion.
    PostIntegrate,
    /// Insertion and neighbour lists.
    Neighbor,
    /// Contact forces.
    Force,
    /// Body forces.
    PostForce,
    /// Second half kick.
    FinalIntegrate,
    /// Averaging and global scalars.
    Measure,
    /// Files.
    Output,
    /// Diagnostics.
    Last,
}

/// The phases of [`SimStartup`], in order.
///
/// 0. `Insert`: initial particles.
/// 1. `Neighbor`: first neighbour build.
/// 2. `Force`: first contact forces.
/// 3. `PostForce`: first body forces.
/// 4. `Finish`: anything that needs the complete initial state (the timestep check).
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StartupSystems {
    /// Initial insertion.
    Insert,
    /// First neighbour build.
    Neighbor,
    /// First contact forces.
    Force,
    /// First body forces.
    PostForce,
    /// Final setup.
    Finish,
}

fn strict_settings() -> ScheduleBuildSettings {
    ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..ScheduleBuildSettings::default()
    }
}

impl StepSystems {
    /// Every phase, in timestep order.
    pub const ALL: [StepSystems; 10] = [
        StepSystems::First,
        StepSystems::InitialIntegrate,
        StepSystems::PostIntegrate,
        StepSystems::Neighbor,
        StepSystems::Force,
        StepSystems::PostForce,
        StepSystems::FinalIntegrate,
        StepSystems::Measure,
        StepSystems::Output,
        StepSystems::Last,
    ];
}

/// A new [`SimStep`] schedule: single-threaded executor, ambiguity detection as an error, the
/// [`StepSystems`] chained, and the marks that time each phase
/// ([`crate::phase_times::PhaseTimes`], a resource the world must hold).
pub fn new_step_schedule() -> Schedule {
    let mut schedule = Schedule::new(SimStep);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(strict_settings());
    let [a, b, c, d, e, f, g, h, i, j] = StepSystems::ALL;
    schedule.configure_sets((a, b, c, d, e, f, g, h, i, j).chain());
    crate::phase_times::add_phase_marks(&mut schedule);
    schedule
}

/// A new [`SimStartup`] schedule with the [`StartupSystems`] chained.
pub fn new_startup_schedule() -> Schedule {
    let mut schedule = Schedule::new(SimStartup);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(strict_settings());
    schedule.configure_sets(
        (
            StartupSystems::Insert,
            StartupSystems::Neighbor,
            StartupSystems::Force,
            StartupSystems::PostForce,
            StartupSystems::Finish,
        )
            .chain(),
    );
    schedule
}
