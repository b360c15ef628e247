//! The checks of an insertion command (each names its field under `insert[k]`) and what
//! the other checks need to know of it: its largest and smallest particles.

use grist_core::SimError;

use super::{Insert, PackTarget, ParticleSpec, Region, Template};
use crate::material::{MaterialId, Materials};

/// Refuses a template whose largest particle cannot fit in `region` at all (an insertion that
/// would retry forever and place nothing); the error names `field.radius` and the region.
fn check_fits(field: &str, region: &Region, t: &Template) -> Result<(), SimError> {
    let r = t.radius.max();
    let room = region.max_ball_radius();
    if r > room {
        return Err(SimError::config(
            format!("{field}.radius"),
            format!(
                "a particle of radius {r} m cannot fit in `{field}.region` at all: the region holds balls of radius at most {room} m (half its smallest extent); enlarge the region or use smaller particles"
            ),
        ));
    }
    Ok(())
}

impl Insert {
    /// Largest radius this command inserts, m (0 for an empty list).
    pub fn max_radius(&self) -> f64 {
        match self {
            Insert::Pack { template, .. }
            | Insert::Lattice { template, .. }
            | Insert::Pour { template, .. } => template.radius.max(),
            Insert::Particles(list) => list.iter().map(|p| p.radius).fold(0.0, f64::max),
        }
    }

    /// Checks the parameters; errors name `insert[index]`.
    pub fn validate(&self, index: usize, materials: &Materials) -> Result<(), SimError> {
        let field = format!("insert[{index}]");
        match self {
            Insert::Pack {
                region,
                target,
                template: t,
                max_attempts,
            } => {
                placed(&field, region, t, materials)?;
                check_pack(&field, target, *max_attempts)
            }
            Insert::Lattice {
                region,
                spacing,
                template: t,
            } => {
                placed(&field, region, t, materials)?;
                check_lattice(&field, region, *spacing, t)
            }
            Insert::Pour {
                region,
                rate,
                until,
                template: t,
            } => {
                placed(&field, region, t, materials)?;
                check_pour(&field, *rate, *until)
            }
            Insert::Particles(list) => check_list(&field, list, materials),
        }
    }

    /// (material, smallest radius) of the particles this can create.
    pub fn smallest(&self) -> Vec<(MaterialId, f64)> {
        match self {
            Insert::Pack { template, .. }
            | Insert::Lattice { template, .. }
            | Insert::Pour { template, .. } => {
                vec![(template.material, template.radius.min())]
            }
            Insert::Particles(list) => list.iter().map(|p| (p.material, p.radius)).collect(),
        }
    }
}

/// The radius distribution, material and velocity of a template; errors name `field.<key>`.
fn check_template(field: &str, t: &Template, materials: &Materials) -> Result<(), SimError> {
    t.radius.validate(&format!("{field}.radius"))?;
    if t.material.0 as usize >= materials.len() {
        return Err(SimError::config(
            format!("{field}.material"),
            "unknown material",
        ));
    }
    if !t.velocity.is_finite() {
        return Err(SimError::config(
            format!("{field}.velocity"),
            "must be finite",
        ));
    }
    Ok(())
}

/// What a region insertion places: where, what, and whether it can fit there at all.
fn placed(
    field: &str,
    region: &Region,
    t: &Template,
    materials: &Materials,
) -> Result<(), SimError> {
    region.validate(&format!("{field}.region"))?;
    check_template(field, t, materials)?;
    check_fits(field, region, t)
}

/// `Pack`'s target volume fraction, in (0, 0.6], and attempt count, ≥ 1.
fn check_pack(field: &str, target: &PackTarget, max_attempts: usize) -> Result<(), SimError> {
    if let PackTarget::VolumeFraction(f) = target
        && !(*f > 0.0 && *f <= 0.6)
    {
        return Err(SimError::config(
            format!("{field}.volume_fraction"),
            format!("must be in (0, 0.6], got {f}"),
        ));
    }
    if max_attempts == 0 {
        return Err(SimError::config(
            format!("{field}.max_attempts"),
            "must be >= 1",
        ));
    }
    Ok(())
}

/// `Lattice`'s spacing: at least the largest diameter, and at most the region's smallest
/// extent (so that there is a site).
fn check_lattice(field: &str, region: &Region, spacing: f64, t: &Template) -> Result<(), SimError> {
    if !(spacing.is_finite() && spacing >= 2.0 * t.radius.max()) {
        return Err(SimError::config(
            format!("{field}.spacing"),
            format!(
                "must be at least the largest diameter {} m, got {spacing}",
                2.0 * t.radius.max()
            ),
        ));
    }
    let (lo, hi) = region.bounds();
    let smallest = (hi - lo).min_element();
    if spacing > smallest {
        return Err(SimError::config(
            format!("{field}.spacing"),
            format!(
                "a spacing of {spacing} m leaves no lattice site in `{field}.region`, whose smallest extent is {smallest} m"
            ),
        ));
    }
    Ok(())
}

/// `Pour`'s rate, particles/s, and end time, s: both finite and > 0.
fn check_pour(field: &str, rate: f64, until: f64) -> Result<(), SimError> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(SimError::config(
            format!("{field}.rate"),
            format!("must be > 0 particles/s, got {rate}"),
        ));
    }
    if !(until.is_finite() && until > 0.0) {
        return Err(SimError::config(
            format!("{field}.until"),
            format!("must be > 0 s, got {until}"),
        ));
    }
    Ok(())
}

/// An explicit list: each particle finite with a radius > 0 and a known material, and no id
/// twice.
fn check_list(field: &str, list: &[ParticleSpec], materials: &Materials) -> Result<(), SimError> {
    for (k, p) in list.iter().enumerate() {
        let ok = p.position.is_finite()
            && p.velocity.is_finite()
            && p.omega.is_finite()
            && p.radius.is_finite()
            && p.radius > 0.0;
        if !ok {
            return Err(SimError::config(
                format!("{field}.particles[{k}]"),
                "needs a finite state and radius > 0",
            ));
        }
        if p.material.0 as usize >= materials.len() {
            return Err(SimError::config(
                format!("{field}.particles[{k}].material"),
                "unknown material",
            ));
        }
    }
    let mut ids: Vec<(u64, usize)> = list
        .iter()
        .enumerate()
        .filter_map(|(k, p)| p.id.map(|i| (i, k)))
        .collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(SimError::config(
            format!("{field}.particles[{}].id", w[1].1),
            format!("duplicate id {}", w[0].0),
        ));
    }
    Ok(())
}
