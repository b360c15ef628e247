//! The per-cell properties of SPEC section 2 and their names in scenarios and output.

use serde::{Deserialize, Serialize};

/// How a property's values are weighted: what an empty cell holds and how its time average is
/// taken (SPEC section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weighting {
    /// A plain per-cell value (a count, a density, a stress): defined in an empty cell, and
    /// time-averaged per sample.
    Plain,
    /// A mass-weighted (Favre) mean: undefined in an empty cell, and Favre-averaged in time by
    /// default.
    Mass,
    /// From particle windows, not from one evaluation's particles: weighted by the mass of the
    /// windows that ended in the cell, in space and in time.
    Windows,
}

/// What defines a property besides its formula: its name, its width and its weighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spec {
    /// Output and scenario name (`vf`, `vel`, `vel_msq`, ...).
    pub name: &'static str,
    /// Number of components (1, 3 for a vector, 6 for a symmetric tensor).
    pub components: usize,
    /// How it is weighted.
    pub weighting: Weighting,
}

/// The value type of a cell component: how many components it has and how it reads them from
/// a row.
pub trait CellData: Copy + Default + Send + Sync + 'static {
    /// Number of components.
    const WIDTH: usize;
    /// The value from the first [`CellData::WIDTH`] entries of `row`.
    fn from_row(row: &[f64]) -> Self;
}

impl CellData for f64 {
    const WIDTH: usize = 1;
    fn from_row(row: &[f64]) -> Self {
        row[0]
    }
}

impl CellData for glam::DVec3 {
    const WIDTH: usize = 3;
    fn from_row(row: &[f64]) -> Self {
        glam::DVec3::new(row[0], row[1], row[2])
    }
}

impl CellData for [f64; 6] {
    const WIDTH: usize = 6;
    fn from_row(row: &[f64]) -> Self {
        std::array::from_fn(|k| row[k])
    }
}

/// Defines [`Property`] and its cell components from one table: each entry gives the
/// variant's docs, its stable code, its name, its weighting, its cell component with the value
/// type, and the component's field in [`crate::cells::CellValues`]. The formula that computes
/// it from the cell sums is in [`crate::accumulate`].
macro_rules! properties {
    ($(
        $(#[$doc:meta])*
        $variant:ident = $code:literal, $name:literal, $weighting:ident,
        $cell:ident($data:ty), $field:ident;
    )*) => {
        /// A per-cell property (`ave/euler/custom` keywords). Each has an explicit code, the
        /// one state files store ([`Property::code`]): a new property takes the next free
        /// code, and no code is ever reused or changed.
        #[derive(
            Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize, Serialize,
        )]
        #[repr(u8)]
        #[non_exhaustive]
        pub enum Property {
            $( $(#[$doc])* $variant = $code, )*
        }

        impl Property {
            /// Every property, in output order.
            pub const ALL: [Property; [$($code),*].len()] = [$(Property::$variant),*];

            /// The property's name, width and weighting.
            pub const fn spec(self) -> Spec {
                match self {
                    $(Property::$variant => Spec {
                        name: $name,
                        components: <$data as CellData>::WIDTH,
                        weighting: Weighting::$weighting,
                    },)*
                }
            }
        }

        /// The cell components, one per property, and the query that writes them.
        pub mod components {
            use bevy_ecs::{prelude::*, query::QueryData};

            use super::{CellData, Property};
            use crate::cells::{CellIndex, CellOf, CellVariances};

            /// A cell component holding one property's value.
            pub trait CellProperty: Component + Default {
                /// The property it holds.
                const PROPERTY: Property;
                /// Sets the value from the property's components at the start of `row`.
                fn set_from_row(&mut self, row: &[f64]);
            }

            $(
                $(#[$doc])*
                #[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
                pub struct $cell(pub $data);

                impl CellProperty for $cell {
                    const PROPERTY: Property = Property::$variant;
                    fn set_from_row(&mut self, row: &[f64]) {
                        self.0 = <$data as CellData>::from_row(row);
                    }
                }
            )*

            /// The cell components a system writes, in one query: each property's component
            /// where the cell has it, and the variances of a temporal system.
            #[derive(QueryData)]
            #[query_data(mutable)]
            pub struct CellValues {
                /// The averaging system the cell belongs to.
                pub of: &'static CellOf,
                /// The cell's `(i, j, k)`.
                pub index: &'static CellIndex,
                $(
                    #[doc = concat!("Its `", $name, "`, where computed.")]
                    pub $field: Option<&'static mut $cell>,
                )*
                /// The variances of a temporal system.
                pub variances: Option<&'static mut CellVariances>,
            }

            /// Inserts the zeroed component of `p` into a cell.
            pub(crate) fn insert_zeroed(p: Property, cell: &mut EntityWorldMut) {
                match p {
                    $(Property::$variant => {
                        cell.insert($cell::default());
                    })*
                }
            }

            impl CellValuesItem<'_, '_> {
                /// Sets every component the cell has from `row`, where `at[k]` is the offset
                /// of `Property::ALL[k]` in it.
                pub(crate) fn set_row(&mut self, at: &[usize; Property::ALL.len()], row: &[f64]) {
                    $(if let Some(x) = &mut self.$field {
                        x.set_from_row(&row[at[Property::$variant.slot()]..]);
                    })*
                }
            }
        }
    };
}

properties! {
    /// Number of particles (weighted by the deposition), -.
    Count = 0, "count", Plain, CellCount(f64), count;
    /// Particle mass, kg.
    Mass = 1, "mass", Plain, CellMass(f64), mass;
    /// Solid volume fraction, -.
    Vf = 2, "vf", Plain, CellVf(f64), vf;
    /// Bulk density (particle mass per cell volume), kg/m³.
    BulkDensity = 3, "bulk_density", Plain, CellBulkDensity(f64), bulk_density;
    /// Favre (mass-weighted) mean velocity, m/s.
    Vel = 4, "vel", Mass, CellVel(glam::DVec3), vel;
    /// Favre mean of the component-wise squared velocity, m²/s².
    VelMsq = 5, "vel_msq", Mass, CellVelMsq(glam::DVec3), vel_msq;
    /// Mean radius, m.
    Radius = 6, "radius", Plain, CellRadius(f64), radius;
    /// Favre mean angular velocity, rad/s.
    Omega = 7, "omega", Mass, CellOmega(glam::DVec3), omega;
    /// Stress tensor `-P` (components xx, yy, zz, xy, xz, yz; negative in compression, as
    /// LIGGGHTS), with `P = (1/V)·Σ [m·(v−u)⊗(v−u) − Σ_k b_k⊗f_k]`: the kinetic part about the
    /// cell's Favre velocity `u` plus the contact virial (walls included), Pa.
    Stress = 8, "stress", Plain, CellStress([f64; 6]), stress;
    /// Mean pressure `trace(P)/3`, positive in compression, Pa.
    Pressure = 9, "pressure", Plain, CellPressure(f64), pressure;
    /// Self-diffusivity per component, `D_i = ⟨X'_i²⟩ / (2T)`, m²/s: the growth of each
    /// particle's displacement relative to the mean flow, `X' = ∫ (v − u(x)) dt`, over windows
    /// of length `T` (`diffusivity_window`), deposited in the cell where the window started
    /// and weighted by the mass of the windows that ended (see [`crate::diffusivity`]).
    Diffusivity = 10, "diffusivity", Windows, CellDiffusivity(glam::DVec3), diffusivity;
    // ANCHOR: granular_temperature
    /// Granular temperature `T = (1/3)·Σ_i (⟨v_i²⟩ − u_i²)`, the mean squared velocity
    /// fluctuation about the cell's Favre velocity `u` per degree of freedom (Favre means),
    /// m²/s².
    GranularTemperature = 11, "granular_temperature", Mass,
        CellGranularTemperature(f64), granular_temperature;
    // ANCHOR_END: granular_temperature
}

impl Property {
    /// Number of components.
    pub const fn components(self) -> usize {
        self.spec().components
    }

    /// Output name (`vf`, `vel`, `vel_msq`, ...).
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// Whether the property is a mass-weighted mean, so that its time average is Favre by
    /// default (SPEC section 3) and it is undefined in an empty cell (windowed properties
    /// are too).
    pub const fn mass_weighted(self) -> bool {
        !matches!(self.spec().weighting, Weighting::Plain)
    }

    /// Whether the property comes from particle windows rather than from one evaluation's
    /// particles: its weight is the mass of the windows that ended in the cell (not the
    /// cell's mass), and its time average is always weighted by it.
    pub const fn windowed(self) -> bool {
        matches!(self.spec().weighting, Weighting::Windows)
    }

    /// The property's stable code in binary files (its explicit discriminant).
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The property with code `c`, if any.
    pub fn from_code(c: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.code() == c)
    }

    /// The property's position in [`Property::ALL`].
    pub const fn slot(self) -> usize {
        let mut k = 0;
        while k < Self::ALL.len() {
            if Self::ALL[k] as u8 == self as u8 {
                return k;
            }
            k += 1;
        }
        unreachable!()
    }
}

/// A layout named the same property twice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Repeated(pub Property);

impl std::fmt::Display for Repeated {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "property `{:?}` is requested twice", self.0)
    }
}

impl std::error::Error for Repeated {}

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
    pub fn new(properties: &[Property]) -> Result<Self, Repeated> {
        let mut offsets = Vec::new();
        let mut width = 0;
        for (k, p) in properties.iter().enumerate() {
            if properties[..k].contains(p) {
                return Err(Repeated(*p));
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

    /// The offset of every property of [`Property::ALL`] in a row (0 for one not in it), by
    /// [`Property::slot`].
    pub fn offsets_by_slot(&self) -> [usize; Property::ALL.len()] {
        Property::ALL.map(|p| self.offset(p).unwrap_or(0))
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
            (Property::GranularTemperature, 11),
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
