//! Grist: granular-flow simulation on an ECS.
//!
//! The facade re-exports the crates: [`core`] (components, clock, schedules, [`Simulation`]),
//! [`dem`] (contacts, walls, insertion, integration), [`euler`] (Euler cells, cell and
//! temporal averages), [`io`] (VTK dumps, `thermo.csv`,
//! `summary.json`), [`scenario`] (RON scenarios and their stages) and [`steady`] (steady-state
//! forcing).

pub mod cli;
/// The transport of a decomposed run over MPI (the `mpi` feature).
#[cfg(feature = "mpi")]
pub mod mpi_world;
pub mod processes;

pub use grist_core as core;
pub use grist_dem as dem;
pub use grist_euler as euler;
pub use grist_io as io;
pub use grist_scenario as scenario;
pub use grist_steady as steady;

/// Grist inside a `bevy_app` App (the `bevy` feature).
#[cfg(feature = "bevy")]
pub use grist_bevy as bevy;

pub use grist_core::{Domain, SimError, SimPlugin, Simulation};

/// Everything a simulation set-up in code usually needs.
pub mod prelude {
    pub use glam::DVec3;
    pub use grist_core::prelude::*;
    pub use grist_dem::{
        Axis, ContactConfig, ContactModel, ContactPlugin, ContactState, DemPlugin, GravityPlugin,
        Insert, Material, MaterialId, Materials, PackTarget, ParticleSpec, RadiusDistribution,
        Region, Template, Wall,
    };
}
