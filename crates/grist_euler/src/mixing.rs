//! `Mixing`: the Lacey mixing index of two particle groups on a grid of sample cells, published
//! as the global scalar `<id>.lacey` every `every` steps.
//!
//! With `n_i` particles of the two groups in cell `i`, `a_i` of them of the first group, and
//! only cells with `n_i ≥ min_count` counted: `p = Σa_i/Σn_i`, the count-weighted variance
//! `σ² = Σ n_i·(a_i/n_i − p)² / Σn_i`, the segregated variance `σ0² = p(1 − p)` and the random
//! one `σr² = σ0²/n̄` (`n̄` the mean count of the counted cells), and
//! `M = (σ0² − σ²)/(σ0² − σr²)`: 0 for fully segregated groups, 1 in expectation for a random
//! mixture (Lacey 1954). Count weighting makes `E[σ²] = σr²` exactly for a random mixture
//! whatever the cell counts.

use bevy_ecs::prelude::*;
use grist_core::{
    GlobalScalars, Group, Position, SimClock, SimError, SimPlugin, SimStep, Simulation, StepSystems,
};
use grist_core::{PluginLabel, Region};

use crate::{average::CellSize, grid::EulerGrid};

/// Configuration of one mixing-index system.
#[derive(Clone, Debug, PartialEq)]
pub struct MixingConfig {
    /// Identifier (names the scalar `<id>.lacey`).
    pub id: String,
    /// The two groups whose mixing is measured (distinct, neither the group "all").
    pub groups: [Group; 2],
    /// The sample cells' size.
    pub cell_size: CellSize,
    /// Only particles inside count; the grid covers its bounding box. `None`: the domain.
    pub region: Option<Region>,
    /// Cells with fewer particles of the two groups are not counted (≥ 2).
    pub min_count: u32,
    /// Interval, steps (≥ 1).
    pub every: u64,
}

impl MixingConfig {
    /// Checks the keywords; errors name `<at>.<keyword>`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::config(format!("{at}.every"), "must be >= 1 step"));
        }
        if self.min_count < 2 {
            return Err(SimError::config(
                format!("{at}.min_count"),
                format!(
                    "must be >= 2 (a cell of one particle is always segregated), got {}",
                    self.min_count
                ),
            ));
        }
        let [a, b] = self.groups;
        if a == b || a == Group(0) || b == Group(0) {
            return Err(SimError::config(
                format!("{at}.groups"),
                "name two different groups, neither of them \"all\"",
            ));
        }
        let h = match self.cell_size {
            CellSize::Relative(h) | CellSize::Absolute(h) => h,
        };
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::config(
                format!("{at}.{}", self.cell_size.keyword()),
                format!("must be > 0, got {h}"),
            ));
        }
        if let Some(r) = &self.region {
            r.validate(&format!("{at}.region"))?;
        }
        Ok(())
    }
}

/// The state of one mixing-index system, on its own entity.
#[derive(Component, Clone, Debug)]
pub struct MixingIndex {
    /// The configuration.
    pub config: MixingConfig,
    /// The sample cells.
    pub grid: EulerGrid,
    /// Per cell: particles of the first and of the second group at the last evaluation.
    pub counts: Vec<[u32; 2]>,
    /// The last value of the index (NaN before the first evaluation or when undefined).
    pub lacey: f64,
    scalar: usize,
}

/// The Lacey index of per-cell counts `[a_i, b_i]`, counting cells with `a_i + b_i ≥
/// min_count`; NaN when no cell counts, one group is absent, or the mean count is 1.
pub fn lacey(counts: &[[u32; 2]], min_count: u32) -> f64 {
    let (mut cells, mut na, mut n) = (0u64, 0u64, 0u64);
    for &[a, b] in counts {
        let m = a + b;
        if m >= min_count && m > 0 {
            cells += 1;
            na += a as u64;
            n += m as u64;
        }
    }
    if cells == 0 || na == 0 || na == n {
        return f64::NAN;
    }
    let p = na as f64 / n as f64;
    let mut s = 0.0;
    for &[a, b] in counts {
        let m = a + b;
        if m >= min_count && m > 0 {
            let c = a as f64 / m as f64 - p;
            s += m as f64 * c * c;
        }
    }
    let var = s / n as f64;
    let var0 = p * (1.0 - p);
    let mean_count = n as f64 / cells as f64;
    let var_r = var0 / mean_count;
    if var0 - var_r <= 0.0 {
        return f64::NAN;
    }
    (var0 - var) / (var0 - var_r)
}

/// Adds one mixing-index system to the `Measure` phase.
#[derive(Clone, Debug, PartialEq)]
pub struct MixingPlugin(pub MixingConfig);

impl SimPlugin for MixingPlugin {
    /// Across processes, the group counts per cell are summed over the processes (integers,
    /// so the index has the same bits on any number of them).
    fn across_ranks(&self) -> bool {
        true
    }

    fn label(&self) -> PluginLabel {
        PluginLabel::of::<Self>().with_id(&self.0.id)
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let c = &self.0;
        let at = sim.at();
        c.validate(&at)?;
        let world = sim.world_mut();
        let grid = EulerGrid::for_world(world, c.cell_size, c.region.as_ref(), &at)?;
        grid.check_memory(
            &format!("{at}.{}", c.cell_size.keyword()),
            std::mem::size_of::<[u32; 2]>() as f64,
        )?;
        let scalar = world
            .resource_mut::<GlobalScalars>()
            .register(format!("{}.lacey", c.id));
        let owner = world
            .spawn(MixingIndex {
                config: c.clone(),
                grid,
                counts: vec![[0; 2]; grid.len()],
                lacey: f64::NAN,
                scalar,
            })
            .id();
        sim.save_state(
            format!("mixing:{}", c.id),
            crate::saved::MIXING_VERSION,
            crate::saved::MixingState { owner },
        )?;
        sim.add_systems_in(
            SimStep,
            StepSystems::Measure,
            (move || owner).pipe(measure_mixing),
        );
        Ok(())
    }
}

/// The mixing-index system of the entity `owner`: on multiples of `every`, counts the two
/// groups per cell and publishes the index.
pub fn measure_mixing(
    In(owner): In<Entity>,
    clock: Res<SimClock>,
    particles: Query<(&Position, Option<&Group>)>,
    mut systems: Query<&mut MixingIndex>,
    mut scalars: ResMut<GlobalScalars>,
    ranks: Option<Res<grist_core::ranks::Ranks>>,
) {
    let Ok(mut m) = systems.get_mut(owner) else {
        return;
    };
    if !clock.step.is_multiple_of(m.config.every) {
        return;
    }
    let m = &mut *m;
    m.counts.iter_mut().for_each(|c| *c = [0; 2]);
    let [a, b] = m.config.groups;
    for (x, g) in &particles {
        let g = g.copied().unwrap_or_default();
        let slot = if g == a {
            0
        } else if g == b {
            1
        } else {
            continue;
        };
        if m.config.region.as_ref().is_some_and(|r| !r.contains(x.0)) {
            continue;
        }
        if let Some(k) = m.grid.cell_of(x.0) {
            m.counts[k][slot] += 1;
        }
    }
    if let Some(ranks) = ranks {
        let mut all: Vec<u64> = m.counts.iter().flatten().map(|&n| u64::from(n)).collect();
        ranks.sum_counts(&mut all);
        for (c, n) in m.counts.iter_mut().zip(all.chunks_exact(2)) {
            *c = [n[0] as u32, n[1] as u32];
        }
    }
    m.lacey = lacey(&m.counts, m.config.min_count);
    scalars.set(m.scalar, m.lacey);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segregated_cells_give_zero_and_one_cell_mixtures_give_the_formula() {
        assert!(lacey(&[[10, 0], [0, 10], [7, 0]], 2).abs() < 1e-15);
        // Cells below min_count are ignored; one group absent: undefined.
        assert!(lacey(&[[10, 0], [0, 1]], 2).is_nan());
        // Two cells [3,1] and [1,3]: p = 1/2, σ² = 1/16, σ0² = 1/4, n̄ = 4, σr² = 1/16.
        assert!((lacey(&[[3, 1], [1, 3]], 2) - 1.0).abs() < 1e-15);
        // [4,0] and [2,2]: p = 3/4, σ² = 1/16, σ0² = 3/16, σr² = 3/64: M = 8/9.
        assert!((lacey(&[[4, 0], [2, 2]], 2) - 8.0 / 9.0).abs() < 1e-15);
    }
}
