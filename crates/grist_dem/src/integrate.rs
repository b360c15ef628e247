//! Velocity Verlet for translation and rotation of spheres (LAMMPS/LIGGGHTS `nve/sphere`),
//! the periodic wrap, and the non-finite check.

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

/// First half kick and drift: `v += ½·dt·f/m`, `ω += ½·dt·τ/I`, `x += dt·v`, with
/// `I = 2/5·m·r²`; then clears `f` and `τ` for the force phase to accumulate into. A zero
/// torque leaves `ω` as it is without the division (contact-free runs have no torque).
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
    threads: Res<Threads>,
) {
    let dt = clock.dt;
    let half = 0.5 * dt;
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
}

/// Second half kick `v += ½·dt·f/m`, `ω += ½·dt·τ/I`, then the non-finite check: when any
/// position, velocity or angular velocity is NaN or infinite the run stops with an error naming
/// the lowest such particle id and the step.
pub fn final_integrate(
    mut particles: ParamSet<(
        Query<(
            &mut Velocity,
            &mut Omega,
            &Force,
            &Torque,
            &Mass,
            &Radius,
            &Position,
        )>,
        Query<(&ParticleId, &Position, &Velocity, &Omega)>,
    )>,
    clock: Res<SimClock>,
    threads: Res<Threads>,
    mut status: ResMut<SimStatus>,
) {
    let half = 0.5 * clock.dt;
    let broken = AtomicBool::new(false);
    let kick = |(mut v, mut w, f, t, m, r, x): (
        Mut<Velocity>,
        Mut<Omega>,
        &Force,
        &Torque,
        &Mass,
        &Radius,
        &Position,
    )| {
        let (v, w) = (unmarked(&mut v), unmarked(&mut w));
        v.0 += f.0 * (half / m.0);
        if t.0 != DVec3::ZERO {
            w.0 += t.0 * (half / m.sphere_inertia(r.0));
        }
        if !(x.0.is_finite() && v.0.is_finite() && w.0.is_finite()) {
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

/// Wraps positions into the domain along its periodic axes. Serial: the pass is light and a
/// parallel region costs tens of microseconds to wake the workers.
pub fn wrap_periodic(mut particles: Query<&mut Position>, domain: Res<Domain>) {
    if !domain.periodic.iter().any(|&p| p) {
        return;
    }
    for mut x in &mut particles {
        if !domain.contains_half_open(x.0) {
            x.0 = domain.wrap(x.0);
        }
    }
}
