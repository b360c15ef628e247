//! The load the particles put on each mesh wall: the total force (N) and the torque about the
//! mesh's centre (N·m), published as the global scalars `<id>.fx`, `.fy`, `.fz`, `.tx`, `.ty`,
//! `.tz` for `thermo.csv` (LIGGGHTS `fix mesh/surface/stress`).
//!
//! The forces are those of the step's force phase, recomputed from the contact state and the
//! tangential histories it left (as the virial is), one particle after the other in slot
//! order: the sums have the same bits on any number of threads. The rolling-resistance torque
//! is not included in the mesh's torque.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::GlobalScalars;

use super::{ContactConfig, ContactInput, ContactModel, ContactState, state::Body};
use crate::{
    material::Materials,
    wall::{WallShape, WallTouch, Walls},
};

/// The scalars of each mesh wall: its index among the walls and its six scalar indices.
#[derive(Resource, Clone, Debug, Default)]
pub struct MeshLoads(pub Vec<(usize, [usize; 6])>);

/// Registers the six scalars of every mesh wall of the world; whether there is one.
pub(crate) fn register(world: &mut World) -> bool {
    let meshes: Vec<(usize, String)> = (world.resource::<Walls>().0.iter().enumerate())
        .filter(|(_, w)| matches!(w.shape, WallShape::Mesh { .. }))
        .map(|(k, w)| (k, w.id.clone()))
        .collect();
    if meshes.is_empty() {
        return false;
    }
    let mut scalars = world.resource_mut::<GlobalScalars>();
    let loads = meshes
        .into_iter()
        .map(|(k, id)| {
            let names = ["fx", "fy", "fz", "tx", "ty", "tz"];
            (k, names.map(|n| scalars.register(format!("{id}.{n}"))))
        })
        .collect();
    world.insert_resource(MeshLoads(loads));
    true
}

/// Per wall, the force (N) and the torque about its reference point (N·m) the contacts of
/// `state` put on it: minus the force on each particle, applied at the contact point.
pub fn wall_loads(
    state: &ContactState,
    walls: &Walls,
    materials: &Materials,
    config: &ContactConfig,
) -> Vec<(DVec3, DVec3)> {
    let mut loads = vec![(DVec3::ZERO, DVec3::ZERO); walls.0.len()];
    each_wall_force(
        state,
        walls,
        materials,
        config.model,
        |_, k, b, touch, force| {
            let on_wall = -force;
            let point = b.x - (b.r - touch.overlap) * touch.normal;
            loads[k].0 += on_wall;
            loads[k].1 += (point - walls.0[k].reference()).cross(on_wall);
        },
    );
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
    walls: Res<Walls>,
    materials: Res<Materials>,
    config: Res<ContactConfig>,
    meshes: Res<MeshLoads>,
    mut scalars: ResMut<GlobalScalars>,
) {
    let loads = wall_loads(&state, &walls, &materials, &config);
    for &(k, ids) in &meshes.0 {
        let (f, t) = loads[k];
        for (id, v) in ids.iter().zip([f.x, f.y, f.z, t.x, t.y, t.z]) {
            scalars.set(*id, v);
        }
    }
}
