//! Grist steady-state forcing (`addforce/steadystate`): particles driven through a sampled
//! steady state by a velocity force, a random walk (white, from the velocity variance, or
//! correlated, from the sampled diffusivity) and a boundary force, in the `PostForce` phase.

pub mod compare;
pub mod density;
pub mod fluctuation;
pub mod force;
pub mod saved;
pub mod step;
pub mod target;
pub mod walk;

pub use compare::OwnAveraging;
pub use density::DensityCorrection;
pub use force::{AddForceConfig, AddForcePlugin, BoundaryForce, StateSource, SteadyTarget};
pub use target::{Reference, TargetField};
pub use walk::{Fluctuation, RandomWalk};
