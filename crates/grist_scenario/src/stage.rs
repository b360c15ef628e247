//! The stages of a run, executed in order.

use serde::Deserialize;

/// One stage: `Run(steps: N)`, `Run(time: T)`, `RunUntil(converged: "id", max_steps: N)`,
/// `SaveState(source: "id", path)`, `WriteParticles(path)`, `WriteRestart(path)` or
/// `SetGroup(group, region)`.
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
    /// Steps until the `SteadyState` system `converged` reports convergence, at most
    /// `max_steps` (a warning says when it never did).
    RunUntil {
        /// The `SteadyState` system's id.
        converged: String,
        /// Step limit (≥ 1).
        max_steps: u64,
    },
    /// Writes the time averages of the temporal or steady-state system `source` to a state
    /// file at `path` (relative to the output folder).
    SaveState {
        /// The system's id.
        source: String,
        /// The file.
        path: String,
    },
    /// Writes every particle to a CSV file at `path` (relative to the output folder) in the
    /// format `FromFile` reads, so that another scenario can start from this bed.
    WriteParticles {
        /// The file.
        path: String,
    },
    /// Writes a restart file at `path` (relative to the output folder): the whole state and
    /// the position in the stages, for `grist resume`.
    WriteRestart {
        /// The file.
        path: String,
    },
    /// Puts every particle inside `region` into `group` (LIGGGHTS `group ID region` with
    /// `set group`): colours a bed before a mixing run.
    SetGroup {
        /// The group's name (created if no insertion names it).
        group: String,
        /// Where.
        region: grist_core::Region,
    },
}

/// A stage with its quantities resolved and checked.
#[derive(Clone, Debug, PartialEq)]
pub enum Resolved {
    /// Advance this many steps.
    Run(u64),
    /// Advance until `<system>.converged` is 1, at most `max_steps`.
    RunUntil {
        /// The steady-state system.
        system: String,
        /// Step limit.
        max_steps: u64,
    },
    /// Save the time averages of `source` to `path`.
    SaveState {
        /// The averaging system.
        source: String,
        /// The file.
        path: std::path::PathBuf,
    },
    /// Write the particles to the CSV file `path`.
    WriteParticles(std::path::PathBuf),
    /// Write a restart file at `path`.
    WriteRestart(std::path::PathBuf),
    /// Put the particles inside `region` into the group named `group`.
    SetGroup {
        /// The group's name.
        group: String,
        /// Where.
        region: grist_core::Region,
    },
}

impl Stage {
    /// Resolves the stage for timestep `dt`; the error is `(keyword, message)`.
    pub fn resolve(
        &self,
        dt: f64,
        out_dir: &std::path::Path,
    ) -> Result<Resolved, (&'static str, String)> {
        match *self {
            Stage::RunUntil {
                ref converged,
                max_steps,
            } => {
                if max_steps == 0 {
                    return Err(("max_steps", "must be >= 1".into()));
                }
                Ok(Resolved::RunUntil {
                    system: converged.clone(),
                    max_steps,
                })
            }
            Stage::SaveState {
                ref source,
                ref path,
            } => Ok(Resolved::SaveState {
                source: source.clone(),
                path: inside(out_dir, path)?,
            }),
            Stage::WriteParticles { ref path } => {
                Ok(Resolved::WriteParticles(inside(out_dir, path)?))
            }
            Stage::WriteRestart { ref path } => Ok(Resolved::WriteRestart(inside(out_dir, path)?)),
            Stage::SetGroup {
                ref group,
                ref region,
            } => {
                if group.is_empty() || group == "all" {
                    return Err(("group", "name a group other than \"all\"".into()));
                }
                Ok(Resolved::SetGroup {
                    group: group.clone(),
                    region: region.clone(),
                })
            }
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
}

/// `path` below `out_dir`: refused unless relative and free of `..`.
pub(crate) fn inside(
    out_dir: &std::path::Path,
    path: &str,
) -> Result<std::path::PathBuf, (&'static str, String)> {
    let p = std::path::Path::new(path);
    if path.is_empty()
        || p.is_absolute()
        || p.components()
            .any(|c| matches!(c, std::path::Component::ParentDir))
    {
        return Err((
            "path",
            format!("must be a relative path inside the output folder, got `{path}`"),
        ));
    }
    Ok(out_dir.join(p))
}
