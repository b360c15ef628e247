//! Particle-particle and particle-wall contacts: linked-cell neighbour lists with a skin and the
//! Hertz-Mindlin or Hooke contact law with tangential history.

#[cfg(test)]
mod bricks_tests;
pub(crate) mod kernel;
mod lanes;
pub mod law;
pub mod loads;
mod mesh_near;
mod migrate;
mod neighbor;
pub mod ranked;
mod ranked_restart;
pub mod sort;
pub mod state;
pub mod travel;
pub mod virial;
mod wall_reach;

use bevy_ecs::prelude::*;
use grist_core::parallel::one_batch_per_thread;
use grist_core::{
    Domain, Force, Mass, Omega, ParticleId, Position, Radius, SimClock, SimError, SimPlugin,
    SimStartup, SimStatus, SimStep, Simulation, StartupSystems, StepSystems, Threads, Torque,
    Velocity,
};

pub use kernel::path::KernelPath;
pub use law::{ContactInput, ContactModel, ContactOutput};
pub use state::{ContactSlot, ContactState};

/// The whole bed's contact state of a decomposed run, for its restart file (a collective).
pub(crate) use ranked_restart::whole_state;

use crate::integrate::unmarked;
use crate::prefetch::prefetch;
use crate::{material::MaterialId, material::Materials, wall::Walls};

/// Configuration of the contact system.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct ContactConfig {
    /// Contact law. Default: `HertzMindlin`.
    pub model: ContactModel,
    /// Neighbour skin, m: pairs closer than `r_i + r_j + skin` are listed, and the list is
    /// rebuilt when any particle has moved more than `skin/2` since the last build.
    /// Default: 0.2 mm (the LIGGGHTS benchmark value, a fifth of a 1 mm grain).
    pub skin: f64,
    /// Steps between looks at the particles' storage order (LAMMPS `atom_modify sort`): at
    /// the first neighbour build after that many steps, the particle entities are put back
    /// into the neighbour list's order if it has drifted ([`sort`]). 0 never sorts. Sorting
    /// changes no value. Default: 1000.
    pub sort_every: u64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            model: ContactModel::HertzMindlin,
            skin: 2e-4,
            sort_every: 1000,
        }
    }
}

impl ContactConfig {
    /// Checks the ranges; errors name `<at>.skin` or `<at>.model.characteristic_velocity`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        if !(self.skin.is_finite() && self.skin > 0.0) {
            return Err(SimError::config(
                format!("{at}.skin"),
                format!("must be > 0 m, got {}", self.skin),
            ));
        }
        if let ContactModel::Hooke {
            characteristic_velocity: v,
        } = self.model
            && !(v.is_finite() && v > 0.0)
        {
            return Err(SimError::config(
                format!("{at}.model.characteristic_velocity"),
                format!("must be > 0 m/s, got {v}"),
            ));
        }
        Ok(())
    }
}

/// The first periodic axis of `domain` too short for the contact range `2·r_max + skin` (m):
/// `(axis, range, length)`. The neighbour cells need at least two ranges per periodic axis.
pub fn periodic_axis_too_short(
    domain: &Domain,
    r_max: f64,
    skin: f64,
) -> Option<(usize, f64, f64)> {
    let range = (2.0 * r_max + skin).max(f64::MIN_POSITIVE);
    let l = domain.length();
    (0..3)
        .find(|&a| domain.periodic[a] && range >= 0.5 * l[a])
        .map(|a| (a, range, l[a]))
}

impl ContactConfig {
    /// Checks that every periodic axis of `domain` holds two contact ranges of particles up to
    /// `r_max` (m); the error names `<at>.skin` and the domain.
    pub fn check_periodic_range(
        &self,
        at: &str,
        domain: &Domain,
        r_max: f64,
    ) -> Result<(), SimError> {
        match periodic_axis_too_short(domain, r_max, self.skin) {
            None => Ok(()),
            Some((a, range, l)) => Err(SimError::config(
                format!("{at}.skin"),
                format!(
                    "the contact range 2·r_max + skin = {range:e} m (largest radius {r_max:e} m) must be under half the periodic {} axis of `domain` ({l:e} m)",
                    ["x", "y", "z"][a]
                ),
            )),
        }
    }
}

/// Adds particle and wall contacts to a simulation.
#[derive(Clone, Debug, Default)]
pub struct ContactPlugin(pub ContactConfig);

impl SimPlugin for ContactPlugin {
    fn across_ranks(&self) -> bool {
        true
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let c = &self.0;
        c.validate("contacts")?;
        let world = sim.world_mut();
        world.insert_resource(c.clone());
        world.init_resource::<ContactState>();
        world.init_resource::<sort::StorageOrder>();
        world.init_resource::<Walls>();
        world.init_resource::<Materials>();
        if sim.world().contains_resource::<grist_core::ranks::Ranks>() {
            sim.add_systems_in(
                SimStep,
                crate::NeighborSystems::Lists,
                (ranked::update_neighbors_ranked, sort::sort_particles).chain(),
            )
            .add_systems_in(
                SimStartup,
                StartupSystems::Neighbor,
                (ranked::update_neighbors_ranked, sort::sort_particles).chain(),
            );
        } else {
            sim.add_systems_in(
                SimStep,
                crate::NeighborSystems::Lists,
                (update_neighbors, sort::sort_particles).chain(),
            )
            .add_systems_in(
                SimStartup,
                StartupSystems::Neighbor,
                (update_neighbors, sort::sort_particles).chain(),
            );
        }
        sim.add_systems_in(SimStep, StepSystems::Force, compute_contacts)
            .add_systems_in(SimStartup, StartupSystems::Force, compute_contacts);
        if loads::register(sim.world_mut()) {
            sim.add_systems_in(SimStep, StepSystems::Measure, loads::publish_mesh_loads);
        }
        Ok(())
    }
}

/// Gathers positions and velocities into the dense buffers;
/// rebuilds the neighbour list when particles were added or removed or any particle moved more
/// than half the skin since the last build. A new particle is seen by its slot
/// (`ContactSlot::NEW`) and by the count, not by change detection: particles respawned from a
/// restart file keep their slots and must not trigger a rebuild the uninterrupted run did not
/// have. Then the wall reach and the mesh neighbour lists (`wall_lists`).
pub fn update_neighbors(
    mut state: ResMut<ContactState>,
    mut particles: ParamSet<(
        Query<(&ContactSlot, &Position, &Velocity, &Omega)>,
        BuildQuery,
    )>,
    config: Res<ContactConfig>,
    domain: Res<Domain>,
    walls: Res<Walls>,
    threads: Res<Threads>,
    mut status: ResMut<SimStatus>,
) {
    let state = &mut *state;
    let mut rebuild = walls.columns() != state.n_walls
        || state.grid.is_none()
        || particles.p0().iter().len() != state.len();
    if !rebuild {
        rebuild = gather(state, particles.p0(), &domain, config.skin);
    }
    if rebuild {
        rebuild_list(
            state,
            particles.p1(),
            &domain,
            &config,
            &walls,
            *threads,
            &mut status,
        );
    }
    wall_lists(state, &walls.0, &domain, config.skin, *threads);
}

/// After the neighbour phase (with or without a build): the walls each slot can reach until
/// the next build, and the mesh neighbour lists when they no longer hold every triangle the
/// slots can touch (after a build, or once a mesh has moved half the skin). Both the
/// one-process and the decomposed neighbour phases end here.
fn wall_lists(
    state: &mut ContactState,
    walls: &[crate::wall::Wall],
    domain: &Domain,
    skin: f64,
    threads: Threads,
) {
    wall_reach::WallReach::refresh(state, walls, domain, skin);
    let meshes = walls.iter().any(|w| w.pose().is_some());
    if meshes && !state.mesh_near.valid(state, walls) {
        let mut near = std::mem::take(&mut state.mesh_near);
        near.make(state, walls, skin, threads);
        state.mesh_near = near;
    }
}

/// The particle query a neighbour build reads and writes the slots of.
type BuildQuery<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static ParticleId,
        &'static Position,
        &'static Velocity,
        &'static Omega,
        &'static Radius,
        &'static Mass,
        &'static MaterialId,
        &'static mut ContactSlot,
    ),
>;

/// Rebuilds the neighbour list of `state` from every particle of `all` and gives each its
/// new slot; a failure stops the run through `status`.
fn rebuild_list(
    state: &mut ContactState,
    mut all: BuildQuery,
    domain: &Domain,
    config: &ContactConfig,
    walls: &Walls,
    threads: Threads,
    status: &mut SimStatus,
) {
    let rows: Vec<neighbor::Gathered> = all
        .iter()
        .map(|(e, id, x, v, w, r, m, mat, slot)| {
            neighbor::Gathered::of((e, id, x, v, w, r, m, mat), slot.0)
        })
        .collect();
    match neighbor::rebuild(state, &rows, domain, config.skin, walls.columns(), threads) {
        Ok(slots) => {
            for ((.., mut slot), s) in all.iter_mut().zip(slots) {
                slot.0 = s;
            }
        }
        Err(e) => status.fail(e),
    }
}

/// How many entities ahead the gather and the force scatter prefetch their slot's records.
const AHEAD: usize = 16;

/// Copies position, velocity and angular velocity of every particle from its entity into its
/// slot; returns whether any particle moved more than half the skin since the last build (or
/// has no valid slot). Serial, in entity order: random-access `Query::get` by slot costs more
/// than the scattered writes, whose records are prefetched [`AHEAD`] entities ahead from the
/// order of the last gather (`ContactState::visit`).
pub(crate) fn gather<'a>(
    state: &mut ContactState,
    particles: impl IntoIterator<Item = (&'a ContactSlot, &'a Position, &'a Velocity, &'a Omega)>,
    domain: &Domain,
    skin: f64,
) -> bool {
    let n = state.len();
    let half_skin_sq = 0.25 * skin * skin;
    let image = domain.image();
    let mut moved = false;
    state.visit.resize(n, 0);
    let (mut jumps, mut last) = (0, u32::MAX);
    for (k, (slot, x, v, w)) in particles.into_iter().enumerate() {
        let s = slot.0 as usize;
        if s >= n || k >= n {
            return true;
        }
        if let Some(&a) = state.visit.get(k + AHEAD)
            && let (Some(b), Some(x0)) =
                (state.bodies.get(a as usize), state.x_build.get(a as usize))
        {
            prefetch(&b.x);
            prefetch(&b.w);
            prefetch(x0);
        }
        state.visit[k] = slot.0;
        jumps += (slot.0 != last.wrapping_add(1)) as usize;
        last = slot.0;
        let b = &mut state.bodies[s];
        b.x = x.0;
        b.v = v.0;
        b.w = w.0;
        moved |= image.apply(x.0 - state.x_build[s]).length_squared() > half_skin_sq;
    }
    state.visit_out_of_order = jumps as f64 > sort::DRIFT * n as f64;
    moved
}

/// The intervals (steps) of the systems that need the contact virial (the cell stress): on a
/// step one of them divides, the contact kernel also tallies each particle's virial.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct VirialRequests(pub Vec<u64>);

/// Computes contact forces and torques and adds them to the particles' `Force` and `Torque`
/// (and the contact virials, on the steps [`VirialRequests`] asks for).
///
/// The serial scatter to the entities prefetches the slots' forces 16 entities ahead only
/// when the last gather found the entities further from slot order than a sort allows (a
/// quarter of them after another than their slot predecessor, as in [`sort`]). Nearer, the
/// plain loop measured faster: by 0.3-0.7 ns a particle-step on beds of 3·10⁴ and 3·10⁶
/// beads in slot order, and by 2.5 ns on the settle run at every drift (BENCHMARKS.md,
/// session 31). A bed larger than the caches and out of order was not measured, so there it
/// still prefetches.
#[allow(clippy::too_many_arguments)]
pub fn compute_contacts(
    mut state: ResMut<ContactState>,
    requests: Option<Res<VirialRequests>>,
    mut particles: Query<(&ContactSlot, &mut Force, &mut Torque)>,
    config: Res<ContactConfig>,
    domain: Res<Domain>,
    materials: Res<Materials>,
    walls: Res<Walls>,
    clock: Res<SimClock>,
    threads: Res<Threads>,
) {
    let virial = requests.is_some_and(|r| r.0.iter().any(|&n| clock.step.is_multiple_of(n)));
    let compute = if virial {
        kernel::compute_forces::<true>
    } else {
        kernel::compute_forces::<false>
    };
    compute(
        &mut state,
        &domain,
        &materials,
        &walls.0,
        config.model,
        clock.dt,
        *threads,
    );
    state.virial_step = virial.then_some(clock.step);
    let state = &*state;
    let apply = |(slot, mut f, mut t): (&ContactSlot, Mut<Force>, Mut<Torque>)| {
        let s = slot.0 as usize;
        // A particle whose contact force is +0 in every bit is left untouched: adding +0
        // changes no value but -0, which no sum from the drift's +0 reaches.
        if state.pushed.get(s) == Some(&false) {
            return;
        }
        if let (Some(df), Some(dt)) = (state.f.get(s), state.t.get(s)) {
            let (f, t) = (unmarked(&mut f), unmarked(&mut t));
            f.0 += *df;
            t.0 += *dt;
        }
    };
    if threads.parallel_pass(state.len()) {
        particles
            .par_iter_mut()
            .batching_strategy(one_batch_per_thread())
            .for_each(apply);
    } else if !state.visit_out_of_order {
        particles.iter_mut().for_each(apply);
    } else {
        for (k, item) in particles.iter_mut().enumerate() {
            if let Some(&a) = state.visit.get(k + AHEAD)
                && state.pushed.get(a as usize) != Some(&false)
                && let (Some(f), Some(t)) = (state.f.get(a as usize), state.t.get(a as usize))
            {
                prefetch(f);
                prefetch(t);
            }
            apply(item);
        }
    }
}

/// The particle pairs currently in contact (overlapping), by id, each `(smaller, larger)`,
/// sorted; from the neighbour list, as of the last force evaluation.
pub fn pairs_in_contact(world: &World) -> Vec<(u64, u64)> {
    let Some(state) = world.get_resource::<ContactState>() else {
        return Vec::new();
    };
    let domain = world.resource::<Domain>();
    let mut out: Vec<(u64, u64)> = state
        .pairs()
        .filter(|&(i, j, _)| {
            let rs = state.bodies[i].r + state.bodies[j].r;
            domain
                .minimum_image(state.bodies[i].x - state.bodies[j].x)
                .length_squared()
                < rs * rs
        })
        .map(|(i, j, _)| state.id_pair(i, j))
        .collect();
    out.sort_unstable();
    out
}

/// Elastic energy stored in every open particle and wall contact, J (see
/// [`ContactModel::elastic_energy`]).
pub fn contact_elastic_energy(world: &World) -> f64 {
    let (Some(state), Some(config)) = (
        world.get_resource::<ContactState>(),
        world.get_resource::<ContactConfig>(),
    ) else {
        return 0.0;
    };
    let domain = world.resource::<Domain>();
    let materials = world.resource::<Materials>();
    let walls = world.resource::<Walls>();
    let mut e = 0.0;
    for (i, j, k) in state.pairs() {
        let rs = state.bodies[i].r + state.bodies[j].r;
        let dist = domain
            .minimum_image(state.bodies[i].x - state.bodies[j].x)
            .length();
        if dist < rs {
            let c = materials.pair(state.bodies[i].mat, state.bodies[j].mat);
            let r_star = state.bodies[i].r * state.bodies[j].r / rs;
            let m_star =
                state.bodies[i].m * state.bodies[j].m / (state.bodies[i].m + state.bodies[j].m);
            e += config
                .model
                .elastic_energy(c, rs - dist, r_star, m_star, state.shear[k]);
        }
    }
    let nw = state.n_walls;
    for (s, b) in state.bodies.iter().enumerate() {
        let row = state.wall_shear.get(s * nw..(s + 1) * nw).unwrap_or(&[]);
        walls.each_touch(b.x, b.r, row, |_, wall, t, shear| {
            let c = materials.pair(b.mat, wall.material.0);
            e += config.model.elastic_energy(c, t.overlap, b.r, b.m, shear);
        });
    }
    e
}
