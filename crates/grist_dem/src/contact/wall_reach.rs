//! Which planes and cylinders each particle can reach before the next neighbour build, so that
//! the force loop skips the others (most particles of a bed touch no wall).
//!
//! A particle moves less than half the skin between builds (or the list is rebuilt first). So
//! a particle whose sphere, grown by half the skin, misses a wall at the build cannot touch
//! that wall until the next build, as long as the wall keeps its place. Each wall's geometry
//! is kept as it was when the flags were made; a wall that has moved since (a moving plane)
//! is tested for every particle, as before. Skipping a wall only skips a test that finds no
//! contact and clears a history that is already zero, so the forces keep their bits.

use grist_core::Domain;

use super::state::ContactState;
use crate::wall::{Wall, WallShape};

/// The walls each slot may touch, as of one neighbour build.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallReach {
    /// The build the flags are for.
    build: Option<u64>,
    /// Each wall's shape when the flags were made; `None` for a wall that is always tested
    /// (a mesh, which has its own lists, or a wall the flags cannot follow).
    shapes: Vec<Option<WallShape>>,
    /// Per slot, bit `w` set when wall `w` may be touched (or is always tested).
    may_touch: Vec<u64>,
}

impl WallReach {
    /// No flags: every wall is tested.
    #[cfg(test)]
    pub(crate) const EMPTY: Self = Self {
        build: None,
        shapes: Vec::new(),
        may_touch: Vec::new(),
    };
}

/// Relative margin on half the skin, against rounding in the distances.
const MARGIN: f64 = 1e-6;

impl WallReach {
    /// Remakes the flags from the build positions of `state` when they are not for its last
    /// build, and clears the wall histories of the pairs it rules out (already zero unless
    /// the contact ended in this very step, whose force evaluation would clear them).
    pub(crate) fn refresh(state: &mut ContactState, walls: &[Wall], domain: &Domain, skin: f64) {
        let reach = &mut state.wall_reach;
        if reach.build == Some(state.builds) || walls.is_empty() || walls.len() > 64 {
            return;
        }
        reach.build = Some(state.builds);
        reach.shapes = walls.iter().map(|w| followed(w, domain)).collect();
        reach.may_touch.clear();
        let columns: usize = walls.iter().map(Wall::history_width).sum();
        for (s, (x, b)) in state.x_build.iter().zip(&state.bodies).enumerate() {
            let grown = b.r + 0.5 * skin * (1.0 + MARGIN);
            let (mut bits, mut column) = (0u64, s * columns);
            for (w, (wall, shape)) in walls.iter().zip(&reach.shapes).enumerate() {
                let width = wall.history_width();
                if shape.is_none() || narrow(wall, grown) || wall.touch(*x, grown).is_some() {
                    bits |= 1 << w;
                } else {
                    state.wall_shear[column..column + width].fill(glam::DVec3::ZERO);
                }
                column += width;
            }
            reach.may_touch.push(bits);
        }
    }

    /// The walls whose flags hold now, as bits (bit `w` for wall `w`): none when the flags
    /// are not for the current build, else the walls still where they were when the flags
    /// were made.
    pub(crate) fn holding(&self, state: &ContactState, walls: &[Wall]) -> u64 {
        if self.build != Some(state.builds) || self.may_touch.len() != state.len() {
            return 0;
        }
        let same = |(w, s): (&Wall, &Option<WallShape>)| s.as_ref() == Some(&w.shape);
        (walls.iter().zip(&self.shapes))
            .enumerate()
            .fold(0, |bits, (k, pair)| bits | ((same(pair) as u64) << k))
    }

    /// The walls slot `s` may touch (bit `w` for wall `w`) when the flags of the walls
    /// `holding` hold: every other wall is tested.
    #[inline(always)]
    pub(crate) fn of(&self, s: usize, holding: u64) -> u64 {
        if holding == 0 {
            return u64::MAX;
        }
        self.may_touch[s] | !holding
    }
}

/// The shape the flags can follow for `wall`: a plane not facing a periodic axis, or the
/// inside of a cylinder whose radial directions are not periodic. (Not the outside of one: a
/// centre on its axis, inside the solid, has no nearest point to test.)
fn followed(wall: &Wall, domain: &Domain) -> Option<WallShape> {
    let periodic = |a: usize| domain.periodic[a];
    let follows = match wall.shape {
        WallShape::Plane { normal, .. } => (0..3).all(|a| !periodic(a) || normal[a] == 0.0),
        WallShape::Cylinder { axis, inside, .. } => {
            inside && (0..3).all(|a| !periodic(a) || a == axis.index())
        }
        _ => false,
    };
    follows.then(|| wall.shape.clone())
}

/// Whether `wall` is a cylinder no wider than a sphere grown to `grown` (m): one on its axis
/// has no nearest point, so it is always tested.
fn narrow(wall: &Wall, grown: f64) -> bool {
    matches!(wall.shape, WallShape::Cylinder { radius, .. } if radius <= grown)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::DVec3;
    use grist_core::ranks::{Alone, Ranks};
    use grist_core::{Domain, Simulation};

    use crate::DemPlugin;
    use crate::contact::{ContactConfig, ContactPlugin, ContactState};
    use crate::insert::{Insert, ParticleSpec};
    use crate::material::{MaterialId, Materials, test_glass};
    use crate::wall::{Wall, Walls};

    /// The flags after `steps` steps of a column of beads above a floor, on one process or
    /// on the decomposed path of one process (`ranks`): whether they hold, and each slot's.
    fn flags(ranks: Option<Ranks>, steps: u64) -> (bool, Vec<u64>) {
        let mut materials = Materials::default();
        let glass = materials.add("glass", test_glass());
        let beads = (0..40)
            .map(|k| {
                let x = DVec3::new(0.5e-3 + 1.1e-3 * (k % 4) as f64, 1.5e-3, 0.0);
                let z = 4.8e-4 + 1.1e-3 * (k / 4) as f64;
                ParticleSpec::new(x + DVec3::Z * z, 5e-4, MaterialId(0))
            })
            .collect();
        let mut builder = Simulation::builder()
            .dt(1e-6)
            .domain(Domain::new(
                DVec3::ZERO,
                DVec3::new(4.4e-3, 3e-3, 0.02),
                [true, true, false],
            ))
            .plugin(DemPlugin {
                materials,
                walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, glass)],
                insert: vec![Insert::Particles(beads)],
            })
            .plugin(ContactPlugin(ContactConfig::default()));
        if let Some(r) = ranks {
            builder = builder.ranks(r);
        }
        let mut sim = builder.build().unwrap();
        sim.run(steps).unwrap();
        let world = sim.world();
        let (state, walls) = (world.resource::<ContactState>(), world.resource::<Walls>());
        let mut by_id: Vec<(u64, u64)> = (state.ids.iter().copied())
            .zip(state.wall_reach.may_touch.clone())
            .collect();
        by_id.sort_unstable();
        let holds = state.wall_reach.holding(state, &walls.0) != 0;
        (holds, by_id.into_iter().map(|p| p.1).collect())
    }

    /// Both neighbour phases leave flags that hold, the same for every bead: only the
    /// bottom row of the column may touch the floor.
    #[test]
    fn the_decomposed_neighbour_phase_keeps_the_wall_reach_too() {
        let one = flags(None, 20);
        let alone = flags(Some(Ranks::new(Arc::new(Alone), Some([1, 1, 1]))), 20);
        assert!(
            one.0 && alone.0,
            "flags hold: one {} decomposed {}",
            one.0,
            alone.0
        );
        assert_eq!(one.1, alone.1);
        assert_eq!(one.1.iter().filter(|&&b| b & 1 == 1).count(), 4);
    }
}
