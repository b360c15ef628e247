//! The Rayleigh-time check of the timestep.

use bevy_ecs::prelude::*;
use grist_core::{Radius, SimClock, SimError, SimStatus};

use crate::{
    insert::Insertions,
    material::{MaterialId, Materials},
};

/// Fraction of the Rayleigh time above which a warning is issued.
pub const RAYLEIGH_WARN_FRACTION: f64 = 0.2;

/// Warns when `dt` exceeds 20 % of the smallest particle's Rayleigh time and refuses (an error)
/// when it exceeds 100 %. Considers the particles present and those that pours will create.
pub fn check_timestep(
    particles: Query<(&Radius, &MaterialId)>,
    insertions: Option<Res<Insertions>>,
    materials: Res<Materials>,
    clock: Res<SimClock>,
    contacts: Option<Res<crate::ContactConfig>>,
    mut status: ResMut<SimStatus>,
) {
    // The Rayleigh time limits contact dynamics only: without a contact system (steady-state
    // extrapolation) the timestep is free.
    if contacts.is_none() {
        return;
    }
    let mut candidates: Vec<(MaterialId, f64)> = particles.iter().map(|(r, m)| (*m, r.0)).collect();
    if let Some(ins) = insertions {
        candidates.extend(ins.commands.iter().flat_map(|c| c.smallest()));
    }
    let worst = candidates
        .into_iter()
        .map(|(m, r)| (materials.get(m).rayleigh_time(r), m, r))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((rayleigh, material, radius)) = worst else {
        return;
    };
    if clock.dt > rayleigh {
        status.fail(SimError::TimestepTooLarge {
            dt: clock.dt,
            rayleigh,
            material: materials.name(material).to_owned(),
            radius,
            limit: rayleigh,
        });
    } else if clock.dt > RAYLEIGH_WARN_FRACTION * rayleigh {
        status.warnings.push(format!(
            "dt = {:e} s is {:.0} % of the Rayleigh time {rayleigh:e} s of the smallest particle (material `{}`, radius {radius:e} m); above 20 % contacts may be under-resolved",
            clock.dt,
            100.0 * clock.dt / rayleigh,
            materials.name(material)
        ));
    }
}
