//! The measuring and saving kinds: `Mixing`, `Residence`, `Restart`.

use super::*;

/// `Mixing(id, groups: ["a", "b"], cell_size_relative | cell_size_absolute, region, min_count
/// [10], every)`: the Lacey index of two groups, published as `<id>.lacey`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MixingDef {
    /// Identifier.
    pub id: String,
    /// The two groups, `["a", "b"]`.
    pub groups: Vec<String>,
    /// Sample cell edge as a multiple of the largest particle diameter.
    #[serde(default)]
    pub cell_size_relative: Option<f64>,
    /// Sample cell edge, m.
    #[serde(default)]
    pub cell_size_absolute: Option<f64>,
    /// Only particles inside count; the cells cover its bounding box. Default: the domain.
    #[serde(default)]
    pub region: Option<grist_core::Region>,
    /// Cells with fewer particles of the two groups are not counted (≥ 2). Default 10.
    #[serde(default = "default_min_count")]
    pub min_count: u32,
    /// Interval, steps (≥ 1).
    pub every: u64,
}

fn default_min_count() -> u32 {
    10
}

impl SystemKind for MixingDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let cell_size = cell_size(self.cell_size_relative, self.cell_size_absolute, at, cx)?;
        let [a, b] = self.groups.as_slice() else {
            cx.problem(
                format!("{at}.groups"),
                format!("name exactly two groups, got {}", self.groups.len()),
            );
            return None;
        };
        let a = cx.existing_group(&format!("{at}.groups"), a);
        let b = cx.existing_group(&format!("{at}.groups"), b);
        let config = MixingConfig {
            id: self.id.clone(),
            groups: [a?, b?],
            cell_size,
            region: self.region.clone(),
            min_count: self.min_count,
            every: self.every,
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(MixingPlugin(config)))
    }
}

/// `Residence(id, inlet, outlet, group [all], path ["residence.csv"])`: particles are tagged
/// when first seen in `inlet` and timed when next seen in `outlet`; one CSV row per exit.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ResidenceDef {
    /// Identifier.
    pub id: String,
    /// Where particles are tagged.
    pub inlet: grist_core::Region,
    /// Where tagged particles are timed.
    pub outlet: grist_core::Region,
    /// Only particles of this group. Default: all.
    #[serde(default)]
    pub group: Option<String>,
    /// The CSV file's name in the output folder. Default `residence.csv`.
    #[serde(default = "default_residence_path")]
    pub path: String,
}

fn default_residence_path() -> String {
    "residence.csv".into()
}

impl SystemKind for ResidenceDef {
    fn id(&self) -> Option<&str> {
        Some(&self.id)
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        let group = match &self.group {
            None => None,
            Some(name) => Some(cx.existing_group(&format!("{at}.group"), name)?),
        };
        cx.check(grist_io::dump::check_folder_name(at, &self.path))?;
        cx.claim_output(at, &self.path)?;
        let config = ResidenceConfig {
            id: self.id.clone(),
            group,
            inlet: self.inlet.clone(),
            outlet: self.outlet.clone(),
            path: cx.out_dir.join(&self.path),
        };
        cx.check(config.validate(at))?;
        Some(Arc::new(ResidencePlugin(config)))
    }
}

/// `Restart(every, path)`: a restart file at `path` (relative to the output folder) every
/// `every` steps, for `grist resume`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RestartDef {
    /// Identifier. Default none.
    #[serde(default)]
    pub id: Option<String>,
    /// Interval, steps (≥ 1).
    pub every: u64,
    /// The file.
    pub path: String,
}

impl SystemKind for RestartDef {
    fn id(&self) -> Option<&str> {
        self.id.as_deref()
    }
    fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn SimPlugin>> {
        if self.every == 0 {
            cx.problem(format!("{at}.every"), "must be >= 1 step");
            return None;
        }
        let path = match crate::stage::inside(&cx.out_dir, &self.path) {
            Ok(p) => p,
            Err((key, message)) => {
                cx.problem(format!("{at}.{key}"), message);
                return None;
            }
        };
        cx.claim_output(at, &self.path)?;
        Some(Arc::new(crate::restart::PeriodicRestart {
            every: self.every,
            path,
        }))
    }
}
