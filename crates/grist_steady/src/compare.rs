//! The forcing system's own averaging (the reference's "minor feature", SPEC section 5 step 5)
//! and its comparison with `state_0`: every `nevery` steps the particles are averaged on
//! `state_0`'s grid, and a cell passes for a property when every component of its current
//! value lies within `k·σ` of `state_0`'s time mean (σ² the time variance `state_0` measured
//! for that cell). The pass ratios and the converged flag are counted as in steady-state
//! detection ([`Convergence`]): `<id>.converged` becomes 1 after `nconverged` successive
//! evaluations whose window-averaged ratios meet `convergence_ratios`.

use bevy_ecs::prelude::*;
use grist_core::{GlobalScalars, SimClock};
use grist_euler::{
    CellSize, Convergence, Deposition, EulerField, EulerGrid, Property, SteadyConfig,
    VolumeCorrection,
};

use crate::{force::SteadyTarget, target::Reference};

/// The keywords of the own averaging.
#[derive(Clone, Debug, PartialEq)]
pub struct OwnAveraging {
    /// Interval, steps (≥ 1).
    pub nevery: u64,
    /// Cell size; the grid must come out equal to `state_0`'s.
    pub cell_size: CellSize,
    /// What to average (each must be averaged by `state_0`).
    pub properties: Vec<Property>,
    /// `Center` or `Trilinear`.
    pub deposition: Deposition,
    /// `Off` or `ByRegion`.
    pub cell_volume_correction: VolumeCorrection,
    /// The comparison: per property the pass ratio and `k`, `nconverged`, `window_size`.
    pub test: SteadyConfig,
}

/// The state of the comparison, beside the forcing's [`SteadyTarget`].
#[derive(Component, Clone, Debug, Default)]
pub struct Comparison {
    /// The own averaging's grid entity.
    pub field: Option<Entity>,
    /// The pass ratios and the converged flag.
    pub convergence: Convergence,
    /// Indices of `<id>.converged` and of `<id>.<property>.ratio`.
    pub scalars: (usize, Vec<usize>),
}

/// Why two grids differ: which of origin, spacing and dims, with both values; `None` when
/// they are equal.
pub fn grid_difference(own: &EulerGrid, state: &EulerGrid) -> Option<String> {
    let mut what = Vec::new();
    if own.lo != state.lo {
        what.push(format!(
            "origin {:?} m vs {:?} m",
            own.lo.to_array(),
            state.lo.to_array()
        ));
    }
    if own.h != state.h {
        what.push(format!(
            "spacing {:?} m vs {:?} m",
            own.h.to_array(),
            state.h.to_array()
        ));
    }
    if own.n != state.n {
        what.push(format!(
            "dims {:?} vs {:?}",
            own.n.to_array(),
            state.n.to_array()
        ));
    }
    (!what.is_empty()).then(|| {
        format!(
            "its grid differs from state_0's: {} (own vs state_0)",
            what.join(", ")
        )
    })
}

/// Per property of `own`: the fraction of tested cells whose current value lies within
/// `variances[p]·σ` of `reference`'s mean. Tested: cells `state_0` saw filled or that hold
/// particles now, and for a mass-weighted property only cells with both.
pub fn pass_ratios(own: &EulerField, reference: &Reference, variances: &[f64]) -> Vec<f64> {
    let t = &reference.temporal;
    let w = own.layout.width;
    own.layout
        .properties
        .iter()
        .zip(&own.layout.offsets)
        .zip(variances)
        .map(|((p, &o), &k)| {
            let Some(r) = reference.layout.offset(*p) else {
                return f64::NAN;
            };
            let (mut tested, mut passed) = (0usize, 0usize);
            for c in 0..own.grid.len() {
                let seen = t.mass[c] > 0.0;
                let full = own.current_mass[c] > 0.0;
                let test = if p.mass_weighted() {
                    seen && full
                } else {
                    seen || full
                };
                if !test {
                    continue;
                }
                tested += 1;
                let pass = (0..p.components()).all(|a| {
                    let dev = (own.current[c * w + o + a] - t.mean(c, r + a)).abs();
                    dev <= k * t.variance(c, r + a).max(0.0).sqrt()
                });
                passed += pass as usize;
            }
            if tested == 0 {
                0.0
            } else {
                passed as f64 / tested as f64
            }
        })
        .collect()
}

/// The comparison of the forcing `owner` with its `state_0`, after each own evaluation.
pub fn compare_with_state_0(
    In(owner): In<Entity>,
    clock: Res<SimClock>,
    fields: Query<&EulerField>,
    mut targets: Query<(&SteadyTarget, &mut Comparison)>,
    mut scalars: ResMut<GlobalScalars>,
) {
    let Ok((target, mut cmp)) = targets.get_mut(owner) else {
        return;
    };
    let Some(own) = cmp.field.and_then(|e| fields.get(e).ok()) else {
        return;
    };
    if own.last_step != Some(clock.step) {
        return;
    }
    let (Some(test), Some(reference)) = (
        target.config.averaging.as_ref().map(|a| &a.test),
        target.field.as_ref().and_then(|f| f.reference.as_ref()),
    ) else {
        return;
    };
    let ratios = pass_ratios(own, reference, &test.variances);
    let cmp = &mut *cmp;
    cmp.convergence.update(ratios, test, true);
    scalars.set(cmp.scalars.0, cmp.convergence.converged as u8 as f64);
    for (k, r) in cmp.scalars.1.iter().zip(&cmp.convergence.ratios) {
        scalars.set(*k, *r);
    }
}
