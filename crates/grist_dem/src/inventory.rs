//! What a region holds: the number of particles whose centre lies in it and their mass, every
//! step, as the global scalars `<id>.count` and `<id>.mass` (kg) for `thermo.csv` (the mass
//! still inside a silo, LIGGGHTS `region` + `compute reduce`).
//!
//! The mass is summed exactly ([`ExactSum`]), so it has the same bits whatever order the
//! particles are visited in: on any number of threads, processes and after a restart. In a
//! decomposed run each process counts its own particles and the counts and exact sums are
//! combined over the processes.

use bevy_ecs::prelude::*;
use grist_core::exact_sum::ExactSum;
use grist_core::{
    GlobalScalars, Mass, Position, Region, SimError, SimPlugin, SimStep, Simulation, StepSystems,
    ranks::Ranks,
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
    /// Across processes: the counts and exact mass sums of every process, combined.
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        self.region.validate(&format!("{}.region", sim.at()))?;
        let mut scalars = sim.world_mut().resource_mut::<GlobalScalars>();
        let ids = [
            scalars.register(format!("{}.count", self.id)),
            scalars.register(format!("{}.mass", self.id)),
        ];
        let region = self.region.clone();
        let measure = move |q: Query<(&Position, &Mass)>,
                            mut scalars: ResMut<GlobalScalars>,
                            ranks: Option<Res<Ranks>>| {
            let (mut count, mut mass) = (0u64, ExactSum::default());
            for (x, m) in &q {
                if region.contains(x.0) {
                    count += 1;
                    mass.add(m.0);
                }
            }
            if let Some(ranks) = ranks {
                (count, mass) = (ranks.sum_u64(count), ranks.sum_exact(&mass));
            }
            scalars.set(ids[0], count as f64);
            scalars.set(ids[1], mass.value());
        };
        sim.add_systems_in(SimStep, StepSystems::Measure, measure);
        Ok(())
    }
}
