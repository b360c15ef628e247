//! The random walk of `addforce/steadystate`, in its two modes.
//!
//! - `White` (`random_walk: true`, the reference's meaning): every step the target velocity is
//!   `u + ξ σ` with a fresh standard normal `ξ`, so the walk's diffusivity is `σ² dt / 2` and
//!   depends on the time step.
//! - `Correlated`: each particle carries a velocity fluctuation, an Ornstein–Uhlenbeck process
//!   with the cell's `σ_i` and correlation time `τ_i = D_i / σ_i²` from the sampled
//!   `Diffusivity`, advanced with its exact discretisation ([`crate::fluctuation`]) and applied
//!   as the exact displacement over the step. Its diffusivity is the sampled `D` at any `dt`.
//!
//! The fluctuation is carried normalised, `η = v' / σ` ([`Fluctuation`]): a particle that moves
//! into a cell of other `σ, τ` keeps `η`, so its velocity fluctuation is at once `σ_new η`
//! (the local variance is always the sampled one) and it decorrelates at the new cell's rate.
//! Where `σ_i` or `D_i` is zero or was not sampled (no window ended in the cell), component `i`
//! does not fluctuate and `η_i` is kept unchanged until the particle reaches a cell that has
//! them. A new particle starts from the stationary distribution (`η` standard normal).

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{CounterRng, ParticleId, RngStream, SimClock, SimSeed, StepKey, ZIGGURAT};
use serde::{Deserialize, Serialize};

use crate::{fluctuation::OuStep, target::TargetField};

/// The random-walk mode of a forcing system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum RandomWalk {
    /// No random walk: particles follow the mean flow.
    #[default]
    Off,
    /// A fresh fluctuation every step (`random_walk: true`); diffusivity `σ² dt / 2`.
    White,
    /// An Ornstein–Uhlenbeck fluctuation per particle from the sampled diffusivity.
    Correlated,
}

impl RandomWalk {
    /// Whether the walk needs the velocity variance (`VelMsq`).
    pub fn needs_variance(self) -> bool {
        self != RandomWalk::Off
    }

    /// Whether the walk needs the sampled `Diffusivity`.
    pub fn needs_diffusivity(self) -> bool {
        self == RandomWalk::Correlated
    }
}

/// A particle's normalised velocity fluctuation `η = v' / σ` per component, -.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Fluctuation(pub DVec3);

/// How a [`Fluctuation`] travels with its particle to another process: a flag word (1 when
/// the particle has one), then its three components by their bits.
pub const FLUCTUATION_TRAVELS: grist_dem::contact::travel::Traveller =
    grist_dem::contact::travel::Traveller {
        name: "fluctuation",
        words: 4,
        write: |e, words| {
            let f = e.get::<Fluctuation>();
            words.push(u64::from(f.is_some()));
            let v = f.map_or(DVec3::ZERO, |f| f.0);
            words.extend([v.x, v.y, v.z].map(f64::to_bits));
        },
        read: |e, w| {
            if w[0] == 1 {
                let f = |k: usize| f64::from_bits(w[k]);
                e.insert(Fluctuation(DVec3::new(f(1), f(2), f(3))));
            }
        },
    };

/// Three independent standard normal deviates (two draws of the ziggurat of
/// [`grist_core::normal`], the fourth deviate unused).
#[inline]
pub fn normal3(rng: &mut CounterRng) -> DVec3 {
    let z = &*ZIGGURAT;
    let (a, b) = rng.normal_pair(z);
    let (c, _) = rng.normal_pair(z);
    DVec3::new(a, b, c)
}

/// Two vectors of three independent standard normal deviates, from three draws.
#[inline(always)]
pub fn normal6(rng: &mut CounterRng) -> (DVec3, DVec3) {
    let z = &*ZIGGURAT;
    let (a, b) = rng.normal_pair(z);
    let (c, d) = rng.normal_pair(z);
    let (e, f) = rng.normal_pair(z);
    (DVec3::new(a, b, c), DVec3::new(d, e, f))
}

/// The particles that have no [`Fluctuation`] yet.
type Unattached = QueryState<(Entity, &'static ParticleId), Without<Fluctuation>>;

/// Gives every particle without a [`Fluctuation`] one drawn from the stationary distribution
/// (from the particle's id and the step, so on any thread count the same). The query is kept
/// between steps, so a step with nothing to attach costs a check of the archetypes.
pub fn attach_fluctuations(
    world: &mut World,
    unattached: &mut Unattached,
    mut new: Local<Vec<(Entity, u64)>>,
) {
    new.clear();
    new.extend(unattached.iter(world).map(|(e, id)| (e, id.0)));
    if new.is_empty() {
        return;
    }
    let seed = world.get_resource::<SimSeed>().map_or(0, |s| s.0);
    let step = world.get_resource::<SimClock>().map_or(0, |c| c.step);
    for &(e, id) in new.iter() {
        let mut rng = CounterRng::new(seed, id, step, RngStream::Fluctuation);
        world.entity_mut(e).insert(Fluctuation(normal3(&mut rng)));
    }
}

/// Per cell, the exact one-step update of the normalised fluctuation and its displacement for
/// the field's `σ`, `τ` and the time step `dt` ([`OuStep::normalised`]): computed once per
/// field and time step, one record per cell.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CellWalk {
    /// The time step the table is for, s.
    pub dt: f64,
    /// Per cell: the update.
    pub cells: Vec<OuStep>,
    /// The random stream's key of the step being computed (set by the forcing each step).
    pub key: StepKey,
}

impl CellWalk {
    /// The table of `field` for steps of `dt` seconds.
    pub fn new(field: &TargetField, dt: f64) -> Self {
        let cells = (0..field.grid.len())
            .map(|k| {
                let sigma = field.vel_var[k].max(DVec3::ZERO).sqrt();
                let tau = field.tau.get(k).copied().unwrap_or(DVec3::ZERO);
                OuStep::normalised(sigma, tau, dt)
            })
            .collect();
        Self {
            dt,
            cells,
            key: StepKey::default(),
        }
    }

    /// Advances the fluctuation `eta` of a particle in cell `k` over the step: the new `η` and
    /// the displacement, m.
    #[inline]
    pub fn advance(&self, k: usize, eta: DVec3, rng: &mut CounterRng) -> (DVec3, DVec3) {
        let (n1, n2) = normal6(rng);
        self.cells[k].advance(eta, n1, n2)
    }
}
