//! Mesh neighbour lists (LIGGGHTS `fix neighlist/mesh`): per particle and mesh wall, the
//! triangles within its radius plus the skin, so that a force step tests those alone and a
//! particle far from every mesh costs nothing.
//!
//! A list is made from the particle's position at the last neighbour build and the mesh's
//! pose when the list was made. It holds every triangle the particle can touch while the
//! particle stays within half the skin of that position (the neighbour build's own test) and
//! the mesh has moved less than half the skin (the lists are remade when it has, without
//! rebuilding the pair list). A particle further from its build position than half the skin
//! in the wrapped frame (it crossed a periodic boundary since) uses the mesh's bins instead.
//! The touches are the same either way, so the lists change no bit of a run; they are not
//! saved in a restart file but remade from the build positions.

use glam::DVec3;
use grist_core::Threads;

use super::state::ContactState;
use crate::mesh::TriMesh;
use crate::wall::{Pose, Wall, WallShape};

/// The mesh neighbour lists of the slots, in compressed rows: the list of slot `s` and mesh
/// `m` (in wall order) is `tris[start[s·meshes + m]..start[s·meshes + m + 1]]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct MeshNear {
    start: Vec<u32>,
    tris: Vec<u32>,
    /// Per mesh wall, its pose when the lists were made and the radius (m) of the ball about
    /// its centre that holds it.
    poses: Vec<(Pose, f64)>,
    /// The neighbour build the lists were made for.
    build: Option<u64>,
    /// The square of half the skin, m².
    half_skin_sq: f64,
}

impl MeshNear {
    /// Whether the lists hold every triangle the slots of `state` can touch on the mesh walls
    /// of `walls` where they are now.
    pub(crate) fn valid(&self, state: &ContactState, walls: &[Wall]) -> bool {
        let mut meshes = walls.iter().filter_map(Wall::pose);
        self.build == Some(state.builds)
            && self.start.len() == state.len() * self.poses.len() + 1
            && (self.poses.iter()).all(|(from, radius)| {
                meshes
                    .next()
                    .is_some_and(|now| now.moved_since(*from, *radius).powi(2) < self.half_skin_sq)
            })
            && meshes.next().is_none()
    }

    /// The list of slot `s` on mesh `m` (among the mesh walls), when the particle at `x` (m,
    /// its position now) is still within half the skin of its build position; `None` when it
    /// is not and the mesh's bins must be searched.
    #[inline]
    pub(crate) fn list(&self, s: usize, m: usize, x: DVec3, x_build: DVec3) -> Option<&[u32]> {
        if (x - x_build).length_squared() > self.half_skin_sq {
            return None;
        }
        let k = s * self.poses.len() + m;
        Some(&self.tris[self.start[k] as usize..self.start[k + 1] as usize])
    }

    /// Remakes the lists of every slot of `state` on the mesh walls of `walls` where they are
    /// now: the triangles within `r + skin` of each slot's build position, over contiguous
    /// slot ranges on `threads`, joined in slot order.
    pub(crate) fn make(
        &mut self,
        state: &ContactState,
        walls: &[Wall],
        skin: f64,
        threads: Threads,
    ) {
        let meshes: Vec<(&TriMesh, Pose, f64)> = (walls.iter())
            .filter_map(|w| match (&w.shape, w.pose()) {
                (WallShape::Mesh { mesh, center, .. }, Some(pose)) => {
                    Some((&**mesh, pose, mesh.radius_about(*center)))
                }
                _ => None,
            })
            .collect();
        self.poses = meshes
            .iter()
            .map(|&(_, pose, radius)| (pose, radius))
            .collect();
        let n = state.len();
        let chunks = if threads.is_serial() {
            1
        } else {
            4 * threads.0
        };
        let mut outs: Vec<Lists> = (0..chunks)
            .map(|c| Lists {
                range: (n * c / chunks, n * (c + 1) / chunks),
                ..Lists::default()
            })
            .collect();
        threads.run_chunks(outs.iter_mut(), |out| {
            let (mut scratch, mut near) = (Vec::new(), Vec::new());
            for s in out.range.0..out.range.1 {
                let reach = reach(state.bodies[s].r, skin);
                for (mesh, pose, _) in &meshes {
                    mesh.near(
                        pose.to_local(state.x_build[s]),
                        reach,
                        &mut scratch,
                        &mut near,
                    );
                    out.tris.extend_from_slice(&near);
                    out.ends.push(out.tris.len() as u32);
                }
            }
        });
        self.start.clear();
        self.tris.clear();
        self.start.push(0);
        for out in &outs {
            let base = self.tris.len() as u32;
            self.start.extend(out.ends.iter().map(|e| base + e));
            self.tris.extend_from_slice(&out.tris);
        }
        self.build = Some(state.builds);
        self.half_skin_sq = 0.25 * skin * skin;
    }
}

/// The lists of a range of slots: the triangles, and the end of each (slot, mesh) list.
#[derive(Default)]
struct Lists {
    range: (usize, usize),
    tris: Vec<u32>,
    ends: Vec<u32>,
}

/// How far (m) a list reaches for a sphere of radius `r` (m) with skin `skin` (m): a hair
/// beyond `r + skin`, so that round-off in the frames cannot lose a triangle at its edge.
fn reach(r: f64, skin: f64) -> f64 {
    (r + skin) * (1.0 + 1e-9)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::TAU;

    use glam::{DQuat, DVec3};
    use grist_core::{CounterRng, RngStream};

    use crate::mesh::TriMesh;
    use crate::wall::Pose;

    /// A closed cup: a cylinder of radius 10 mm and height 20 mm in 24 segments with a floor
    /// fan, so that spheres meet faces, edges and vertices, convex and concave.
    fn cup() -> TriMesh {
        let n = 24;
        let at = |r: f64, k: usize, z: f64| {
            let a = TAU * (k % n) as f64 / n as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        };
        let tris = (0..n)
            .flat_map(|k| {
                let (a0, a1) = (at(0.01, k, 0.0), at(0.01, k + 1, 0.0));
                let (b0, b1) = (at(0.01, k, 0.02), at(0.01, k + 1, 0.02));
                [[a0, b1, a1], [a0, b0, b1], [DVec3::ZERO, a0, a1]]
            })
            .collect();
        TriMesh::new(tris).unwrap().fit_to_radius(1e-3)
    }

    fn unit(rng: &mut CounterRng) -> DVec3 {
        loop {
            let v = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
            if (0.01..1.0).contains(&v.length_squared()) {
                return v.normalize();
            }
        }
    }

    /// A sphere that moved up to half the skin from where its list was made, against a mesh
    /// that moved (shifted and turned) less than half the skin, finds among its list exactly
    /// the touches the bins give, in 20,000 random trials, many of them touching.
    #[test]
    fn a_list_holds_every_touch_while_sphere_and_mesh_move_less_than_half_the_skin() {
        let mesh = cup();
        let (r, skin) = (1e-3, 4e-4);
        let center = DVec3::new(0.0, 0.0, 0.01);
        let radius = mesh.radius_about(center);
        let mut rng = CounterRng::new(7, 0, 0, RngStream::Insertion);
        let within = |rng: &mut CounterRng, lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
        let (mut scratch, mut list, mut want, mut got) = (vec![], vec![], vec![], vec![]);
        let (mut touching, mut shorter) = (0, 0);
        for _ in 0..20_000 {
            let turn = DQuat::from_axis_angle(unit(&mut rng), within(&mut rng, 0.0, TAU));
            let from = Pose::new(unit(&mut rng) * 1e-3, center, turn);
            // The mesh moves by up to half the skin: a shift and a turn sharing it.
            let share = rng.uniform();
            let spin = DQuat::from_axis_angle(unit(&mut rng), share * 0.5 * skin / radius);
            let shift = unit(&mut rng) * (1.0 - share) * 0.5 * skin * rng.uniform();
            let to = Pose::new(from.to_world(center) - center + shift, center, spin * turn);
            if to.moved_since(from, radius) >= 0.5 * skin {
                continue;
            }
            // A build position near the cup's wall or floor, and a move of up to half the skin.
            let local = DVec3::new(
                within(&mut rng, -0.012, 0.012),
                within(&mut rng, -0.012, 0.012),
                within(&mut rng, -0.002, 0.004),
            );
            let x_build = from.to_world(local);
            let x = x_build + unit(&mut rng) * 0.5 * skin * rng.uniform();
            mesh.near(
                from.to_local(x_build),
                super::reach(r, skin),
                &mut scratch,
                &mut list,
            );
            mesh.touches(to.to_local(x), r, &mut scratch, &mut want);
            mesh.touches_among(to.to_local(x), r, &list, &mut got);
            assert_eq!(got, want, "x {x}, list {list:?}");
            touching += usize::from(!want.is_empty());
            shorter += usize::from(list.len() < scratch.len());
        }
        assert!(touching > 2_000, "only {touching} trials touched the cup");
        assert!(
            shorter > 2_000,
            "the lists were never shorter than the bins' candidates"
        );
    }
}
