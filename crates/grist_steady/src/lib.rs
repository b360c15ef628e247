//! Grist steady-state forcing (`addforce/steadystate`): particles driven through a sampled
//! steady state by a velocity force, a random walk from the velocity variance and a boundary
//! force, in the `PostForce` phase.

pub mod compare;
pub mod density;
pub mod fluctuation;
pub mod force;
pub mod target;

pub use compare::OwnAveraging;
pub use density::DensityCorrection;
pub use force::{AddForceConfig, AddForcePlugin, BoundaryForce, StateSource, SteadyTarget};
pub use target::{Reference, TargetField};
