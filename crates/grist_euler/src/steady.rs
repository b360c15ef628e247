//! Steady-state detection on a temporal average (SPEC section 4).
//!
//! Choice (SPEC leaves the test to be reconstructed): a cell passes for property `q` when
//! every component of its current value lies within `k·σ` of its running mean *before* this
//! sample, with `σ² = ½·⟨(q_n − q_{n−1})²⟩` the half mean squared successive difference,
//! averaged with the same weights as the mean. This is the steady-state test of Cao and
//! Rhinehart (1995): for stationary fluctuations `σ` is their standard deviation and a cell
//! passes with the probability that a normal deviate lies within `±k`, while any trend (a
//! ramp, a drift) leaves `σ` small and moves the value away from the lagging mean, so it fails.
//! Samples closer than the fluctuations' correlation time give a smaller `σ`: sample less
//! often (`nevery`) or raise `k` (see `display_proposed_values`). No evaluation succeeds
//! before the average has filled its memory (`1/w` samples).

use std::collections::VecDeque;

use grist_core::SimError;

use crate::{property::Layout, temporal::Temporal};

/// The convergence keywords.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SteadyConfig {
    /// Per property: the pass ratio an evaluation needs, in (0, 1].
    pub convergence_ratios: Vec<f64>,
    /// Per property: `k`, the allowed deviation in units of the fluctuation σ (> 0).
    pub variances: Vec<f64>,
    /// Successive successful evaluations needed to be converged (≥ 1).
    pub nconverged: u32,
    /// Evaluations the pass ratios are averaged over (≥ 1).
    pub window_size: usize,
}

/// The counting of successful evaluations from per-property pass ratios, shared by the
/// steady-state detection and the forcing's comparison with its `state_0`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Convergence {
    /// Pass ratios of the last `window_size` evaluations, per property.
    pub window: VecDeque<Vec<f64>>,
    /// Successive successful evaluations.
    pub successes: u32,
    /// Whether the last evaluation left the system converged.
    pub converged: bool,
    /// Per property: the window-averaged pass ratio.
    pub ratios: Vec<f64>,
}

impl Convergence {
    /// The counting for `properties` properties, before any evaluation.
    pub fn new(properties: usize) -> Self {
        Self {
            ratios: vec![0.0; properties],
            ..Self::default()
        }
    }

    /// Adds one evaluation's pass ratios: it succeeds when `allowed` and every
    /// window-averaged ratio meets its `convergence_ratios` target; a failure resets the count.
    pub fn update(&mut self, ratios: Vec<f64>, config: &SteadyConfig, allowed: bool) {
        self.window.push_back(ratios);
        while self.window.len() > config.window_size {
            self.window.pop_front();
        }
        let n = self.window.len() as f64;
        for (pi, r) in self.ratios.iter_mut().enumerate() {
            *r = self.window.iter().map(|w| w[pi]).sum::<f64>() / n;
        }
        let success = allowed
            && self
                .ratios
                .iter()
                .zip(&config.convergence_ratios)
                .all(|(r, t)| r >= t);
        self.successes = if success { self.successes + 1 } else { 0 };
        self.converged = self.successes >= config.nconverged;
    }
}

/// The state of the detection.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Steady {
    /// The keywords.
    pub config: SteadyConfig,
    /// Per cell and component: the previous sample (`NaN` before the first, or when the cell
    /// had no mass for a mass-weighted property).
    pub previous: Vec<f64>,
    /// Per cell and component: the weighted mean of `½·(q_n − q_{n−1})²`.
    pub half_msd: Vec<f64>,
    /// Per cell and component: differences averaged so far.
    pub differences: Vec<u32>,
    /// The pass ratios and the converged flag.
    pub convergence: Convergence,
    /// Per property: the `k` at which the last evaluation's ratio would meet its target.
    pub proposed: Vec<f64>,
    #[serde(skip)]
    needed: Vec<f64>,
}

impl SteadyConfig {
    /// Checks the keywords for `properties` properties; errors name `<at>.<keyword>`.
    pub fn validate(&self, at: &str, properties: usize) -> Result<(), SimError> {
        for (key, list) in [
            ("convergence_ratios", &self.convergence_ratios),
            ("variances", &self.variances),
        ] {
            if list.len() != properties {
                return Err(SimError::config(
                    format!("{at}.{key}"),
                    format!(
                        "needs one value per property ({properties}), got {}",
                        list.len()
                    ),
                ));
            }
        }
        if let Some(r) = self
            .convergence_ratios
            .iter()
            .find(|r| !(**r > 0.0 && **r <= 1.0))
        {
            return Err(SimError::config(
                format!("{at}.convergence_ratios"),
                format!("each must be in (0, 1], got {r}"),
            ));
        }
        if let Some(k) = self
            .variances
            .iter()
            .find(|k| !(k.is_finite() && **k > 0.0))
        {
            return Err(SimError::config(
                format!("{at}.variances"),
                format!("each must be > 0 (a multiple of σ), got {k}"),
            ));
        }
        if self.nconverged == 0 {
            return Err(SimError::config(format!("{at}.nconverged"), "must be >= 1"));
        }
        if self.window_size == 0 {
            return Err(SimError::config(
                format!("{at}.window_size"),
                "must be >= 1",
            ));
        }
        Ok(())
    }
}

impl Default for SteadyConfig {
    fn default() -> Self {
        Self {
            convergence_ratios: Vec::new(),
            variances: Vec::new(),
            nconverged: 1,
            window_size: 1,
        }
    }
}

impl Steady {
    /// Detection for `cells` cells of `layout`.
    pub fn new(cells: usize, layout: &Layout, config: SteadyConfig) -> Self {
        let n = cells * layout.width;
        let props = layout.properties.len();
        Self {
            config,
            previous: vec![f64::NAN; n],
            half_msd: vec![0.0; n],
            differences: vec![0; n],
            convergence: Convergence::new(props),
            proposed: vec![f64::NAN; props],
            needed: Vec::new(),
        }
    }

    /// Tests the current sample (`current` rows, cell `mass`, and the mass of the windows
    /// that ended per cell for a windowed property) against `temporal` *before* the sample is
    /// added to it; updates the pass ratios and the converged flag.
    pub fn check(
        &mut self,
        layout: &Layout,
        temporal: &Temporal,
        current: &[f64],
        mass: &[f64],
        window_mass: &[f64],
    ) {
        let w = layout.width;
        let mut ratios = Vec::with_capacity(layout.properties.len());
        for (pi, (p, &o)) in layout.properties.iter().zip(&layout.offsets).enumerate() {
            let k_allowed = self.config.variances[pi];
            let (mut tested, mut passed) = (0usize, 0usize);
            self.needed.clear();
            for (c, &cell_mass) in mass.iter().enumerate() {
                let m = if p.windowed() {
                    window_mass.get(c).copied().unwrap_or(0.0)
                } else {
                    cell_mass
                };
                let has_value = !p.mass_weighted() || m > 0.0;
                let seen = temporal.weight(c, o) > 0.0 || !p.mass_weighted();
                let mut need: f64 = 0.0;
                let mut testable = has_value && seen && temporal.samples >= 2;
                for a in 0..p.components() {
                    let i = c * w + o + a;
                    testable &= self.differences[i] >= 1;
                    if testable {
                        let sigma = self.half_msd[i].sqrt();
                        let dev = (current[i] - temporal.mean(c, o + a)).abs();
                        need = need.max(if dev == 0.0 { 0.0 } else { dev / sigma });
                    }
                }
                if testable {
                    tested += 1;
                    passed += (need <= k_allowed) as usize;
                    self.needed.push(need);
                }
                // The successive difference enters after the test (it is this sample's).
                for a in 0..p.components() {
                    let i = c * w + o + a;
                    let q = if has_value { current[i] } else { f64::NAN };
                    let prev = self.previous[i];
                    if q.is_finite() && prev.is_finite() {
                        let d = q - prev;
                        let n = self.differences[i] + 1;
                        let wd = temporal.weighting_factor.max(1.0 / n as f64);
                        self.half_msd[i] += wd * (0.5 * d * d - self.half_msd[i]);
                        self.differences[i] = n;
                    }
                    self.previous[i] = q;
                }
            }
            ratios.push(if tested > 0 {
                passed as f64 / tested as f64
            } else {
                0.0
            });
            self.proposed[pi] = if self.needed.is_empty() {
                f64::NAN
            } else {
                self.needed.sort_by(f64::total_cmp);
                let target = self.config.convergence_ratios[pi];
                let at = ((target * self.needed.len() as f64).ceil() as usize)
                    .clamp(1, self.needed.len());
                self.needed[at - 1]
            };
        }
        // No success before the average has filled its memory (1/w samples, this one
        // included): an average of a few samples of a slow start is not a steady state.
        let filled = (temporal.samples + 1) as f64 * temporal.weighting_factor >= 1.0 - 1e-12;
        self.convergence.update(ratios, &self.config, filled);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::property::Property;
    use grist_core::{CounterRng, RngStream};
    use rand_distr::{Distribution, StandardNormal};

    fn run(
        signal: impl Fn(usize, usize, &mut CounterRng) -> f64,
        evaluations: usize,
    ) -> Option<usize> {
        let cells = 200;
        let layout = Layout::new(&[Property::Vf]).unwrap();
        let mut t = Temporal::new(cells, &layout, &[false], 0.01);
        let mut s = Steady::new(
            cells,
            &layout,
            SteadyConfig {
                convergence_ratios: vec![0.9],
                variances: vec![2.0],
                nconverged: 10,
                window_size: 5,
            },
        );
        let mass = vec![1.0; cells];
        for n in 0..evaluations {
            let cur: Vec<f64> = (0..cells)
                .map(|c| {
                    let mut rng = CounterRng::new(1, c as u64, n as u64, RngStream::RandomWalk);
                    signal(n, c, &mut rng)
                })
                .collect();
            s.check(&layout, &t, &cur, &mass, &[]);
            t.add(&cur, &mass, &[]);
            if s.convergence.converged {
                return Some(n + 1);
            }
        }
        None
    }

    #[test]
    fn stationary_noise_converges_after_the_expected_checks() {
        let noise = |_n: usize, c: usize, rng: &mut CounterRng| {
            let z: f64 = StandardNormal.sample(rng);
            0.3 + 0.001 * c as f64 + 0.02 * z
        };
        let at = run(noise, 500).expect("stationary noise must converge");
        // The first success comes when the average has filled its memory (1/w = 100 samples;
        // the pass ratio, about 0.95 for k = 2, is above 0.9 long before), then
        // nconverged = 10 successive successes: converged at evaluation 100 + 10 - 1.
        println!("stationary noise converged after {at} evaluations");
        assert_eq!(at, 109, "converged after {at} evaluations");
    }

    #[test]
    fn a_ramp_never_converges() {
        // Drifts of 0.5 σ and 0.05 σ per evaluation (σ = 0.002); a drift of 0.01 σ is
        // indistinguishable from noise over the ~20 evaluations convergence takes.
        for slope in [1e-3, 1e-4] {
            let ramp = move |n: usize, c: usize, rng: &mut CounterRng| {
                let z: f64 = StandardNormal.sample(rng);
                0.3 + slope * n as f64 + 0.001 * c as f64 + 0.002 * z
            };
            assert_eq!(run(ramp, 3000), None, "slope {slope}");
        }
    }
}
