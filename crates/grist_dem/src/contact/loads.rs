//! The load the particles put on each mesh wall: the total force (N) and the torque about the
//! mesh's centre (N·m), published as the global scalars `<id>.fx`, `.fy`, `.fz`, `.tx`, `.ty`,
//! `.tz` for `thermo.csv` (LIGGGHTS `fix mesh/surface/stress`).
//!
//! The force kernel leaves each particle's load on each mesh in a per-slot row (minus its
//! wall contact force, applied at the contact point); the totals add the rows of the owned
//! particles exactly ([`ExactSum`]), and over the processes of a decomposed run, so they have
//! the same bits on any number of threads and processes. The per-triangle loads of a mesh
//! dump are recomputed from the contact state and the histories the force phase left, as the
//! virial is, and summed exactly per triangle in the same way. The rolling-resistance torque
//! is not included in the mesh's torque.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{GlobalScalars, exact_sum::ExactSum, ranks::Ranks};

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
/// (N·m) the contacts of the last force phase put on it: the force kernel's loads of the
/// owned slots, summed exactly, over every process of `ranks` when it is given (a
/// collective): the same bits on any number of threads and processes.
pub fn mesh_loads(
    state: &ContactState,
    meshes: usize,
    ranks: Option<&Ranks>,
) -> Vec<(DVec3, DVec3)> {
    let mut sums = vec![ExactSum::default(); 6 * meshes];
    if meshes > 0 {
        let rows = state.mesh_loads.chunks_exact(meshes).take(state.len());
        for (_, row) in rows.enumerate().filter(|(s, _)| !state.is_ghost(*s)) {
            for (total, [f, t]) in sums.chunks_exact_mut(6).zip(row) {
                add_exactly(&mut total[..3], *f);
                add_exactly(&mut total[3..], *t);
            }
        }
    }
    if let Some(ranks) = ranks {
        ranks.sum_exact_each(&mut sums);
    }
    (sums.chunks_exact(6))
        .map(|s| (value_of(&s[..3]), value_of(&s[3..])))
        .collect()
}

/// Adds the three components of `v` to the three sums of `to`.
fn add_exactly(to: &mut [ExactSum], v: DVec3) {
    for (sum, c) in to.iter_mut().zip(v.to_array()) {
        sum.add(c);
    }
}

/// The vector of three sums, each rounded once.
fn value_of(s: &[ExactSum]) -> DVec3 {
    DVec3::new(s[0].value(), s[1].value(), s[2].value())
}

/// Per wall, the force (N) the contacts of `state` put on each of its triangles, in the
/// mesh's triangle order (empty for a wall that is not a mesh); a contact counts on the
/// triangle its closest point lies on. The owned slots' forces are summed exactly per
/// triangle, over every process of `ranks` when it is given (a collective).
pub fn triangle_forces(
    state: &ContactState,
    walls: &Walls,
    materials: &Materials,
    config: &ContactConfig,
    ranks: Option<&Ranks>,
) -> Vec<Vec<DVec3>> {
    let triangles: Vec<usize> = (walls.0.iter())
        .map(|w| match &w.shape {
            WallShape::Mesh { mesh, .. } => mesh.len(),
            _ => 0,
        })
        .collect();
    let mut touched: Vec<[u64; 5]> = Vec::new();
    each_wall_force(state, walls, materials, config.model, |s, k, _, t, f| {
        if (t.triangle as usize) < triangles[k] && !state.is_ghost(s) {
            let [x, y, z] = (-f).to_array().map(f64::to_bits);
            touched.push([k as u64, u64::from(t.triangle), x, y, z]);
        }
    });
    if let Some(ranks) = ranks {
        let mine: Vec<u64> = touched.iter().flatten().copied().collect();
        let all = ranks.gather_words(&mine);
        touched = (all.iter().flat_map(|w| w.chunks_exact(5)))
            .map(|c| [c[0], c[1], c[2], c[3], c[4]])
            .collect();
    }
    touched.sort_unstable_by_key(|c| (c[0], c[1]));
    let mut forces: Vec<Vec<DVec3>> = triangles.iter().map(|&n| vec![DVec3::ZERO; n]).collect();
    for group in touched.chunk_by(|a, b| a[..2] == b[..2]) {
        let mut sum = <[ExactSum; 3]>::default();
        for c in group {
            add_exactly(
                &mut sum,
                DVec3::from_array([c[2], c[3], c[4]].map(f64::from_bits)),
            );
        }
        forces[group[0][0] as usize][group[0][1] as usize] = value_of(&sum);
    }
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
    ranks: Option<Res<Ranks>>,
) {
    let loads = mesh_loads(&state, meshes.0.len(), ranks.as_deref());
    for (ids, (f, t)) in meshes.0.iter().zip(loads) {
        for (id, v) in ids.iter().zip([f.x, f.y, f.z, t.x, t.y, t.z]) {
            scalars.set(*id, v);
        }
    }
}
