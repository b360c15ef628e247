//! Radius distributions of inserted particles.

use grist_core::{CounterRng, SimError};
use rand_distr::{Distribution, Normal};

/// How the radii of inserted particles are drawn (m).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RadiusDistribution {
    /// Every particle has radius `r`.
    Constant(f64),
    /// Uniform in `[lo, hi]`.
    Uniform(f64, f64),
    /// Normal with `mean` and standard deviation `sd`, redrawn until inside `[lo, hi]`.
    Normal {
        /// Mean, m.
        mean: f64,
        /// Standard deviation, m.
        sd: f64,
        /// Smallest radius, m.
        lo: f64,
        /// Largest radius, m.
        hi: f64,
    },
    /// A discrete list of `(radius, weight)`; weights need not sum to one.
    Discrete(Vec<(f64, f64)>),
}

impl RadiusDistribution {
    /// Draws one radius.
    pub fn sample(&self, rng: &mut CounterRng) -> f64 {
        match self {
            RadiusDistribution::Constant(r) => *r,
            RadiusDistribution::Uniform(lo, hi) => lo + (hi - lo) * rng.uniform(),
            RadiusDistribution::Normal { mean, sd, lo, hi } => {
                if *sd == 0.0 {
                    return mean.clamp(*lo, *hi);
                }
                let normal = Normal::new(*mean, *sd)
                    .unwrap_or_else(|_| Normal::new(*mean, 0.0).expect("sd 0"));
                for _ in 0..1000 {
                    let r = normal.sample(rng);
                    if (*lo..=*hi).contains(&r) {
                        return r;
                    }
                }
                mean.clamp(*lo, *hi)
            }
            RadiusDistribution::Discrete(list) => {
                let total: f64 = list.iter().map(|p| p.1).sum();
                let mut u = rng.uniform() * total;
                for &(r, w) in list {
                    if u < w {
                        return r;
                    }
                    u -= w;
                }
                list.last().map_or(0.0, |p| p.0)
            }
        }
    }

    /// Smallest possible radius, m.
    pub fn min(&self) -> f64 {
        match self {
            RadiusDistribution::Constant(r) => *r,
            RadiusDistribution::Uniform(lo, _) => *lo,
            RadiusDistribution::Normal { lo, .. } => *lo,
            RadiusDistribution::Discrete(list) => {
                list.iter().map(|p| p.0).fold(f64::INFINITY, f64::min)
            }
        }
    }

    /// Largest possible radius, m.
    pub fn max(&self) -> f64 {
        match self {
            RadiusDistribution::Constant(r) => *r,
            RadiusDistribution::Uniform(_, hi) => *hi,
            RadiusDistribution::Normal { hi, .. } => *hi,
            RadiusDistribution::Discrete(list) => list.iter().map(|p| p.0).fold(0.0, f64::max),
        }
    }

    /// Mean sphere volume `4/3·π·E[r³]`, m³ (the normal case ignores the clipping).
    pub fn mean_volume(&self) -> f64 {
        let r3 = match self {
            RadiusDistribution::Constant(r) => r.powi(3),
            RadiusDistribution::Uniform(lo, hi) if hi > lo => {
                (hi.powi(4) - lo.powi(4)) / (4.0 * (hi - lo))
            }
            RadiusDistribution::Uniform(lo, _) => lo.powi(3),
            RadiusDistribution::Normal { mean, sd, lo, hi } => {
                (mean.powi(3) + 3.0 * mean * sd * sd).clamp(lo.powi(3), hi.powi(3))
            }
            RadiusDistribution::Discrete(list) => {
                let total: f64 = list.iter().map(|p| p.1).sum();
                list.iter().map(|&(r, w)| w * r.powi(3)).sum::<f64>() / total
            }
        };
        4.0 / 3.0 * std::f64::consts::PI * r3
    }

    /// Checks the parameters; errors name `field`.
    pub fn validate(&self, field: &str) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::config(field, m));
        match self {
            RadiusDistribution::Constant(r) if !(r.is_finite() && *r > 0.0) => {
                bad(format!("radius must be > 0 m, got {r}"))
            }
            RadiusDistribution::Uniform(lo, hi)
                if !(lo.is_finite() && hi.is_finite() && *lo > 0.0 && hi >= lo) =>
            {
                bad(format!(
                    "Uniform(lo, hi) needs 0 < lo <= hi, got ({lo}, {hi})"
                ))
            }
            RadiusDistribution::Normal { mean, sd, lo, hi }
                if !(mean.is_finite()
                    && sd.is_finite()
                    && *sd >= 0.0
                    && *lo > 0.0
                    && hi >= lo
                    && hi.is_finite()) =>
            {
                bad(format!(
                    "Normal needs sd >= 0 and 0 < lo <= hi, got mean {mean}, sd {sd}, lo {lo}, hi {hi}"
                ))
            }
            RadiusDistribution::Discrete(list)
                if list.is_empty()
                    || list.iter().any(|&(r, w)| {
                        !(r.is_finite() && r > 0.0 && w.is_finite() && w >= 0.0)
                    })
                    || list.iter().map(|p| p.1).sum::<f64>() <= 0.0 =>
            {
                bad("Discrete needs radii > 0 and weights >= 0 with a positive sum".into())
            }
            _ => Ok(()),
        }
    }
}
