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

/// `random_walk`: `false` (none), `true` (the reference's walk, a fresh fluctuation every
/// step, `White` by name) or `Correlated` (an Ornstein–Uhlenbeck fluctuation per particle from
/// the sampled `Diffusivity`, whose mixing does not depend on the time step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RandomWalkDef(pub RandomWalk);

impl<'de> Deserialize<'de> for RandomWalkDef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = RandomWalkDef;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("`true`, `false`, `White` or `Correlated`")
            }
            fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<Self::Value, E> {
                Ok(RandomWalkDef(if b {
                    RandomWalk::White
                } else {
                    RandomWalk::Off
                }))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                match v {
                    "true" => self.visit_bool(true),
                    "false" => self.visit_bool(false),
                    "White" => Ok(RandomWalkDef(RandomWalk::White)),
                    "Correlated" => Ok(RandomWalkDef(RandomWalk::Correlated)),
                    "Off" => Ok(RandomWalkDef(RandomWalk::Off)),
                    _ => Err(E::custom(format!(
                        "Expected `true`, `false`, `White` or `Correlated` but found `{v}`"
                    ))),
                }
            }
            fn visit_enum<A: serde::de::EnumAccess<'de>>(
                self,
                a: A,
            ) -> Result<Self::Value, A::Error> {
                use serde::de::VariantAccess;
                let (name, rest): (String, _) = a.variant()?;
                rest.unit_variant()?;
                self.visit_str(&name)
            }
        }
        // An identifier: RON reads `true` and `false` as identifiers here too, and a unit
        // variant's name would be lost to `deserialize_any`.
        d.deserialize_identifier(Visitor)
    }
}

/// `AddForceSteadyState(id, group, region, state_0, force_vel_factor [1.0], random_walk
/// [false], interpolate [false], force_boundary_vf [No])` (`addforce/steadystate`), with the
/// optional own averaging (the reference's "minor feature"): `nevery`, `cell_size_relative` |
/// `cell_size_absolute`, `properties` [`[Vf, Vel]`], `deposition`, `cell_volume_correction`,
/// and its comparison with `state_0`: `convergence_ratios` [0.9 each], `variances` [2.0
/// each], `nconverged` \[1\], `window_size` \[1\].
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
    pub region: Option<grist_core::Region>,
    /// The steady state.
    pub state_0: StateZeroDef,
    /// Fraction of the velocity error removed per step, in [0, 1]. Default 1.
    #[serde(default = "one")]
    pub force_vel_factor: f64,
    /// The random walk: `false` (default), `true` (a fresh fluctuation every step, from the
    /// velocity variance; its diffusivity is `σ²·dt/2`) or `Correlated` (a fluctuation per
    /// particle with the sampled `σ` and `τ = D/σ²`; needs `Diffusivity` in `state_0`).
    #[serde(default)]
    pub random_walk: RandomWalkDef,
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

/// What `state_0` must average, as error messages say it.
pub(crate) const NEEDS: &str = "state_0 needs `Vf` and `Vel`, `VelMsq` with `random_walk`, and `Diffusivity` with `random_walk: Correlated`";

impl SystemKind for AddForceSteadyStateDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let averaging = self.averaging(at, cx).ok()?;
        let walk = self.random_walk.0;
        let mut needed = vec![Property::Vf, Property::Vel];
        if walk.needs_variance() {
            needed.push(Property::VelMsq);
        }
        if walk.needs_diffusivity() {
            needed.push(Property::Diffusivity);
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
                match TargetField::from_temporal(&state.grid, &state.layout, &state.temporal, walk)
                {
                    Ok(t) => StateSource::Field(Box::new(t)),
                    Err(p) => {
                        cx.problem(
                            format!("{at}.state_0"),
                            format!("`{}` does not average `{p}` ({NEEDS})", file.display()),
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
            random_walk: walk,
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
