//! The load the particles put on each mesh wall: the total force (N) and the torque about the
//! mesh's centre (N·m), published as the global scalars `<id>.fx`, `.fy`, `.fz`, `.tx`, `.ty`,
//! `.tz` for `thermo.csv` (LIGGGHTS `fix mesh/surface/stress`).
//!
//! The force kernel leaves each particle's load on each mesh in a per-slot row (minus its
//! wall contact force, applied at the contact point); the totals add the rows in slot order,
//! so they have the same bits on any number of threads. The per-triangle loads of a mesh dump
//! are recomputed from the contact state and the histories the force phase left, as the
//! virial is. The rolling-resistance torque is not included in the mesh's torque.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::GlobalScalars;

use super::{ContactConfig, ContactInput, ContactModel, ContactState, state::Body};
use crate::{
    material::Materials,
    wall::{WallShape, WallTouch, Walls},
};

/// The six scalar indices of each mesh wall, in wall order (the order of the kernel's loads).
#[derive(Resource, Clone, Debug, Default)]
pub struct MeshLoads(pub Vec<[usize; 6]>);

/// Registers the six scalars of every mesh wall of the world; whether there is one.
pub(crate) fn register(world: &mut World) -> bool {
    let meshes: Vec<String> = (world.resource::<Walls>().0.iter())
        .filter(|w| matches!(w.shape, WallShape::Mesh { .. }))
        .map(|w| w.id.clone())
        .collect();
    if meshes.is_empty() {
        return false;
    }
    let mut scalars = world.resource_mut::<GlobalScalars>();
    let loads = meshes
        .into_iter()
        .map(|id| {
            let names = ["fx", "fy", "fz", "tx", "ty", "tz"];
            names.map(|n| scalars.register(format!("{id}.{n}")))
        })
        .collect();
    world.insert_resource(MeshLoads(loads));
    true
}

/// Per mesh wall (in wall order), the force (N) and the torque about its reference point
/// (N·m) the contacts of the last force phase put on it: the force kernel's per-slot loads,
/// summed slot by slot (the same bits on any number of threads).
pub fn mesh_loads(state: &ContactState, meshes: usize) -> Vec<(DVec3, DVec3)> {
    let mut loads = vec![(DVec3::ZERO, DVec3::ZERO); meshes];
    if meshes > 0 {
        for row in state.mesh_loads.chunks_exact(meshes).take(state.len()) {
            for (total, [f, t]) in loads.iter_mut().zip(row) {
                total.0 += *f;
                total.1 += *t;
            }
        }
    }
    loads
}

/// Per wall, the force (N) the contacts of `state` put on each of its triangles, in the
/// mesh's triangle order (empty for a wall that is not a mesh); a contact counts on the
/// triangle its closest point lies on.
pub fn triangle_forces(
    state: &ContactState,
    walls: &Walls,
    materials: &Materials,
    config: &ContactConfig,
) -> Vec<Vec<DVec3>> {
    let mut forces: Vec<Vec<DVec3>> = (walls.0.iter())
        .map(|w| match &w.shape {
            WallShape::Mesh { mesh, .. } => vec![DVec3::ZERO; mesh.len()],
            _ => Vec::new(),
        })
        .collect();
    each_wall_force(state, walls, materials, config.model, |_, k, _, t, f| {
        if let Some(on) = forces[k].get_mut(t.triangle as usize) {
            *on -= f;
        }
    });
    forces
}

/// The wall contact forces of the last force phase, recomputed from `state`'s bodies and the
/// tangential histories that phase left: calls `f` with each (slot, wall index, body,
/// touch, force on the particle in N), slot by slot, wall by wall.
pub(crate) fn each_wall_force(
    state: &ContactState,
    walls: &Walls,
    materials: &Materials,
    model: ContactModel,
    mut f: impl FnMut(usize, usize, &Body, &WallTouch, DVec3),
) {
    let nw = state.n_walls;
    for (s, b) in state.bodies.iter().enumerate() {
        let row = state.wall_shear.get(s * nw..(s + 1) * nw).unwrap_or(&[]);
        walls.each_touch(b.x, b.r, row, |k, wall, touch, history| {
            let input = ContactInput {
                overlap: touch.overlap,
                normal: touch.normal,
                r_star: b.r,
                m_star: b.m,
                v_rel: b.v - touch.surface_velocity,
                spin: b.r * b.w,
                omega_rel: b.w,
            };
            let c = materials.pair(b.mat, wall.material.0);
            f(s, k, b, touch, model.force_from_history(c, &input, history));
        });
    }
}

/// Publishes each mesh wall's force and torque (`Measure` phase, every step).
pub fn publish_mesh_loads(
    state: Res<ContactState>,
    meshes: Res<MeshLoads>,
    mut scalars: ResMut<GlobalScalars>,
) {
    let loads = mesh_loads(&state, meshes.0.len());
    for (ids, (f, t)) in meshes.0.iter().zip(loads) {
        for (id, v) in ids.iter().zip([f.x, f.y, f.z, t.x, t.y, t.z]) {
            scalars.set(*id, v);
        }
    }
}
