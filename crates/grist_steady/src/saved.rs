//! What the forcing saves in a restart file: a forcing system's field in use, its density
//! correction and its comparison with `state_0` (section `forcing:<id>`), and every
//! particle's correlated-walk fluctuation (section `fluctuations`, one for all forcing
//! systems).

use std::collections::HashMap;

use bevy_ecs::{entity::Entity, world::World};
use glam::DVec3;
use grist_core::{ParticleId, SaveState, SimError, ranks::Ranks, saved::Unfit};
use grist_euler::{Convergence, EulerField, EulerGrid};
use serde::{Deserialize, Serialize};

use crate::{
    Fluctuation, StateSource, SteadyTarget, TargetField, compare::Comparison, density::DensityField,
};

/// The layout version of the `forcing:<id>` sections.
pub const TARGET_VERSION: u32 = 1;

/// The layout version of the `fluctuations` section.
pub const FLUCTUATION_VERSION: u32 = 1;

/// A forcing system's dynamic state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TargetSaved {
    /// The field in use.
    field: Option<TargetField>,
    /// The density correction's live field.
    density: DensityField,
    /// The live source's evaluation count at the last refresh.
    seen: Option<u64>,
    /// The comparison with `state_0`.
    convergence: Option<Convergence>,
}

/// The [`SaveState`] of the forcing system on `owner`.
pub(crate) struct TargetState {
    pub(crate) owner: Entity,
}

impl SaveState for TargetState {
    type Saved = TargetSaved;

    fn save(&self, world: &mut World) -> Result<TargetSaved, Unfit> {
        let t = world
            .get::<SteadyTarget>(self.owner)
            .ok_or("the forcing is gone")?;
        let c = world.get::<Comparison>(self.owner);
        Ok(TargetSaved {
            field: t.field.clone(),
            density: t.density.clone(),
            seen: t.seen,
            convergence: c.map(|c| c.convergence.clone()),
        })
    }

    fn check(&self, world: &mut World, r: &TargetSaved) -> Result<(), Unfit> {
        let Some(f) = &r.field else {
            return Ok(());
        };
        let t = world
            .get::<SteadyTarget>(self.owner)
            .ok_or("the forcing is gone")?;
        let expected: Option<EulerGrid> = match (&t.field, &t.config.state_0) {
            (Some(built), _) => Some(built.grid),
            (None, StateSource::System(id)) => {
                let id = id.clone();
                let mut q = world.query::<&EulerField>();
                q.iter(world).find(|g| g.config.id == id).map(|g| g.grid)
            }
            (None, StateSource::Field(b)) => Some(b.grid),
        };
        let id = &world
            .get::<SteadyTarget>(self.owner)
            .ok_or("gone")?
            .config
            .id;
        match expected == Some(f.grid) && fits(f) {
            true => Ok(()),
            false => Err(format!("a forcing field of `{id}` that does not fit its grid").into()),
        }
    }

    fn restore(&self, world: &mut World, r: TargetSaved) -> Result<(), SimError> {
        let mut e = world.entity_mut(self.owner);
        if let Some(mut t) = e.get_mut::<SteadyTarget>() {
            t.field = r.field;
            // Rebuilt from the field and the time step on the next step.
            t.walk = None;
            t.around = None;
            t.density = r.density;
            t.seen = r.seen;
        }
        if let (Some(mut c), Some(conv)) = (e.get_mut::<Comparison>(), r.convergence) {
            c.convergence = conv;
        }
        Ok(())
    }
}

/// Whether every per-cell array of `f` has one entry per cell of its grid.
fn fits(f: &TargetField) -> bool {
    let n = f.grid.len();
    [f.filled.len(), f.vf.len(), f.vel.len(), f.vel_var.len()]
        .iter()
        .all(|&l| l == n)
        && f.reference.as_ref().is_none_or(|rf| {
            let w = rf.layout.width;
            rf.temporal.width == w
                && rf.temporal.mass.len() == n
                && rf.temporal.acc.len() == n * w
                && rf.temporal.acc_sq.len() == n * w
                && rf.temporal.favre.len() == w
        })
}

/// The [`SaveState`] of the particles' [`Fluctuation`]s: `(particle id, η)`, in id order,
/// every process's in a decomposed run.
pub(crate) struct FluctuationState;

impl SaveState for FluctuationState {
    type Saved = Vec<(u64, DVec3)>;

    fn save(&self, world: &mut World) -> Result<Self::Saved, Unfit> {
        let mut q = world.query::<(&ParticleId, &Fluctuation)>();
        let mut mine: Vec<(u64, DVec3)> = q.iter(world).map(|(id, eta)| (id.0, eta.0)).collect();
        if let Some(ranks) = world.get_resource::<Ranks>() {
            mine = gather_fluctuations(ranks, &mine);
        }
        mine.sort_unstable_by_key(|&(id, _)| id);
        Ok(mine)
    }

    fn restore(&self, world: &mut World, saved: Self::Saved) -> Result<(), SimError> {
        let saved: HashMap<u64, DVec3> = saved.into_iter().collect();
        // In table order, so that the particles keep their order when they move tables.
        let mut q = world.query::<(Entity, &ParticleId)>();
        let with: Vec<(Entity, DVec3)> = q
            .iter(world)
            .filter_map(|(e, id)| saved.get(&id.0).map(|&eta| (e, eta)))
            .collect();
        for (e, eta) in with {
            world.entity_mut(e).insert(Fluctuation(eta));
        }
        Ok(())
    }
}

/// Every process's `(id, η)` (a collective): 4 words a particle.
fn gather_fluctuations(ranks: &Ranks, mine: &[(u64, DVec3)]) -> Vec<(u64, DVec3)> {
    let words: Vec<u64> = (mine.iter())
        .flat_map(|(id, eta)| std::iter::once(*id).chain(eta.to_array().map(f64::to_bits)))
        .collect();
    let all = ranks.gather_words(&words);
    let eta = |w: &[u64]| DVec3::from_array([w[1], w[2], w[3]].map(f64::from_bits));
    (all.iter().flat_map(|w| w.chunks_exact(4)))
        .map(|w| (w[0], eta(w)))
        .collect()
}
