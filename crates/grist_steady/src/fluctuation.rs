//! The Ornstein–Uhlenbeck fluctuation of a particle's velocity about the mean flow, advanced
//! over a timestep with its exact discretisation, velocity and displacement together.
//!
//! Each component of the fluctuation `v'` obeys `dv' = −v'/τ dt + √(2σ²/τ) dW`: stationary
//! variance `σ²`, autocorrelation `σ² e^{−|t|/τ}`, self-diffusivity `D = σ²τ`. Over a step
//! `dt`, with `μ = e^{−dt/τ}`, the pair (new velocity, displacement `ΔX = ∫ v' dt`) given the
//! old velocity `v'` is Gaussian (Gillespie 1996, *Phys. Rev. E* 54, 2084):
//!
//! - `v'_new = μ v' + σ_v n₁`, `σ_v² = σ² (1 − μ²)`;
//! - `ΔX = τ (1 − μ) v' + (c / σ_v) n₁ + √(σ_X² − c²/σ_v²) n₂`, with
//!   `σ_X² = σ²τ² [2 dt/τ − (1 − μ)(3 − μ)]` and `c = Cov(ΔX, v'_new) = σ²τ (1 − μ)²`,
//!
//! for independent standard normal `n₁`, `n₂`. Both are exact for any `dt`: the mean square
//! displacement is `2σ²τ [t − τ (1 − e^{−t/τ})]` whether `dt` is a twentieth of `τ` or five
//! times it, so a walk built on it mixes at a rate that does not depend on the time step. For
//! `dt ≫ τ` it is a Brownian displacement of variance `2 D dt` per step.

use glam::DVec3;

/// One timestep of the fluctuation for given `σ`, `τ` and `dt` per component: the
/// coefficients of the exact update, computed once and applied to every particle that shares
/// them (a cell's particles).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OuStep {
    /// `μ = e^{−dt/τ}`.
    decay: DVec3,
    /// `σ_v`, m/s.
    kick: DVec3,
    /// `τ (1 − μ)`, s.
    carry: DVec3,
    /// `c / σ_v`, m.
    shared: DVec3,
    /// `√(σ_X² − c²/σ_v²)`, m.
    own: DVec3,
}

impl OuStep {
    /// The step `dt` (s) of a fluctuation of standard deviation `sigma` (m/s) and correlation
    /// time `tau` (s) per component. A component with `σ = 0` or `τ = 0` does not fluctuate.
    pub fn new(sigma: DVec3, tau: DVec3, dt: f64) -> Self {
        let mut s = Self {
            decay: DVec3::ZERO,
            kick: DVec3::ZERO,
            carry: DVec3::ZERO,
            shared: DVec3::ZERO,
            own: DVec3::ZERO,
        };
        for a in 0..3 {
            let (sigma, tau) = (sigma[a], tau[a]);
            if !(sigma > 0.0 && tau > 0.0 && sigma.is_finite() && tau.is_finite()) {
                continue;
            }
            let x = dt / tau;
            let one_minus_mu = -(-x).exp_m1();
            let mu = 1.0 - one_minus_mu;
            let var_v = sigma * sigma * one_minus_mu * (1.0 + mu);
            let var_x = sigma * sigma * tau * tau * displacement_shape(x);
            let cov = sigma * sigma * tau * one_minus_mu * one_minus_mu;
            s.decay[a] = mu;
            s.kick[a] = var_v.sqrt();
            s.carry[a] = tau * one_minus_mu;
            if var_v > 0.0 {
                s.shared[a] = cov / var_v.sqrt();
                s.own[a] = (var_x - cov * cov / var_v).max(0.0).sqrt();
            } else {
                s.own[a] = var_x.max(0.0).sqrt();
            }
        }
        s
    }

    /// The step of the normalised fluctuation `η = v'/σ` for the fluctuation of `sigma` (m/s)
    /// and `tau` (s): `η`'s update is the unit-`σ` one and the displacement's coefficients are
    /// scaled by `sigma`, so that [`OuStep::advance`] gives the new `η` and the displacement in
    /// metres. A component where `σ·τ` is not positive keeps `η` (`μ = 1`, no kick) and does
    /// not move.
    pub fn normalised(sigma: DVec3, tau: DVec3, dt: f64) -> Self {
        let unit = Self::new(DVec3::ONE, tau, dt);
        let on = (sigma * tau).cmpgt(DVec3::ZERO) & sigma.is_finite_mask() & tau.is_finite_mask();
        let scaled = |c: DVec3| DVec3::select(on, c * sigma, DVec3::ZERO);
        Self {
            decay: DVec3::select(on, unit.decay, DVec3::ONE),
            kick: DVec3::select(on, unit.kick, DVec3::ZERO),
            carry: scaled(unit.carry),
            shared: scaled(unit.shared),
            own: scaled(unit.own),
        }
    }

    /// The fluctuation at the end of the step and the displacement over it (m), from the
    /// fluctuation `v` (m/s) at its start and two independent standard normal vectors.
    #[inline]
    pub fn advance(&self, v: DVec3, n1: DVec3, n2: DVec3) -> (DVec3, DVec3) {
        let v_new = self.decay * v + self.kick * n1;
        let dx = self.carry * v + self.shared * n1 + self.own * n2;
        (v_new, dx)
    }
}

/// `2x − (1 − e^{−x})(3 − e^{−x})`: the conditional displacement variance over `σ²τ²` after
/// a time `x·τ`. Below `x = 1e-4` its series `(2/3)x³ − x⁴/2`, where the closed form loses
/// its digits to cancellation.
fn displacement_shape(x: f64) -> f64 {
    if x < 1e-4 {
        return x * x * x * (2.0 / 3.0 - 0.5 * x);
    }
    let a = -(-x).exp_m1();
    2.0 * (x - a) - a * a
}

/// The mean square displacement per component after a time `t` (s) of a stationary
/// fluctuation with `σ` (m/s) and `τ` (s): `2σ²τ [t − τ (1 − e^{−t/τ})]`, m².
pub fn mean_square_displacement(sigma: f64, tau: f64, t: f64) -> f64 {
    2.0 * sigma * sigma * tau * (t + tau * (-t / tau).exp_m1())
}

#[cfg(test)]
mod tests {
    use super::*;
    use grist_core::{CounterRng, RngStream};
    use rand_distr::{Distribution, StandardNormal};

    fn normal3(rng: &mut CounterRng) -> DVec3 {
        DVec3::new(
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
        )
    }

    /// 10,000 free particles from the stationary state, no mean flow: the mean square
    /// displacement follows the analytic curve within 3 % at `dt = τ/20`, `τ` and `5τ`, and
    /// the velocity variance stays `σ²`.
    #[test]
    fn the_walk_follows_the_analytic_curve_at_any_timestep() {
        let (sigma, tau, n) = (0.05, 2e-3, 10_000u64);
        for dt in [tau / 20.0, tau, 5.0 * tau] {
            let step = OuStep::new(DVec3::splat(sigma), DVec3::splat(tau), dt);
            let mut v: Vec<DVec3> = (0..n)
                .map(|id| sigma * normal3(&mut CounterRng::new(1, id, 0, RngStream::RandomWalk)))
                .collect();
            let mut x = vec![DVec3::ZERO; n as usize];
            let steps = (20.0 * tau / dt).round() as u64;
            for k in 1..=steps {
                for (id, (v, x)) in v.iter_mut().zip(&mut x).enumerate() {
                    let mut rng = CounterRng::new(1, id as u64, k, RngStream::RandomWalk);
                    let (n1, n2) = (normal3(&mut rng), normal3(&mut rng));
                    let (v_new, dx) = step.advance(*v, n1, n2);
                    *v = v_new;
                    *x += dx;
                }
                let t = k as f64 * dt;
                if k % (steps / 4).max(1) == 0 || k == steps {
                    let msd = x.iter().map(|x| x.length_squared()).sum::<f64>() / (3 * n) as f64;
                    let exact = mean_square_displacement(sigma, tau, t);
                    assert!(
                        (msd / exact - 1.0).abs() < 0.03,
                        "dt = {dt:e}, t = {t:e}: msd {msd:e} against {exact:e}"
                    );
                    let var = v.iter().map(|v| v.length_squared()).sum::<f64>() / (3 * n) as f64;
                    assert!(
                        (var / (sigma * sigma) - 1.0).abs() < 0.03,
                        "dt = {dt:e}: variance {var:e}"
                    );
                }
            }
        }
    }

    /// For `dt ≫ τ` the step is a Brownian displacement of variance `2σ²τ·dt` (less the
    /// constant `2σ²τ²` of the start), and the small-`dt` series joins the closed form.
    #[test]
    fn limits_of_the_step() {
        let (sigma, tau) = (0.1, 1e-3);
        let step = OuStep::new(DVec3::splat(sigma), DVec3::splat(tau), 1.0);
        let var_x = step.own.x.powi(2) + step.shared.x.powi(2);
        let brownian = 2.0 * sigma * sigma * tau * (1.0 - 1.5 * tau);
        assert!(
            (var_x / brownian - 1.0).abs() < 1e-9,
            "{var_x} vs {brownian}"
        );
        let (below, above) = (
            displacement_shape(0.99999e-4),
            displacement_shape(1.00001e-4),
        );
        assert!((below / above - 1.0).abs() < 1e-4, "{below} vs {above}");
        let none = OuStep::new(DVec3::new(0.0, 0.1, 0.1), DVec3::new(1e-3, 0.0, 1e-3), 1e-3);
        let (v, dx) = none.advance(DVec3::ONE, DVec3::ONE, DVec3::ONE);
        assert_eq!((v.x, v.y, dx.x, dx.y), (0.0, 0.0, 0.0, 0.0));
    }
}
