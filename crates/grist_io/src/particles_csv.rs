//! Particle CSV files in the format `FromFile` reads (`id,x,y,z,vx,vy,vz,omega_x,omega_y,
//! omega_z,radius,group`; m, m/s, rad/s), so that a later scenario starts from this bed.
//! Numbers are written in Rust's shortest round-trip form: reading the file back gives the
//! same values to the bit.

use std::{fmt::Write, path::Path};

use bevy_ecs::world::World;
use grist_core::{SimError, ranks::Ranks};

use crate::{atomic::write_atomic, vtu::ParticleSnapshot};

/// The CSV text of every particle of `world` (of every process in a decomposed run: a
/// collective), in id order; `groups[k - 1]` names `Group(k)` (the group "all" is an empty
/// field).
pub fn particles_csv(world: &mut World, groups: &[String]) -> String {
    let s = match world.get_resource::<Ranks>().cloned() {
        Some(ranks) => ParticleSnapshot::gather_whole(world, &ranks),
        None => ParticleSnapshot::gather(world),
    };
    let mut out = String::from("id,x,y,z,vx,vy,vz,omega_x,omega_y,omega_z,radius,group\n");
    for (k, id) in s.id.iter().enumerate() {
        let v3 = |a: &[f64]| (a[3 * k], a[3 * k + 1], a[3 * k + 2]);
        let (x, y, z) = v3(&s.position);
        let (vx, vy, vz) = v3(&s.velocity);
        let (wx, wy, wz) = v3(&s.omega);
        let group = match s.group[k] {
            0 => "",
            g => groups.get(g as usize - 1).map_or("", String::as_str),
        };
        let r = s.radius[k];
        // Writing to a String cannot fail.
        let _ = writeln!(
            out,
            "{id},{x},{y},{z},{vx},{vy},{vz},{wx},{wy},{wz},{r},{group}"
        );
    }
    out
}

/// Writes [`particles_csv`] to `path` atomically (by rank 0 alone in a decomposed run).
pub fn write_particles_csv(
    world: &mut World,
    groups: &[String],
    path: &Path,
) -> Result<(), SimError> {
    let text = particles_csv(world, groups);
    if !grist_core::ranks::writes_once(world) {
        return Ok(());
    }
    write_atomic(path, text.as_bytes())
}
