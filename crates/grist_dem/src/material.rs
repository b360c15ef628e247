//! Materials, their per-pair contact coefficients, and the Rayleigh time.

use bevy_ecs::{component::Component, resource::Resource};
use grist_core::SimError;

/// Mechanical properties of a particle or wall material (SI). In a scenario:
/// `(density, youngs_modulus, poisson_ratio, restitution, friction, rolling_friction [0])`.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Young's modulus Y, Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio ν, in (-1, 0.5].
    pub poisson_ratio: f64,
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
    /// Coulomb sliding friction coefficient μ, ≥ 0.
    pub friction: f64,
    /// Rolling friction coefficient `μ_r` (constant directional torque model), ≥ 0.
    /// Default 0.
    #[serde(default)]
    pub rolling_friction: f64,
}

impl Material {
    /// Checks every property's range; the error names the field of material `name`.
    pub fn validate(&self, name: &str) -> Result<(), SimError> {
        let field = |f: &str| format!("materials.{name}.{f}");
        let check = |ok: bool, f: &str, msg: &str, v: f64| {
            if ok {
                Ok(())
            } else {
                Err(SimError::config(field(f), format!("{msg}, got {v}")))
            }
        };
        check(
            self.density.is_finite() && self.density > 0.0,
            "density",
            "must be > 0 kg/m³",
            self.density,
        )?;
        check(
            self.youngs_modulus.is_finite() && self.youngs_modulus > 0.0,
            "youngs_modulus",
            "must be > 0 Pa",
            self.youngs_modulus,
        )?;
        check(
            self.poisson_ratio > -1.0 && self.poisson_ratio <= 0.5,
            "poisson_ratio",
            "must be in (-1, 0.5]",
            self.poisson_ratio,
        )?;
        check(
            self.restitution > 0.0 && self.restitution <= 1.0,
            "restitution",
            "must be in (0, 1]",
            self.restitution,
        )?;
        check(
            self.friction.is_finite() && self.friction >= 0.0,
            "friction",
            "must be >= 0",
            self.friction,
        )?;
        check(
            self.rolling_friction.is_finite() && self.rolling_friction >= 0.0,
            "rolling_friction",
            "must be >= 0",
            self.rolling_friction,
        )
    }

    /// Shear modulus `G = Y / (2(1+ν))`, Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Rayleigh time `π·r·sqrt(ρ/G) / (0.1631·ν + 0.8766)` of a sphere of radius `r` (m), s.
    pub fn rayleigh_time(&self, radius: f64) -> f64 {
        std::f64::consts::PI * radius * (self.density / self.shear_modulus()).sqrt()
            / (0.1631 * self.poisson_ratio + 0.8766)
    }
}

/// Index of a particle's or wall's material in [`Materials`].
#[derive(
    Component,
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct MaterialId(pub u16);

/// Coefficients of the contact law for one pair of materials (LIGGGHTS `hertz` formulas).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairCoefficients {
    /// Effective Young's modulus `Y* = 1/((1-ν₁²)/Y₁ + (1-ν₂²)/Y₂)`, Pa.
    pub y_star: f64,
    /// Effective shear modulus `G* = 1/(2(2-ν₁)(1+ν₁)/Y₁ + 2(2-ν₂)(1+ν₂)/Y₂)`, Pa.
    pub g_star: f64,
    /// `β = ln e / sqrt(ln²e + π²)` (≤ 0) of the pair restitution `e = min(e₁, e₂)`.
    pub beta: f64,
    /// `sqrt(2·Y*)`, for the normal damping, √Pa.
    pub sqrt_2y_star: f64,
    /// `sqrt(8·G*)`, for the tangential damping, √Pa.
    pub sqrt_8g_star: f64,
    /// Sliding friction `μ = min(μ₁, μ₂)`.
    pub friction: f64,
    /// Rolling friction `μ_r = min(μ_r1, μ_r2)`.
    pub rolling_friction: f64,
}

impl PairCoefficients {
    /// Mixed coefficients of materials `a` and `b`.
    ///
    /// Choice: LIGGGHTS reads restitution and friction per material pair; from per-material
    /// values Grist takes the smaller of the two (a pair of identical materials keeps its own).
    pub fn mix(a: &Material, b: &Material) -> Self {
        let e = a.restitution.min(b.restitution);
        let ln_e = e.ln();
        let (na, nb) = (a.poisson_ratio, b.poisson_ratio);
        let y_star =
            1.0 / ((1.0 - na * na) / a.youngs_modulus + (1.0 - nb * nb) / b.youngs_modulus);
        let g_star = 1.0
            / (2.0 * (2.0 - na) * (1.0 + na) / a.youngs_modulus
                + 2.0 * (2.0 - nb) * (1.0 + nb) / b.youngs_modulus);
        Self {
            y_star,
            g_star,
            sqrt_2y_star: (2.0 * y_star).sqrt(),
            sqrt_8g_star: (8.0 * g_star).sqrt(),
            beta: ln_e / (ln_e * ln_e + std::f64::consts::PI.powi(2)).sqrt(),
            friction: a.friction.min(b.friction),
            rolling_friction: a.rolling_friction.min(b.rolling_friction),
        }
    }
}

/// Every material of the simulation, by name, plus the pair coefficient table.
#[derive(Resource, Clone, Debug, Default)]
pub struct Materials {
    names: Vec<String>,
    materials: Vec<Material>,
    pairs: Vec<PairCoefficients>,
}

impl Materials {
    /// Adds (or replaces) material `name` and returns its id.
    pub fn add(&mut self, name: &str, material: Material) -> MaterialId {
        let id = match self.names.iter().position(|n| n == name) {
            Some(i) => {
                self.materials[i] = material;
                i
            }
            None => {
                self.names.push(name.to_owned());
                self.materials.push(material);
                self.names.len() - 1
            }
        };
        self.rebuild_pairs();
        MaterialId(id as u16)
    }

    fn rebuild_pairs(&mut self) {
        let n = self.materials.len();
        self.pairs = (0..n * n)
            .map(|k| PairCoefficients::mix(&self.materials[k / n], &self.materials[k % n]))
            .collect();
    }

    /// The id of material `name`.
    pub fn id(&self, name: &str) -> Option<MaterialId> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| MaterialId(i as u16))
    }

    /// The material with id `id`.
    pub fn get(&self, id: MaterialId) -> &Material {
        &self.materials[id.0 as usize]
    }

    /// The name of material `id`.
    pub fn name(&self, id: MaterialId) -> &str {
        &self.names[id.0 as usize]
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// Whether no material is defined.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// Coefficients for the pair of materials `(a, b)`.
    #[inline]
    pub fn pair(&self, a: u16, b: u16) -> &PairCoefficients {
        &self.pairs[a as usize * self.materials.len() + b as usize]
    }

    /// The coefficients of every pair when there is one material.
    pub fn only_pair(&self) -> Option<&PairCoefficients> {
        match &self.pairs[..] {
            [one] => Some(one),
            _ => None,
        }
    }

    /// Validates every material.
    pub fn validate(&self) -> Result<(), SimError> {
        for (name, m) in self.names.iter().zip(&self.materials) {
            m.validate(name)?;
        }
        Ok(())
    }
}

/// Glass beads for unit tests: 2500 kg/m³, Young's modulus 1e7 Pa, Poisson ratio 0.3,
/// restitution 0.5, friction 0.5.
#[cfg(test)]
pub(crate) fn test_glass() -> Material {
    Material {
        density: 2500.0,
        youngs_modulus: 1e7,
        poisson_ratio: 0.3,
        restitution: 0.5,
        friction: 0.5,
        rolling_friction: 0.0,
    }
}
