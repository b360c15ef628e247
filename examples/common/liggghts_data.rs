//! A bed written as a LIGGGHTS 3.8 data file (`read_data`, `atom_style granular`), so that the
//! peer steps the very beads Grist steps (`peers/liggghts/in.bed`).

use std::fmt::Write;

use bevy_ecs::prelude::World;
use grist::core::{Domain, Mass, Omega, ParticleId, Position, Radius, Velocity};

/// The particles of `world` as a LIGGGHTS data file of one atom type: the domain's box, each
/// particle's `id + 1` (LIGGGHTS counts from 1), diameter (m), density (kg/m³) and position
/// (m), then its velocity (m/s) and angular velocity (rad/s), in id order.
pub fn liggghts_data(world: &mut World) -> String {
    let domain = *world.resource::<Domain>();
    let mut rows: Vec<_> = world
        .query::<(&ParticleId, &Position, &Velocity, &Omega, &Radius, &Mass)>()
        .iter(world)
        .map(|(id, x, v, w, r, m)| (id.0, x.0, v.0, w.0, r.0, m.0))
        .collect();
    rows.sort_unstable_by_key(|row| row.0);
    let (lo, hi) = (domain.lo, domain.hi);
    let mut text = format!("Grist bed\n\n{} atoms\n1 atom types\n\n", rows.len());
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(text, "{:e} {:e} {axis}lo {axis}hi", lo[a], hi[a]);
    }
    text.push_str("\nAtoms\n\n");
    for &(id, x, _, _, r, m) in &rows {
        let density = m / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
        let _ = writeln!(
            text,
            "{} 1 {:e} {density:e} {:e} {:e} {:e}",
            id + 1,
            2.0 * r,
            x.x,
            x.y,
            x.z
        );
    }
    text.push_str("\nVelocities\n\n");
    for &(id, _, v, w, _, _) in &rows {
        let _ = writeln!(
            text,
            "{} {:e} {:e} {:e} {:e} {:e} {:e}",
            id + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        );
    }
    text
}
