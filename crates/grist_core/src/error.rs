//! Errors of a simulation run and the resource through which systems report them.

use bevy_ecs::resource::Resource;

/// What can stop a simulation from being built or from advancing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A particle's position, velocity or angular velocity became NaN or infinite.
    #[error("particle {id}: {quantity} became non-finite at step {step}")]
    NonFinite {
        /// `ParticleId` of the first (lowest id) offending particle.
        id: u64,
        /// Step at which it was detected.
        step: u64,
        /// `position`, `velocity` or `angular velocity`.
        quantity: &'static str,
    },
    /// The timestep exceeds the Rayleigh time of the smallest particle.
    #[error(
        "dt = {dt:e} s exceeds the Rayleigh time {rayleigh:e} s of the smallest particle (material `materials.{material}`, radius {radius:e} m); reduce dt below {limit:e} s"
    )]
    TimestepTooLarge {
        /// The timestep, s.
        dt: f64,
        /// Rayleigh time of the smallest particle, s.
        rayleigh: f64,
        /// Material of that particle.
        material: String,
        /// Its radius, m.
        radius: f64,
        /// Largest acceptable timestep, s.
        limit: f64,
    },
    /// A configuration value is out of its allowed range.
    #[error("invalid `{field}`: {message}")]
    Config {
        /// The offending field.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The run was stopped by a signal (SIGINT, SIGTERM) after a restart file was written.
    #[error(
        "interrupted by a signal after step {step}; the state is in `{restart}`: continue with `grist resume {restart}`"
    )]
    Interrupted {
        /// The last completed step.
        step: u64,
        /// The restart file written.
        restart: String,
    },
    /// A run stopped by `cause` (a non-finite value) after writing a restart file of the
    /// last good step, from which it can be examined or resumed with a smaller timestep.
    #[error("{cause}; the last good step {step} is saved in `{restart}`")]
    Saved {
        /// Why the run stopped.
        cause: Box<SimError>,
        /// The step saved in the restart file.
        step: u64,
        /// The restart file written.
        restart: String,
    },
    /// Writing an output file failed; files written earlier are intact.
    #[error("cannot write `{path}`: {message}")]
    Output {
        /// The file or folder that could not be written.
        path: String,
        /// The operating system's reason.
        message: String,
    },
    /// The schedule could not be built (for example an ambiguous system order).
    #[error("schedule: {0}")]
    Schedule(String),
    /// Another process of a decomposed run failed (the lowest rank that did, and its
    /// error): every process stops with it.
    #[error("process {rank}: {message}")]
    OnRank {
        /// The rank of the process that failed.
        rank: usize,
        /// Its error.
        message: String,
    },
}

impl SimError {
    /// A configuration error for `field`.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Config {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Where systems report a fatal error and non-fatal warnings. [`crate::Simulation::step`]
/// returns the first error and stops.
#[derive(Resource, Debug, Default)]
pub struct SimStatus {
    /// The first fatal error, if any.
    pub error: Option<SimError>,
    /// Warnings collected so far (for example a timestep above 20 % of the Rayleigh time).
    pub warnings: Vec<String>,
}

impl SimStatus {
    /// Records `error` unless an earlier one is already recorded.
    pub fn fail(&mut self, error: SimError) {
        if self.error.is_none() {
            self.error = Some(error);
        }
    }
}
