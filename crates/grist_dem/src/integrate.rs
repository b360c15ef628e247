//! Velocity Verlet for translation and rotation of spheres (LAMMPS/LIGGGHTS `nve/sphere`),
//! with the periodic wrap and the non-finite check in its two passes.

use std::sync::atomic::{AtomicBool, Ordering};

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::parallel::one_batch_per_thread;
use grist_core::{
    Domain, Force, Mass, Omega, ParticleId, Position, Radius, SimClock, SimError, SimStatus,
    Threads, Torque, Velocity,
};

/// The component behind `m`, to be written without marking it changed: the DEM step's own
/// writes (the kicks, the drift, the forces) reach every particle every step, so a change mark
/// would select them all, and the marks cost ~3 ns per particle-step (see
/// `grist_core::components`).
#[inline(always)]
pub(crate) fn unmarked<'a, T: Component>(m: &'a mut Mut<'_, T>) -> &'a mut T {
    m.bypass_change_detection()
}

/// Whether the last drift left a position NaN or infinite: set by [`initial_integrate`], which
/// holds every position as it drifts it, and read by [`final_integrate`], which reports the
/// error, so that the second half kick need not read the positions again (24 bytes a
/// particle-step, ~1.4 ns at 3·10⁶ particles).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DriftLeftNonFinite(pub bool);

/// First half kick and drift: `v += ½·dt·f/m`, `ω += ½·dt·τ/I`, `x += dt·v`, with
/// `I = 2/5·m·r²`; then the periodic wrap of `x` into the domain, and clears `f` and `τ` for
/// the force phase to accumulate into. A zero torque leaves `ω` as it is without the division
/// (contact-free runs have no torque). Records in [`DriftLeftNonFinite`] whether any drifted
/// position is NaN or infinite.
///
/// The wrap is part of this pass rather than a pass of its own: it then costs a comparison on
/// a position already in a register, where a separate pass read every position again
/// (2.1-2.7 ns per particle-step on a bed larger than the caches).
pub fn initial_integrate(
    mut particles: Query<(
        &mut Position,
        &mut Velocity,
        &mut Omega,
        &mut Force,
        &mut Torque,
        &Mass,
        &Radius,
    )>,
    clock: Res<SimClock>,
    domain: Res<Domain>,
    threads: Res<Threads>,
    mut drift: ResMut<DriftLeftNonFinite>,
) {
    let dt = clock.dt;
    let half = 0.5 * dt;
    let domain = *domain;
    let (lo, hi) = usual_bounds(&domain);
    let broken = AtomicBool::new(false);
    let kick = |(mut x, mut v, mut w, mut f, mut t, m, r): (
        Mut<Position>,
        Mut<Velocity>,
        Mut<Omega>,
        Mut<Force>,
        Mut<Torque>,
        &Mass,
        &Radius,
    )| {
        let (x, v, w) = (unmarked(&mut x), unmarked(&mut v), unmarked(&mut w));
        let (f, t) = (unmarked(&mut f), unmarked(&mut t));
        v.0 += f.0 * (half / m.0);
        // Without torque (a contact-free run) the rotation and the torque are left as they
        // are, so neither is written.
        if t.0 != DVec3::ZERO {
            w.0 += t.0 * (half / m.sphere_inertia(r.0));
            t.0 = Default::default();
        }
        x.0 += v.0 * dt;
        // One test, false for a position outside the periodic box or not finite.
        if !(x.0.cmpge(lo) & x.0.cmplt(hi)).all() {
            x.0 = unusual_drift(&domain, x.0, &broken);
        }
        f.0 = Default::default();
    };
    if !threads.parallel_pass(particles.iter().len()) {
        particles.iter_mut().for_each(kick);
    } else {
        particles
            .par_iter_mut()
            .batching_strategy(one_batch_per_thread())
            .for_each(kick);
    }
    drift.0 = broken.into_inner();
}

/// The half-open box `[lo, hi)` a drifted position usually lies in: the domain's bounds along
/// the periodic axes (where [`Domain::wrap`] keeps positions), and along the others every
/// finite value (`lo = f64::MIN` also puts `-∞` outside). A NaN compares outside any box.
fn usual_bounds(domain: &Domain) -> (DVec3, DVec3) {
    let along = |a: usize, bound: f64, open: f64| {
        if domain.periodic[a] { bound } else { open }
    };
    let lo = DVec3::from_array([0, 1, 2].map(|a| along(a, domain.lo[a], f64::MIN)));
    let hi = DVec3::from_array([0, 1, 2].map(|a| along(a, domain.hi[a], f64::INFINITY)));
    (lo, hi)
}

/// A drifted position outside [`usual_bounds`]: wrapped into the domain along its periodic
/// axes, and flagged in `broken` when it is not finite. Out of line and cold: few particles
/// cross a periodic face in a step, and the drift's pass stays small enough to be inlined into
/// the iteration.
#[cold]
#[inline(never)]
fn unusual_drift(domain: &Domain, x: DVec3, broken: &AtomicBool) -> DVec3 {
    let x = domain.wrap(x);
    if !x.is_finite() {
        broken.store(true, Ordering::Relaxed);
    }
    x
}

/// Second half kick `v += ½·dt·f/m`, `ω += ½·dt·τ/I`, then the non-finite check: when any
/// position, velocity or angular velocity is NaN or infinite the run stops with an error naming
/// the lowest such particle id and the step. The positions were checked as they drifted
/// ([`DriftLeftNonFinite`]); this pass checks the velocities it writes.
pub fn final_integrate(
    mut particles: ParamSet<(
        Query<(&mut Velocity, &mut Omega, &Force, &Torque, &Mass, &Radius)>,
        Query<(&ParticleId, &Position, &Velocity, &Omega)>,
    )>,
    clock: Res<SimClock>,
    threads: Res<Threads>,
    drift: Res<DriftLeftNonFinite>,
    mut status: ResMut<SimStatus>,
) {
    let half = 0.5 * clock.dt;
    let broken = AtomicBool::new(drift.0);
    let kick = |(mut v, mut w, f, t, m, r): (
        Mut<Velocity>,
        Mut<Omega>,
        &Force,
        &Torque,
        &Mass,
        &Radius,
    )| {
        let (v, w) = (unmarked(&mut v), unmarked(&mut w));
        v.0 += f.0 * (half / m.0);
        if t.0 != DVec3::ZERO {
            w.0 += t.0 * (half / m.sphere_inertia(r.0));
        }
        if !(v.0.is_finite() && w.0.is_finite()) {
            broken.store(true, Ordering::Relaxed);
        }
    };
    if !threads.parallel_pass(particles.p0().iter().len()) {
        particles.p0().iter_mut().for_each(kick);
    } else {
        particles
            .p0()
            .par_iter_mut()
            .batching_strategy(one_batch_per_thread())
            .for_each(kick);
    }
    if broken.into_inner() {
        report_non_finite(&particles.p1(), clock.step, &mut status);
    }
}

/// Finds the lowest id with a non-finite state and records the error.
fn report_non_finite(
    particles: &Query<(&ParticleId, &Position, &Velocity, &Omega)>,
    step: u64,
    status: &mut SimStatus,
) {
    let mut worst: Option<(u64, &'static str)> = None;
    for (id, x, v, w) in particles {
        let quantity = if !x.0.is_finite() {
            "position"
        } else if !v.0.is_finite() {
            "velocity"
        } else if !w.0.is_finite() {
            "angular velocity"
        } else {
            continue;
        };
        if worst.is_none_or(|(wid, _)| id.0 < wid) {
            worst = Some((id.0, quantity));
        }
    }
    if let Some((id, quantity)) = worst {
        status.fail(SimError::NonFinite { id, step, quantity });
    }
}
