//! What a particle costs in memory, so that an insertion too large for the machine is refused
//! before it allocates (see [`grist_core::memory`]).

use std::mem::size_of;

use glam::DVec3;
use grist_core::{
    Force, Group, Mass, Omega, ParticleId, Position, Radius, SimError, Torque, Velocity,
};

use super::{Insert, PackTarget};
use crate::{contact::ContactSlot, material::MaterialId};

/// Listed neighbour pairs per particle the estimate allows for: twice the 3.9 of a settled
/// bed at a skin of 0.4 radii (BENCHMARKS.md).
const PAIRS_PER_PARTICLE: usize = 8;

/// Bytes one particle costs, with `walls` columns of wall history (`Walls::columns`): its
/// entity (eleven components, their change ticks, the entity's row and metadata; with
/// `poured`, table columns counted at twice their length, which a table grown one pour at a
/// time by doubling may reach: the other insertions spawn in one batch, which reserves the
/// table once), its record in the contact working set (the
/// dense copies, forces, build positions, neighbour list and tangential histories of
/// `PAIRS_PER_PARTICLE` pairs and of every wall), its share of an insertion's placement
/// index, and what a `.vtu` dump of it costs while it is written (its fields, then their
/// base64 text).
pub fn bytes_per_particle(walls: usize, poured: bool) -> f64 {
    let ticks = 2 * size_of::<u32>();
    let components = size_of::<ParticleId>()
        + size_of::<Position>()
        + size_of::<Velocity>()
        + size_of::<Omega>()
        + size_of::<Force>()
        + size_of::<Torque>()
        + size_of::<Radius>()
        + size_of::<Mass>()
        + size_of::<MaterialId>()
        + size_of::<Group>()
        + size_of::<ContactSlot>();
    let growth = if poured { 2 } else { 1 };
    let entity = growth * (components + 11 * ticks + size_of::<bevy_ecs::entity::Entity>()) + 24;
    let v = size_of::<DVec3>();
    // ids, entities, the body record, force, torque, build position, CSR start, virial.
    let dense = 8 + 8 + 4 * v + 2 * size_of::<f64>() + 8 + 3 * v + 4 + 6 * size_of::<f64>();
    let pairs = PAIRS_PER_PARTICLE * (size_of::<u32>() + v);
    let wall_history = walls * v;
    // The rebuild's gathered rows and cell coordinates; the placement index (each sphere's
    // record and chain link, its cells' chain heads, its share of the bitmap) and spots.
    let index =
        (v + 8) + 4 + 4 * super::overlap::CELLS_PER_SPHERE + super::covered::BYTES_PER_SPHERE;
    let scratch = 2 * v + 3 * 8 + 4 + index + (v + 8);
    // A dump's position, id, radius, mass, v, omega, f and group, and their base64 text.
    let fields = 4 * v + 3 * 8 + 2;
    let dump = fields + fields * 4 / 3;
    (entity + dense + pairs + wall_history + scratch + dump) as f64
}

impl Insert {
    /// How many particles this command creates at most (a `VolumeFraction` by the mean
    /// particle volume; a `Pour` by `rate · until`), as a float: it may not fit an integer.
    pub fn estimated_count(&self) -> f64 {
        match self {
            Insert::Pack {
                target,
                region,
                template,
                ..
            } => match *target {
                PackTarget::Count(n) => n as f64,
                PackTarget::VolumeFraction(f) => {
                    f * region.volume() / template.radius.mean_volume()
                }
            },
            Insert::Lattice {
                region, spacing, ..
            } => {
                let (lo, hi) = region.bounds();
                let n = ((hi - lo) / *spacing).floor().max(DVec3::ZERO);
                n.x * n.y * n.z
            }
            Insert::Pour { rate, until, .. } => (rate * until).ceil(),
            Insert::Particles(list) => list.len() as f64,
        }
    }

    /// The keyword that sets this command's count (`count`, `volume_fraction`, `spacing`,
    /// `rate`, `path`), under `at` (`insert[k]`).
    pub fn count_keyword(&self, at: &str) -> String {
        let key = match self {
            Insert::Pack {
                target: PackTarget::Count(_),
                ..
            } => "count",
            Insert::Pack { .. } => "volume_fraction",
            Insert::Lattice { .. } => "spacing",
            Insert::Pour { .. } => "rate",
            Insert::Particles(_) => "path",
        };
        format!("{at}.{key}")
    }
}

/// Refuses `commands` when the particles they create, with `walls` columns of wall history
/// each (`Walls::columns`), need more than the memory cap; the error names the count keyword
/// of the command at which the total crosses it.
pub fn check_memory(commands: &[Insert], walls: usize) -> Result<(), SimError> {
    let poured = commands.iter().any(|c| matches!(c, Insert::Pour { .. }));
    let per = bytes_per_particle(walls, poured);
    let mut total = 0.0;
    for (k, c) in commands.iter().enumerate() {
        let n = c.estimated_count();
        total += n;
        let at = format!("insert[{k}]");
        let what = match c {
            Insert::Pour { .. } => format!("`{at}.rate` × `{at}.until` = {n:.3e} particles"),
            _ => format!("{n:.3e} particles"),
        };
        grist_core::memory::check(
            &c.count_keyword(&at),
            &format!("{what} ({total:.3e} with the insertions before) of {per:.0} bytes"),
            total * per,
        )?;
    }
    Ok(())
}
