//! Dense, neighbour-cell-ordered working copies of the particles and the half neighbour list
//! with its tangential history. Entities stay the source of truth: positions and velocities are
//! gathered from them every step and forces are scattered back.

use bevy_ecs::{component::Component, resource::Resource};
use glam::DVec3;
use grist_core::saved::Unfit;

use crate::grid::CellGrid;

/// A particle's index in the dense contact buffers (`NEW` until the next neighbour build).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContactSlot(pub u32);

impl ContactSlot {
    /// The slot of a particle inserted since the last neighbour build.
    pub const NEW: Self = Self(u32::MAX);
}

impl Default for ContactSlot {
    fn default() -> Self {
        Self::NEW
    }
}

/// One particle as the contact loop reads it (positions and radius first: most listed pairs
/// only need those). `repr(C)`: the vector kernel loads `[x, r]`, `[v, m]` and `w` as rows of
/// four (three) consecutive `f64`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub(crate) struct Body {
    pub x: DVec3,
    pub r: f64,
    pub v: DVec3,
    pub m: f64,
    pub w: DVec3,
    pub mat: u16,
}

/// The contact working set: particle copies in slot order (sorted by neighbour cell, then id),
/// the half neighbour list in CSR form (`nbr[first[i]..first[i+1]]` holds the partners `j > i`
/// of slot `i`), one tangential history per listed pair and per (particle, wall).
#[derive(Resource, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactState {
    pub(crate) ids: Vec<u64>,
    /// The entity of each slot (not saved: a restored world has new entities).
    #[serde(skip)]
    pub(crate) entities: Vec<bevy_ecs::entity::Entity>,
    /// Particle copies, one cache-friendly record per slot.
    pub(crate) bodies: Vec<Body>,
    /// Contact force (N) and torque (N·m) of each slot, where [`Self::pushed`] holds; read
    /// them through [`Self::force_of`].
    pub(crate) f: Vec<DVec3>,
    pub(crate) t: Vec<DVec3>,
    /// Whether the last force phase left each slot a contact force or torque other than +0 in
    /// every bit. Where it did not, the kernel wrote neither `f` nor `t` (what they hold is
    /// stale) and the force scatter skips the particle: a slot that touches nothing costs no
    /// force traffic (~240 bytes a particle-step: the dense force and torque written and read
    /// back, the entity's read and written). Empty (a state read from a file): every slot's
    /// `f` and `t` hold. Not saved: [`Self::with_forces_written`] writes the zeros first.
    #[serde(skip)]
    pub(crate) pushed: Vec<bool>,
    /// Positions at the last build, for the half-skin displacement test.
    pub(crate) x_build: Vec<DVec3>,
    pub(crate) first: Vec<u32>,
    pub(crate) nbr: Vec<u32>,
    /// Tangential history of each listed pair, from the first particle's side, m.
    pub(crate) shear: Vec<DVec3>,
    /// How the slots are split into parallel chunks.
    #[serde(skip)]
    pub(crate) plan: super::kernel::ChunkPlan,
    /// The first slot of every listed pair (for loops over pairs rather than slots), made
    /// with the plan.
    #[serde(skip)]
    pub(crate) owner: Vec<u32>,
    /// Tangential history per (slot, wall), row-major with `n_walls` columns, m.
    pub(crate) wall_shear: Vec<DVec3>,
    pub(crate) n_walls: usize,
    pub(crate) grid: Option<CellGrid>,
    pub(crate) builds: u64,
    /// Contact virial per slot, N·m, when the force phase of `virial_step` computed it.
    #[serde(skip)]
    pub(crate) virial: Vec<super::virial::Sym6>,
    #[serde(skip)]
    pub(crate) virial_step: Option<u64>,
    /// Per slot and mesh wall (in wall order), the force (N) and the torque about the mesh's
    /// reference point (N·m) the particle put on the mesh in the last force phase.
    #[serde(skip)]
    pub(crate) mesh_loads: Vec<[DVec3; 2]>,
    /// In a decomposed run, whether each slot is a ghost (a copy of another process's
    /// particle); empty in a run of one process.
    #[serde(skip)]
    pub(crate) ghost: Vec<bool>,
    /// The instruction set of the pair law (not saved: chosen for the CPU the run is on).
    #[serde(skip)]
    pub(crate) kernel: super::kernel::path::KernelPath,
    /// The vector path's working lists, one per chunk.
    #[serde(skip)]
    pub(crate) scratch: Vec<super::kernel::Scratch>,
    /// The triangles each slot can reach on each mesh wall (remade from `x_build`, not saved).
    #[serde(skip)]
    pub(crate) mesh_near: super::mesh_near::MeshNear,
    /// The planes and cylinders each slot can reach before the next build (not saved).
    #[serde(skip)]
    pub(crate) wall_reach: super::wall_reach::WallReach,
    /// The slot of each particle in the order the last gather visited the entities: the
    /// addresses the next gather and scatter prefetch ahead (a stale order costs only time).
    #[serde(skip)]
    pub(crate) visit: Vec<u32>,
    /// Whether the last gather met more than [`super::sort::DRIFT`] of the entities after one
    /// that is not their slot predecessor (the scatter then prefetches ahead).
    #[serde(skip)]
    pub(crate) visit_out_of_order: bool,
}

impl ContactState {
    /// The instruction set the pair law runs on ([`KernelPath::from_env`] unless set).
    ///
    /// [`KernelPath::from_env`]: super::KernelPath::from_env
    pub fn kernel(&self) -> super::KernelPath {
        self.kernel
    }

    /// Runs the pair law on `path` from the next force evaluation on (every path gives the
    /// same bits; a path the CPU lacks is refused and the current one kept). Returns whether
    /// `path` is now used.
    pub fn set_kernel(&mut self, path: super::KernelPath) -> bool {
        if path.supported() {
            self.kernel = path;
        }
        self.kernel == path
    }

    /// The entities of the slots, in slot order.
    pub fn entities(&self) -> &[bevy_ecs::entity::Entity] {
        &self.entities
    }

    /// Replaces the entities of the slots (after the particles were respawned from a restart
    /// file, in slot order).
    pub fn set_entities(&mut self, entities: Vec<bevy_ecs::entity::Entity>) {
        self.entities = entities;
    }

    /// Checks that the arrays fit together (as a state read from a file must before it is
    /// used): one body, force, torque and build position per slot, a CSR list over the slots
    /// with partners in range and one history per pair, one history per (slot, wall).
    pub fn check_consistency(&self) -> Result<(), Unfit> {
        let n = self.ids.len();
        let same = [
            self.bodies.len(),
            self.f.len(),
            self.t.len(),
            self.x_build.len(),
        ];
        if same.iter().any(|&l| l != n) {
            return Err(format!("contact arrays of lengths {same:?} for {n} slots").into());
        }
        if n > 0 || !self.first.is_empty() {
            if self.first.len() != n + 1 || self.first[0] != 0 {
                return Err("a neighbour list that does not cover the slots".into());
            }
            if !self.first.is_sorted() || self.first[n] as usize != self.nbr.len() {
                return Err("a neighbour list whose offsets do not fit it".into());
            }
        }
        if self.shear.len() != self.nbr.len() {
            return Err("a tangential history per pair is missing".into());
        }
        if self.nbr.iter().any(|&j| j as usize >= n) {
            return Err("a neighbour beyond the slots".into());
        }
        if self.wall_shear.len() != n.saturating_mul(self.n_walls) {
            return Err("a wall history per (slot, wall) is missing".into());
        }
        Ok(())
    }

    /// The contact force (N) and torque (N·m) of slot `s` from the last force phase.
    pub fn force_of(&self, s: usize) -> (DVec3, DVec3) {
        if self.pushed.get(s) == Some(&false) {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            (self.f[s], self.t[s])
        }
    }

    /// A copy whose `f` and `t` hold every slot's force and torque (zero where the last force
    /// phase wrote none), as a restart file stores them.
    pub(crate) fn with_forces_written(&self) -> Self {
        let mut c = self.clone();
        for (s, _) in (self.pushed.iter().enumerate()).filter(|(_, p)| !**p) {
            (c.f[s], c.t[s]) = (DVec3::ZERO, DVec3::ZERO);
        }
        c.pushed.clear();
        c
    }

    /// Whether slot `s` is a ghost (a copy of another process's particle in a decomposed
    /// run).
    pub(crate) fn is_ghost(&self, s: usize) -> bool {
        self.ghost.get(s).copied().unwrap_or(false)
    }

    /// Number of particles in the working set.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the working set is empty.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The contact virial per slot (`Σ_k b_ik ⊗ f_ik`, N·m, walls included) if the force
    /// phase of `step` computed it (a [`super::VirialRequests`] interval divides `step`).
    pub fn virials_at(&self, step: u64) -> Option<&[super::virial::Sym6]> {
        (self.virial_step == Some(step)).then_some(&self.virial[..])
    }

    /// Number of neighbour-list builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Number of pairs in the neighbour list (within `r_i + r_j + skin`).
    pub fn listed_pairs(&self) -> usize {
        self.nbr.len()
    }

    /// The particle ids of slots `i` and `j`, `(smaller, larger)`.
    pub fn id_pair(&self, i: usize, j: usize) -> (u64, u64) {
        let (a, b) = (self.ids[i], self.ids[j]);
        (a.min(b), a.max(b))
    }

    /// Iterates the listed pairs as `(slot i, slot j, pair index)`, in slot order of `i` and
    /// increasing `j > i` (the order the contact loop visits them).
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        (0..self.len()).flat_map(move |i| {
            (self.first[i] as usize..self.first[i + 1] as usize)
                .map(move |k| (i, self.nbr[k] as usize, k))
        })
    }
}
