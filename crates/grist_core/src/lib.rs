//! Grist core: the particle components, simulation clock and domain, the ordered timestep
//! schedules every other crate plugs into, the [`Simulation`] driver and the counter-based RNG.

pub mod bricks;
pub mod check;
pub mod components;
pub mod domain;
pub mod error;
pub mod exact_sum;
pub mod memory;
pub mod normal;
pub mod parallel;
pub mod phase_times;
pub mod ranks;
pub mod region;
pub mod report;
pub mod rng;
pub mod saved;
pub mod scalars;
pub mod schedule;
pub mod simulation;

pub use components::{Force, Group, Mass, Omega, ParticleId, Position, Radius, Torque, Velocity};
pub use domain::{Domain, MinimumImage};
pub use error::{SimError, SimStatus};
pub use normal::{ZIGGURAT, Ziggurat};
pub use parallel::Threads;
pub use region::{Axis, Region};
pub use report::{BuiltSchedule, Labelled, PluginLabel, ScheduledSlot, schedule_table};
pub use rng::{CounterRng, RngStream, StepKey};
pub use saved::{SaveState, Section, StateRegistry};
pub use scalars::GlobalScalars;
pub use schedule::{SimClock, SimStartup, SimStep, StartupSystems, StepSystems};
pub use simulation::{
    SimPlugin, SimSeed, Simulation, SimulationBuilder, particle_count, state_hash, step_world,
};

/// Re-exports for `use grist_core::prelude::*`.
pub mod prelude {
    pub use crate::components::*;
    pub use crate::domain::Domain;
    pub use crate::error::{SimError, SimStatus};
    pub use crate::parallel::Threads;
    pub use crate::rng::{CounterRng, RngStream};
    pub use crate::scalars::GlobalScalars;
    pub use crate::schedule::{SimClock, SimStartup, SimStep, StartupSystems, StepSystems};
    pub use crate::simulation::{SimPlugin, SimSeed, Simulation, SimulationBuilder};
}
