//! The steady-state forcing kind (`AddForceSteadyState`) and its switches.

use super::*;

/// Where `AddForceSteadyState` takes its steady state from.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub enum StateZeroDef {
    /// A `SteadyState` or `TemporalAverage` system of this scenario, by id.
    System(String),
    /// A state file written by `SaveState`, relative to the scenario's folder.
    File(String),
}

/// A switched pair of values, `No | Yes(a, b)`: `force_boundary_vf: Yes(limit, factor)`,
/// `force_density_vf: Yes(diffusivity, time)`.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
pub enum Switch2 {
    /// Off.
    #[default]
    No,
    /// On, with its two values.
    Yes(f64, f64),
}

impl Switch2 {
    /// The two values when on.
    fn values(self) -> Option<(f64, f64)> {
        match self {
            Switch2::No => None,
            Switch2::Yes(a, b) => Some((a, b)),
        }
    }
}

/// `AddForceSteadyState(id, group, region, state_0, force_vel_factor [1.0], random_walk
/// [false], interpolate [false], force_boundary_vf [No])` (`addforce/steadystate`), with the
/// optional own averaging (the reference's "minor feature"): `nevery`, `cell_size_relative` |
/// `cell_size_absolute`, `properties` [`[Vf, Vel]`], `deposition`, `cell_volume_correction`,
/// and its comparison with `state_0`: `convergence_ratios` [0.9 each], `variances` [2.0
/// each], `nconverged` [1], `window_size` [1].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AddForceSteadyStateDef {
    /// Identifier.
    pub id: String,
    /// Only particles of this group. Default: all.
    #[serde(default)]
    pub group: Option<String>,
    /// Only particles inside. Default: everywhere.
    #[serde(default)]
    pub region: Option<grist_dem::Region>,
    /// The steady state.
    pub state_0: StateZeroDef,
    /// Fraction of the velocity error removed per step, in [0, 1]. Default 1.
    #[serde(default = "one")]
    pub force_vel_factor: f64,
    /// Random walk from the stored velocity variance. Default false.
    #[serde(default)]
    pub random_walk: bool,
    /// Trilinear interpolation of the cell fields. Default false.
    #[serde(default)]
    pub interpolate: bool,
    /// The boundary force: `Yes(limit, factor)`, volume fraction limit in [0, 1] and
    /// acceleration in m/s². Default `No`.
    #[serde(default)]
    pub force_boundary_vf: Switch2,
    /// The density correction: `Yes(diffusivity, time)`, m²/s and s (Grist's addition, see
    /// the book). Default `No`.
    #[serde(default)]
    pub force_density_vf: Switch2,
    /// Own averaging interval, steps (≥ 1); the own averaging is off without it.
    #[serde(default)]
    pub nevery: Option<u64>,
    /// Own averaging cell edge as a multiple of the largest diameter.
    #[serde(default)]
    pub cell_size_relative: Option<f64>,
    /// Own averaging cell edge, m.
    #[serde(default)]
    pub cell_size_absolute: Option<f64>,
    /// What the own averaging computes. Default `[Vf, Vel]`.
    #[serde(default)]
    pub properties: Option<Vec<Property>>,
    /// `Center` (default) or `Trilinear`.
    #[serde(default)]
    pub deposition: Deposition,
    /// `Off` (default) or `ByRegion`.
    #[serde(default)]
    pub cell_volume_correction: VolumeCorrection,
    /// Per property: the pass ratio an evaluation needs, in (0, 1]. Default 0.9 each.
    #[serde(default)]
    pub convergence_ratios: Option<Vec<f64>>,
    /// Per property: the allowed deviation from `state_0`'s mean in its σ. Default 2.0 each.
    #[serde(default)]
    pub variances: Option<Vec<f64>>,
    /// Successive passing evaluations for `<id>.converged` (≥ 1). Default 1.
    #[serde(default)]
    pub nconverged: Option<u32>,
    /// Evaluations the pass ratios are averaged over (≥ 1). Default 1.
    #[serde(default)]
    pub window_size: Option<usize>,
}

impl AddForceSteadyStateDef {
    /// The own averaging, `None` without `nevery`; a problem when averaging keywords come
    /// without it.
    fn averaging(&self, at: &str, cx: &mut Context) -> Result<Option<OwnAveraging>, ()> {
        let Some(nevery) = self.nevery else {
            let stray = [
                ("cell_size_relative", self.cell_size_relative.is_some()),
                ("cell_size_absolute", self.cell_size_absolute.is_some()),
                ("properties", self.properties.is_some()),
                ("convergence_ratios", self.convergence_ratios.is_some()),
                ("variances", self.variances.is_some()),
                ("nconverged", self.nconverged.is_some()),
                ("window_size", self.window_size.is_some()),
            ];
            if let Some((key, _)) = stray.iter().find(|(_, given)| *given) {
                cx.problem(
                    format!("{at}.{key}"),
                    "belongs to the own averaging, which needs `nevery`",
                );
                return Err(());
            }
            return Ok(None);
        };
        let cell_size =
            cell_size(self.cell_size_relative, self.cell_size_absolute, at, cx).ok_or(())?;
        let properties = self
            .properties
            .clone()
            .unwrap_or(vec![Property::Vf, Property::Vel]);
        let n = properties.len();
        Ok(Some(OwnAveraging {
            nevery,
            cell_size,
            test: SteadyConfig {
                convergence_ratios: self.convergence_ratios.clone().unwrap_or(vec![0.9; n]),
                variances: self.variances.clone().unwrap_or(vec![2.0; n]),
                nconverged: self.nconverged.unwrap_or(1),
                window_size: self.window_size.unwrap_or(1),
            },
            properties,
            deposition: self.deposition,
            cell_volume_correction: self.cell_volume_correction,
        }))
    }
}

fn one() -> f64 {
    1.0
}

impl SystemKind for AddForceSteadyStateDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn phases(&self) -> &'static [StepSystems] {
        match self.nevery {
            None => &[StepSystems::PostForce],
            Some(_) => &[StepSystems::PostForce, StepSystems::Measure],
        }
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let averaging = self.averaging(at, cx).ok()?;
        let mut needed = vec![Property::Vf, Property::Vel];
        if self.random_walk {
            needed.push(Property::VelMsq);
        }
        let state_0 = match &self.state_0 {
            StateZeroDef::System(id) => {
                cx.refer_with(format!("{at}.state_0"), id, 1, needed);
                StateSource::System(id.clone())
            }
            StateZeroDef::File(path) => {
                let file = cx.base_dir.join(path);
                let state = match grist_io::state::SteadyStateFile::read(&file) {
                    Ok(s) => s,
                    Err(e) => {
                        cx.problem(format!("{at}.state_0"), e.to_string());
                        return None;
                    }
                };
                match TargetField::from_temporal(
                    &state.grid,
                    &state.layout,
                    &state.temporal,
                    self.random_walk,
                ) {
                    Ok(t) => StateSource::Field(Box::new(t)),
                    Err(p) => {
                        cx.problem(
                            format!("{at}.state_0"),
                            format!(
                                "`{}` does not average `{p}` (state_0 needs `Vf` and `Vel`, and `VelMsq` with `random_walk`)",
                                file.display()
                            ),
                        );
                        return None;
                    }
                }
            }
        };
        let group = match &self.group {
            None => None,
            Some(name) => Some(cx.existing_group(&format!("{at}.group"), name)?),
        };
        let config = AddForceConfig {
            id: self.id.clone(),
            group,
            region: self.region.clone(),
            state_0,
            force_vel_factor: self.force_vel_factor,
            random_walk: self.random_walk,
            interpolate: self.interpolate,
            boundary: self
                .force_boundary_vf
                .values()
                .map(|(limit, factor)| BoundaryForce { limit, factor }),
            averaging,
            density: self
                .force_density_vf
                .values()
                .map(|(diffusivity, time)| DensityCorrection { diffusivity, time }),
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(AddForcePlugin(config)))
    }
}
