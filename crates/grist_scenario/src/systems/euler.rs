//! The averaging system kinds (`EulerAverage`, `TemporalAverage`, `SteadyState`) and their
//! Euler dump (`DumpEuler`).

use super::*;

/// Defines a keyword struct with the Euler keywords shared by the averaging kinds
/// (`id, nevery, cell_size_relative | cell_size_absolute, region, properties, deposition,
/// cell_volume_correction, diffusivity_window, diffusivity_reference`) plus the kind's own.
macro_rules! euler_keywords {
    ($(#[$doc:meta])* $name:ident { $($(#[$fdoc:meta])* $field:ident: $ty:ty $(= $default:literal)?),* $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Debug, Deserialize, PartialEq)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            /// Identifier (names the output and the global scalars `<id>.<name>`).
            pub id: String,
            /// Interval, steps (≥ 1).
            pub nevery: u64,
            /// Cell edge as a multiple of the largest particle diameter (exactly one of the two
            /// cell sizes).
            #[serde(default)]
            pub cell_size_relative: Option<f64>,
            /// Cell edge, m.
            #[serde(default)]
            pub cell_size_absolute: Option<f64>,
            /// Only particles inside count; the grid covers its bounding box. Default: the
            /// domain.
            #[serde(default)]
            pub region: Option<grist_core::Region>,
            /// What to compute.
            pub properties: Vec<Property>,
            /// `Center` (default) or `Trilinear`.
            #[serde(default)]
            pub deposition: Deposition,
            /// `Off` (default) or `ByRegion`.
            #[serde(default)]
            pub cell_volume_correction: VolumeCorrection,
            /// `Diffusivity`: the window over which each particle's displacement relative
            /// to the mean flow is followed, s. Default 20 evaluations (`20 × nevery × dt`).
            #[serde(default)]
            pub diffusivity_window: Option<f64>,
            /// `Diffusivity`: `MeanFlow` (default, Taylor's self-diffusivity) or `Neighbours`
            /// (against the instantaneous mean velocity of the other particles in the cell).
            #[serde(default)]
            pub diffusivity_reference: Option<grist_euler::diffusivity::DiffusivityReference>,
            $($(#[$fdoc])* $(#[serde(default = $default)])? pub $field: $ty,)*
        }

        impl $name {
            fn base(&self, at: &str, cx: &mut Context) -> Option<EulerConfig> {
                let cell_size = cell_size(self.cell_size_relative, self.cell_size_absolute, at, cx)?;
                Some(EulerConfig {
                    id: self.id.clone(),
                    nevery: self.nevery,
                    cell_size,
                    region: self.region.clone(),
                    properties: self.properties.clone(),
                    deposition: self.deposition,
                    cell_volume_correction: self.cell_volume_correction,
                    temporal: None,
                    steady: None,
                    display_proposed_values: false,
                    diffusivity_window: self.diffusivity_window,
                    diffusivity_reference: self.diffusivity_reference,
                })
            }
        }
    };
}

euler_keywords! {
    /// `EulerAverage(...)` (`ave/euler/custom`): cell averages every `nevery` steps.
    EulerAverageDef {}
}

euler_keywords! {
    /// `TemporalAverage(..., weighting_factor, favre)` (`ave/euler/custom/temporal`).
    TemporalAverageDef {
        /// Weight of a new sample, in (0, 1]; the memory is about `nevery/w` steps.
        weighting_factor: f64,
        /// Properties averaged in the Favre sense. Default: `Vel`, `VelMsq`, `Omega` when
        /// present.
        favre: Option<Vec<Property>> = "none",
    }
}

euler_keywords! {
    /// `SteadyState(..., weighting_factor, favre, convergence_ratios, variances, nconverged,
    /// window_size, display_proposed_values)` (`ave/euler/custom/temporal/steadystate`).
    SteadyStateDef {
        /// Weight of a new sample, in (0, 1].
        weighting_factor: f64,
        /// Properties averaged in the Favre sense. Default: `Vel`, `VelMsq`, `Omega`.
        favre: Option<Vec<Property>> = "none",
        /// Per property: the pass ratio an evaluation needs, in (0, 1].
        convergence_ratios: Vec<f64>,
        /// Per property: the allowed deviation `k`, in fluctuation standard deviations.
        variances: Vec<f64>,
        /// Successive successful evaluations to be converged (≥ 1).
        nconverged: u32,
        /// Evaluations the pass ratios are averaged over (≥ 1).
        window_size: usize,
        /// Publish `<id>.<property>.proposed_variance`. Default false.
        display_proposed_values: bool = "no",
    }
}

fn none<T>() -> Option<T> {
    None
}

fn no() -> bool {
    false
}

/// The time averaging of `TemporalAverage` and `SteadyState`.
fn temporal(weighting_factor: f64, favre: &Option<Vec<Property>>) -> TemporalConfig {
    TemporalConfig {
        weighting_factor,
        favre: favre.clone(),
    }
}

fn euler_plugin(config: EulerConfig, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
    cx.check(config.validate(at))?;
    let level = if config.steady.is_some() {
        2
    } else {
        config.temporal.is_some() as u8
    };
    cx.euler_systems
        .push((config.id.clone(), level, config.properties.clone()));
    Some(Arc::new(EulerPlugin(config)))
}

impl SystemKind for EulerAverageDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let c = self.base(at, cx)?;
        euler_plugin(c, at, cx)
    }
}

impl SystemKind for TemporalAverageDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let mut c = self.base(at, cx)?;
        c.temporal = Some(temporal(self.weighting_factor, &self.favre));
        euler_plugin(c, at, cx)
    }
}

impl SystemKind for SteadyStateDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let mut c = self.base(at, cx)?;
        c.temporal = Some(temporal(self.weighting_factor, &self.favre));
        c.steady = Some(SteadyConfig {
            convergence_ratios: self.convergence_ratios.clone(),
            variances: self.variances.clone(),
            nconverged: self.nconverged,
            window_size: self.window_size,
        });
        c.display_proposed_values = self.display_proposed_values;
        euler_plugin(c, at, cx)
    }
}

/// `DumpEuler(source: "id", every, path [euler])`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DumpEulerDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// The averaging system to dump.
    pub source: String,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// Folder below the output folder. Default `euler`.
    #[serde(default = "default_euler_path")]
    pub path: String,
}

fn default_euler_path() -> String {
    "euler".into()
}

impl SystemKind for DumpEulerDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        cx.refer(format!("{at}.source"), &self.source, 0);
        let p = DumpEulerPlugin {
            source: self.source.clone(),
            every: self.every,
            dir: cx.out_dir.clone(),
            name: self.path.clone(),
        };
        cx.check(p.validate(at))?;
        cx.claim_output(at, &format!("{}/{}", self.path, self.source))?;
        Some(Arc::new(p))
    }
}
