//! The stages of a run, executed in order.

use serde::Deserialize;

/// One stage: `Run(steps: N)` or `Run(time: T)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum Stage {
    /// Advances a number of steps, or a simulated time (s; rounded to whole steps). Exactly
    /// one of the two.
    Run {
        /// Steps (≥ 1).
        #[serde(default)]
        steps: Option<u64>,
        /// Simulated time, s (> 0).
        #[serde(default)]
        time: Option<f64>,
    },
}

/// A stage with its quantities resolved and checked.
#[derive(Clone, Debug, PartialEq)]
pub enum Resolved {
    /// Advance this many steps.
    Run(u64),
}

impl Stage {
    /// Resolves the stage for timestep `dt`; the error is `(keyword, message)`.
    pub fn resolve(&self, dt: f64) -> Result<Resolved, (&'static str, String)> {
        match *self {
            Stage::Run {
                steps: Some(n),
                time: None,
            } => {
                if n == 0 {
                    Err(("steps", "must be >= 1".into()))
                } else {
                    Ok(Resolved::Run(n))
                }
            }
            Stage::Run {
                steps: None,
                time: Some(t),
            } => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(("time", format!("must be > 0 s, got {t}")));
                }
                let n = (t / dt * (1.0 - 1e-12)).ceil();
                if n > 1e15 {
                    return Err(("time", format!("{t} s is more than 1e15 steps of {dt} s")));
                }
                Ok(Resolved::Run(n.max(1.0) as u64))
            }
            Stage::Run { .. } => Err((
                "steps",
                "give exactly one of `steps` (a count) or `time` (seconds)".into(),
            )),
        }
    }

    /// The keyword (`Run`).
    pub fn kind(&self) -> &'static str {
        match self {
            Stage::Run { .. } => "Run",
        }
    }
}
