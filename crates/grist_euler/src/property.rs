//! The per-cell properties of SPEC section 2 and their names in scenarios and output.

use serde::{Deserialize, Serialize};

/// A per-cell property (`ave/euler/custom` keywords). Each has an explicit code, the one state
/// files store ([`Property::code`]): a new property takes the next free code, and no code is
/// ever reused or changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize, Serialize)]
#[repr(u8)]
#[non_exhaustive]
pub enum Property {
    /// Number of particles (weighted by the deposition), -.
    Count = 0,
    /// Particle mass, kg.
    Mass = 1,
    /// Solid volume fraction, -.
    Vf = 2,
    /// Bulk density (particle mass per cell volume), kg/m³.
    BulkDensity = 3,
    /// Favre (mass-weighted) mean velocity, m/s.
    Vel = 4,
    /// Favre mean of the component-wise squared velocity, m²/s².
    VelMsq = 5,
    /// Mean radius, m.
    Radius = 6,
    /// Favre mean angular velocity, rad/s.
    Omega = 7,
    /// Stress tensor `-P` (components xx, yy, zz, xy, xz, yz; negative in compression, as
    /// LIGGGHTS), with `P = (1/V)·Σ [m·(v−u)⊗(v−u) − Σ_k b_k⊗f_k]`: the kinetic part about the
    /// cell's Favre velocity `u` plus the contact virial (walls included), Pa.
    Stress = 8,
    /// Mean pressure `trace(P)/3`, positive in compression, Pa.
    Pressure = 9,
    /// Self-diffusivity per component, `D_i = ⟨X'_i²⟩ / (2T)`, m²/s: the growth of each
    /// particle's displacement relative to the mean flow, `X' = ∫ (v − u(x)) dt`, over windows
    /// of length `T` (`diffusivity_window`), deposited in the cell where the window started
    /// and weighted by the mass of the windows that ended (see [`crate::diffusivity`]).
    Diffusivity = 10,
}

impl Property {
    /// Every property, in output order.
    pub const ALL: [Property; 11] = [
        Property::Count,
        Property::Mass,
        Property::Vf,
        Property::BulkDensity,
        Property::Vel,
        Property::VelMsq,
        Property::Radius,
        Property::Omega,
        Property::Stress,
        Property::Pressure,
        Property::Diffusivity,
    ];

    /// Number of components.
    pub const fn components(self) -> usize {
        match self {
            Property::Vel | Property::VelMsq | Property::Omega | Property::Diffusivity => 3,
            Property::Stress => 6,
            _ => 1,
        }
    }

    /// Output name (`vf`, `vel`, `vel_msq`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Property::Count => "count",
            Property::Mass => "mass",
            Property::Vf => "vf",
            Property::BulkDensity => "bulk_density",
            Property::Vel => "vel",
            Property::VelMsq => "vel_msq",
            Property::Radius => "radius",
            Property::Omega => "omega",
            Property::Stress => "stress",
            Property::Pressure => "pressure",
            Property::Diffusivity => "diffusivity",
        }
    }

    /// Whether the property is a mass-weighted mean, so that its time average is Favre by
    /// default (SPEC section 3) and it is undefined in an empty cell.
    pub fn mass_weighted(self) -> bool {
        matches!(
            self,
            Property::Vel | Property::VelMsq | Property::Omega | Property::Diffusivity
        )
    }

    /// Whether the property comes from particle windows rather than from one evaluation's
    /// particles: its weight is the mass of the windows that ended in the cell (not the
    /// cell's mass), and its time average is always weighted by it.
    pub fn windowed(self) -> bool {
        self == Property::Diffusivity
    }

    /// The property's stable code in binary files (its explicit discriminant).
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The property with code `c`, if any.
    pub fn from_code(c: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.code() == c)
    }
}

/// The layout of a set of properties in a per-cell row: offsets of each property's
/// components.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Layout {
    /// The properties, in the order given.
    pub properties: Vec<Property>,
    /// Offset of each property in a row.
    pub offsets: Vec<usize>,
    /// Row width (total components).
    pub width: usize,
}

impl Layout {
    /// The widest row: every property once.
    pub const MAX_WIDTH: usize = {
        let (mut w, mut k) = (0, 0);
        while k < Property::ALL.len() {
            w += Property::ALL[k].components();
            k += 1;
        }
        w
    };

    /// The layout of `properties`; the error names a property given twice.
    pub fn new(properties: &[Property]) -> Result<Self, String> {
        let mut offsets = Vec::new();
        let mut width = 0;
        for (k, p) in properties.iter().enumerate() {
            if properties[..k].contains(p) {
                return Err(format!("property `{p:?}` is requested twice"));
            }
            offsets.push(width);
            width += p.components();
        }
        Ok(Self {
            properties: properties.to_vec(),
            offsets,
            width,
        })
    }

    /// Offset of `p` in a row, if present.
    pub fn offset(&self, p: Property) -> Option<usize> {
        let k = self.properties.iter().position(|q| *q == p)?;
        Some(self.offsets[k])
    }

    /// Whether the stress tensor (and so the contact virial) is needed.
    pub fn needs_stress(&self) -> bool {
        self.has(Property::Stress) || self.has(Property::Pressure)
    }

    /// Whether `p` is in the layout.
    pub fn has(&self, p: Property) -> bool {
        self.properties.contains(&p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The codes state files hold never change: this table is what files of every version
    /// were written with, and every property has its own code.
    #[test]
    fn every_property_keeps_its_code() {
        let written = [
            (Property::Count, 0),
            (Property::Mass, 1),
            (Property::Vf, 2),
            (Property::BulkDensity, 3),
            (Property::Vel, 4),
            (Property::VelMsq, 5),
            (Property::Radius, 6),
            (Property::Omega, 7),
            (Property::Stress, 8),
            (Property::Pressure, 9),
            (Property::Diffusivity, 10),
        ];
        assert_eq!(
            written.len(),
            Property::ALL.len(),
            "a new property needs a line here"
        );
        for (p, code) in written {
            assert_eq!(p.code(), code, "{p:?}");
            assert_eq!(Property::from_code(code), Some(p));
        }
        assert_eq!(Property::from_code(200), None);
    }
}
