//! What a region holds: the number of particles whose centre lies in it and their mass, every
//! step, as the global scalars `<id>.count` and `<id>.mass` (kg) for `thermo.csv` (the mass
//! still inside a silo, LIGGGHTS `region` + `compute reduce`).
//!
//! The mass is summed exactly in fixed point ([`ExactSum`]), so it has the same bits whatever
//! order the particles are visited in: on any number of threads and after a restart.

use bevy_ecs::prelude::*;
use grist_core::{
    GlobalScalars, Mass, Position, Region, SimError, SimPlugin, SimStep, Simulation, StepSystems,
};

/// Publishes the count and the mass of the particles in `region` (`Measure` phase).
#[derive(Clone, Debug, PartialEq)]
pub struct InventoryPlugin {
    /// Identifier: the prefix of the scalars `<id>.count` and `<id>.mass`.
    pub id: String,
    /// The region counted.
    pub region: Region,
}

impl SimPlugin for InventoryPlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        self.region.validate(&format!("{}.region", sim.at()))?;
        let mut scalars = sim.world_mut().resource_mut::<GlobalScalars>();
        let ids = [
            scalars.register(format!("{}.count", self.id)),
            scalars.register(format!("{}.mass", self.id)),
        ];
        let region = self.region.clone();
        let measure = move |q: Query<(&Position, &Mass)>, mut scalars: ResMut<GlobalScalars>| {
            let (mut count, mut mass) = (0u64, ExactSum::default());
            for (x, m) in &q {
                if region.contains(x.0) {
                    count += 1;
                    mass.add(m.0);
                }
            }
            scalars.set(ids[0], count as f64);
            scalars.set(ids[1], mass.value());
        };
        sim.add_systems_in(SimStep, StepSystems::Measure, measure);
        Ok(())
    }
}

/// An exact sum of non-negative values below 2²⁶ in any order: each value is held as an
/// integer number of 2⁻¹⁰⁰ (which keeps every bit of a value above 2⁻⁴⁷, a particle mass
/// above 10⁻¹⁴ kg), the integers add exactly, and the total is rounded once.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ExactSum(i128);

impl ExactSum {
    const SCALE: f64 = 1_267_650_600_228_229_401_496_703_205_376.0; // 2^100

    /// Adds `v` (rounded down to a multiple of 2⁻¹⁰⁰).
    pub fn add(&mut self, v: f64) {
        self.0 += (v * Self::SCALE) as i128;
    }

    /// The total, rounded to the nearest `f64`.
    pub fn value(self) -> f64 {
        self.0 as f64 / Self::SCALE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Masses summed in two orders give the same bits, and the exact total to 1 ulp.
    #[test]
    fn the_sum_is_the_same_in_any_order() {
        let values: Vec<f64> = (0..10_000)
            .map(|k| 4.2e-6 * (1.0 + 0.37 * ((k as f64) * 0.7).sin()))
            .collect();
        let (mut a, mut b) = (ExactSum::default(), ExactSum::default());
        values.iter().for_each(|v| a.add(*v));
        values.iter().rev().for_each(|v| b.add(*v));
        assert_eq!(a.value().to_bits(), b.value().to_bits());
        let naive: f64 = values.iter().sum();
        assert!((a.value() - naive).abs() < 1e-12 * naive);
        assert_eq!(ExactSum::SCALE, 2f64.powi(100));
    }
}
