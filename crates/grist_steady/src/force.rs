//! `AddForceSteadyState` (`addforce/steadystate`, SPEC section 5): per particle and step, a
//! force that relaxes the velocity towards the steady state's `u` (with a random walk from its
//! variance), and a boundary force that keeps particles where the steady state has material.

use crate::{
    compare::{Comparison, OwnAveraging, compare_with_state_0, grid_difference},
    density::{Count, DensityCorrection, DensityField},
    target::TargetField,
    walk::{CellWalk, Fluctuation, RandomWalk, attach_fluctuations},
};
use bevy_ecs::prelude::*;
use glam::{BVec3, DVec3};
use grist_core::{
    Domain, Force, GlobalScalars, Group, Mass, ParticleId, Position, Radius, RngStream, SimClock,
    SimError, SimPlugin, SimSeed, SimStatus, SimStep, Simulation, StateRegistry, StepKey,
    StepSystems, Threads, Velocity, parallel::one_batch_per_thread, ranks::Ranks,
};
use grist_core::{PluginLabel, Region};
use grist_euler::{
    Convergence, EulerConfig, EulerField, EulerGrid, Property, average::average_cells,
};

/// Where `state_0` comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum StateSource {
    /// The time averages of a `SteadyState` (or `TemporalAverage`) system of the same run, read
    /// live: the field is refreshed whenever that system evaluates.
    System(String),
    /// A fixed field (from a state file).
    Field(Box<TargetField>),
}

/// `force_boundary_vf: Yes(limit, factor)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryForce {
    /// Volume fraction below which a cell counts as outside the material, in [0, 1].
    pub limit: f64,
    /// Acceleration towards each neighbouring cell with material, m/s² (the reference
    /// recommends 1–5 times gravity).
    pub factor: f64,
}

/// Configuration of one forcing system.
#[derive(Clone, Debug, PartialEq)]
pub struct AddForceConfig {
    /// Identifier.
    pub id: String,
    /// Only particles of this group; `None`: all.
    pub group: Option<Group>,
    /// Only particles inside; `None`: everywhere.
    pub region: Option<Region>,
    /// The steady state.
    pub state_0: StateSource,
    /// `fvf` in [0, 1]: the fraction of the velocity error removed per step.
    pub force_vel_factor: f64,
    /// The random walk: none, white (from the velocity variance) or correlated (from the
    /// sampled diffusivity).
    pub random_walk: RandomWalk,
    /// Trilinear interpolation of the cell fields instead of the holding cell's values.
    pub interpolate: bool,
    /// The boundary force, if on.
    pub boundary: Option<BoundaryForce>,
    /// The own averaging on `state_0`'s grid and its comparison with `state_0`, if on.
    pub averaging: Option<OwnAveraging>,
    /// The density correction, if on.
    pub density: Option<DensityCorrection>,
}

impl AddForceConfig {
    /// Checks the keywords; errors name `<at>.<keyword>`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        let f = self.force_vel_factor;
        if !(0.0..=1.0).contains(&f) {
            return Err(SimError::config(
                format!("{at}.force_vel_factor"),
                format!("must be in [0, 1], got {f}"),
            ));
        }
        if let Some(b) = self.boundary {
            if !(0.0..=1.0).contains(&b.limit) {
                return Err(SimError::config(
                    format!("{at}.force_boundary_vf[0]"),
                    format!("the limit must be in [0, 1], got {}", b.limit),
                ));
            }
            if !b.factor.is_finite() {
                return Err(SimError::config(
                    format!("{at}.force_boundary_vf[1]"),
                    format!("the factor must be finite (m/s²), got {}", b.factor),
                ));
            }
        }
        if let Some(r) = &self.region {
            r.validate(&format!("{at}.region"))?;
        }
        if let Some(d) = self.density {
            if !(d.diffusivity.is_finite() && d.diffusivity >= 0.0) {
                return Err(SimError::config(
                    format!("{at}.force_density_vf[0]"),
                    format!("the diffusivity must be >= 0 m²/s, got {}", d.diffusivity),
                ));
            }
            if !(d.time.is_finite() && d.time > 0.0) {
                return Err(SimError::config(
                    format!("{at}.force_density_vf[1]"),
                    format!("the time must be > 0 s, got {}", d.time),
                ));
            }
        }
        if let Some(a) = &self.averaging {
            if a.properties.contains(&Property::Diffusivity) {
                return Err(SimError::config(
                    format!("{at}.properties"),
                    "`Diffusivity` cannot be compared with state_0: the own averaging has no particle windows",
                ));
            }
            self.own_euler_config(a).validate(at)?;
            a.test.validate(at, a.properties.len())?;
        }
        Ok(())
    }

    /// The averaging system of the own averaging `a`: instantaneous cell averages with this
    /// system's id and region.
    fn own_euler_config(&self, a: &OwnAveraging) -> EulerConfig {
        EulerConfig {
            region: self.region.clone(),
            deposition: a.deposition,
            cell_volume_correction: a.cell_volume_correction,
            ..EulerConfig::new(self.id.clone(), a.nevery, a.cell_size, a.properties.clone())
        }
    }
}

/// The state of one forcing system, on its own entity.
#[derive(Component, Debug)]
pub struct SteadyTarget {
    /// The configuration.
    pub config: AddForceConfig,
    /// Where its keywords are (`systems[3]`, [`Simulation::at`]): its run-time errors name
    /// them under it.
    pub at: String,
    /// The field in use (`None` until a live source has evaluated).
    pub field: Option<TargetField>,
    /// The live volume fraction and drift of the density correction.
    pub density: DensityField,
    /// The evaluation count of a live source when the field was last taken from it.
    pub seen: Option<u64>,
    /// The correlated walk's per-cell update for the field in use and the time step
    /// (rebuilt from them when either changes; not saved).
    pub walk: Option<CellWalk>,
    /// Per cell of the field in use, with the boundary force: which of it and its 26
    /// neighbours hold material (`vf ≥ limit`, [`material_around`]), so that a particle
    /// that moves into one of them gets no boundary force (rebuilt with the field; not saved).
    pub around: Option<Vec<u32>>,
}

impl SteadyTarget {
    /// With a live `state_0`, takes the field from its system when that has evaluated since
    /// the last time (the walk's and the boundary force's tables are then rebuilt). `false`
    /// while there is no field to force with; an error when the system cannot give one.
    fn take_live_field(&mut self, fields: &Query<&EulerField>) -> Result<bool, SimError> {
        let StateSource::System(id) = &self.config.state_0 else {
            return Ok(true);
        };
        let Some(f) = fields.iter().find(|f| f.config.id == *id) else {
            return Ok(false);
        };
        if self.seen == Some(f.evaluations) {
            return Ok(true);
        }
        let at = format!("{}.state_0", self.at);
        let Some(t) = &f.temporal else {
            return Err(SimError::config(at, format!("`{id}` has no time averages")));
        };
        let field = TargetField::from_temporal(&f.grid, &f.layout, t, self.config.random_walk)
            .map_err(|p| SimError::config(at, format!("`{id}` does not average `{p}`")))?;
        self.field = Some(field);
        self.walk = None;
        self.around = None;
        self.seen = Some(f.evaluations);
        Ok(true)
    }

    /// Builds what the step's force reads besides the field, where missing: the correlated
    /// walk's table for `dt` (s), with the step's random key `key`, and the boundary force's
    /// mask. Returns the grid's wrapping axes in `domain`, or `None` without a field.
    fn prepare_tables(&mut self, dt: f64, key: StepKey, domain: &Domain) -> Option<BVec3> {
        let field = self.field.as_ref()?;
        let c = &self.config;
        if c.random_walk == RandomWalk::Correlated && self.walk.as_ref().is_none_or(|w| w.dt != dt)
        {
            self.walk = Some(CellWalk::new(field, dt));
        }
        if let Some(w) = &mut self.walk {
            w.key = key;
        }
        let wrap = wrapping_axes(&field.grid, domain);
        if let Some(b) = c.boundary
            && self.around.is_none()
        {
            self.around = Some(material_around(field, b.limit, wrap));
        }
        Some(wrap)
    }
}

/// Adds one forcing system to the `PostForce` phase.
#[derive(Clone, Debug, PartialEq)]
pub struct AddForcePlugin(pub AddForceConfig);

impl SimPlugin for AddForcePlugin {
    /// Across processes: each particle's force is its own, the density correction's count
    /// is summed over the processes, the averaging gathers every process's samples, and a
    /// correlated walk's fluctuation travels with its particle between processes.
    fn across_ranks(&self) -> bool {
        true
    }

    fn label(&self) -> PluginLabel {
        PluginLabel::of::<Self>().with_id(&self.0.id)
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let c = &self.0;
        let at = sim.at();
        c.validate(&at)?;
        let field = match &c.state_0 {
            StateSource::Field(t) => Some((**t).clone()),
            StateSource::System(_) => None,
        };
        let owner = sim
            .world_mut()
            .spawn(SteadyTarget {
                config: c.clone(),
                at: at.clone(),
                field,
                density: DensityField::default(),
                seen: None,
                walk: None,
                around: None,
            })
            .id();
        sim.save_state(
            format!("forcing:{}", c.id),
            crate::saved::TARGET_VERSION,
            crate::saved::TargetState { owner },
        )?;
        let force = (move || owner).pipe(apply_steady_force);
        if c.random_walk == RandomWalk::Correlated {
            // One section for the fluctuations of every correlated forcing.
            sim.world_mut()
                .get_resource_or_init::<StateRegistry>()
                .register_once(
                    "fluctuations",
                    crate::saved::FLUCTUATION_VERSION,
                    crate::saved::FluctuationState,
                );
            sim.add_systems_in(
                SimStep,
                StepSystems::PostForce,
                (attach_fluctuations, force).chain(),
            );
            // A particle that moves to another process takes its fluctuation along.
            grist_dem::contact::travel::Travelling::register(
                sim.world_mut(),
                crate::walk::FLUCTUATION_TRAVELS,
            );
        } else {
            sim.add_systems_in(SimStep, StepSystems::PostForce, force);
        }
        if let Some(a) = &c.averaging {
            let own = self.spawn_own_averaging(sim.world_mut(), a, owner, &at)?;
            sim.add_systems_in(
                SimStep,
                StepSystems::Measure,
                (
                    (move || own).pipe(average_cells),
                    (move || owner).pipe(compare_with_state_0),
                )
                    .chain(),
            );
        }
        Ok(())
    }
}

impl AddForcePlugin {
    /// Spawns the own averaging's grid, checked against `state_0`'s grid and properties,
    /// and the comparison's scalars on `owner`; returns the grid entity. Errors name the
    /// keywords under `at`.
    fn spawn_own_averaging(
        &self,
        world: &mut World,
        a: &OwnAveraging,
        owner: Entity,
        at: &str,
    ) -> Result<Entity, SimError> {
        let c = &self.0;
        let (grid, layout) = match &c.state_0 {
            StateSource::Field(t) => (t.grid, t.reference.as_ref().map(|r| r.layout.clone())),
            StateSource::System(id) => {
                let mut q = world.query::<&EulerField>();
                let f = q.iter(world).find(|f| f.config.id == *id).ok_or_else(|| {
                    SimError::config(
                        format!("{at}.state_0"),
                        format!(
                            "`{id}` must come before `{}` in the systems list when it averages its own properties",
                            c.id
                        ),
                    )
                })?;
                (f.grid, Some(f.layout.clone()))
            }
        };
        if let Some(layout) = &layout
            && let Some(p) = a.properties.iter().find(|p| layout.offset(**p).is_none())
        {
            return Err(SimError::config(
                format!("{at}.properties"),
                format!("`{p:?}` is not averaged by state_0, so it cannot be compared"),
            ));
        }
        let own_config = c.own_euler_config(a);
        let key = a.cell_size.keyword();
        let own_grid = EulerGrid::for_world(world, a.cell_size, c.region.as_ref(), at)?;
        if let Some(why) = grid_difference(&own_grid, &grid) {
            let over = match c.region {
                Some(_) => format!("`{at}.region`"),
                None => "`domain`".to_owned(),
            };
            return Err(SimError::config(
                format!("{at}.{key}"),
                format!("over {over}, {why}"),
            ));
        }
        let own = EulerField::spawn(world, &own_config, at)?;
        let mut scalars = world.resource_mut::<GlobalScalars>();
        let converged = scalars.register(format!("{}.converged", c.id));
        let ratios = a
            .properties
            .iter()
            .map(|p| scalars.register(format!("{}.{}.ratio", c.id, p.name())))
            .collect();
        world.entity_mut(owner).insert(Comparison {
            field: Some(own),
            convergence: Convergence::new(a.properties.len()),
            scalars: (converged, ratios),
        });
        Ok(own)
    }
}

/// What the forcing reads and writes of a particle.
pub type Forced = (
    &'static ParticleId,
    &'static Position,
    &'static Velocity,
    &'static Mass,
    &'static Radius,
    &'static mut Force,
    Option<&'static Group>,
    Option<&'static mut Fluctuation>,
);

/// The forcing system of the target entity `owner`.
pub fn apply_steady_force(
    In(owner): In<Entity>,
    clock: Res<SimClock>,
    seed: Res<SimSeed>,
    mut particles: Query<Forced>,
    counted: Query<(&Position, &Radius, Option<&Group>)>,
    mut targets: Query<&mut SteadyTarget>,
    fields: Query<&EulerField>,
    mut status: ResMut<SimStatus>,
    (threads, domain, ranks): (Res<Threads>, Res<Domain>, Option<Res<Ranks>>),
) {
    let ranks = ranks.as_deref();
    let Ok(mut target) = targets.get_mut(owner) else {
        return;
    };
    match target.take_live_field(&fields) {
        Ok(true) => {}
        Ok(false) => return,
        Err(e) => return status.fail(e),
    }
    let target = &mut *target;
    let key = StepKey::new(seed.0, clock.step, RngStream::RandomWalk);
    let Some(wrap) = target.prepare_tables(clock.dt, key, &domain) else {
        return;
    };
    let Some(field) = &target.field else {
        return;
    };
    let (c, dt) = (&target.config, clock.dt);
    let walk = target.walk.as_ref();
    let selected = |x: DVec3, g: Option<&Group>| {
        c.group
            .is_none_or(|want| g.copied().unwrap_or_default() == want)
            && c.region.as_ref().is_none_or(|r| r.contains(x))
    };
    let finder = field.grid.finder();
    let scale = DensityField::scale(field.grid.cell_volume());
    let counted = || {
        counted
            .iter()
            .filter(|(x, _, g)| selected(x.0, *g))
            .map(|(x, r, _)| (x.0, r.0))
    };
    let density = &mut target.density;
    if let Some(d) = c.density {
        density.prepare(field, d, dt, counted, ranks);
    }
    let (drift, mut count) = density.drift_and_count(scale);
    let mut shared = StepForce::new(field, c, (seed.0, clock.step), dt);
    shared.walk = walk;
    shared.around = target.around.as_deref();
    shared.wrap = wrap;
    shared.drift = c.density.map(|_| drift);
    // Each particle's force depends on that particle alone: any split over threads gives
    // the same bits.
    let force = |(id, x, v, m, _, mut f, g, eta): ForcedItem| {
        if !selected(x.0, g) {
            return None;
        }
        let (force, home) = shared.on_parts(id.0, &x.0, &v.0, m.0, eta.map(Mut::into_inner));
        f.0 += force;
        home
    };
    let parallel = threads.parallel_pass(particles.iter().len());
    let counting = c.density.is_some().then_some(&mut count);
    if force_pass(&mut particles, parallel, force, counting) {
        // The same count as the serial pass's, in fixed point.
        count.all(&finder, counted());
    }
    if let (Some(ranks), Some(_)) = (ranks, c.density) {
        // Every process's particles, so that the count of the step before is the whole bed's.
        ranks.sum_counts(&mut target.density.volume);
    }
}

/// Runs `force` on every particle, over threads when `parallel`; with `count`, counts each
/// particle into the cell `force` returns, in the same pass when it is serial. Returns
/// whether the count is still to be made (a parallel pass does not count).
fn force_pass(
    particles: &mut Query<Forced>,
    parallel: bool,
    force: impl Fn(ForcedItem) -> Option<usize> + Sync,
    count: Option<&mut Count<'_>>,
) -> bool {
    match (parallel, count) {
        (true, count) => {
            particles
                .par_iter_mut()
                .batching_strategy(one_batch_per_thread())
                .for_each(|p| {
                    force(p);
                });
            count.is_some()
        }
        (false, Some(count)) => {
            for p in particles.iter_mut() {
                let r = p.4.0;
                if let Some(k) = force(p) {
                    count.add(k, r);
                }
            }
            false
        }
        (false, None) => {
            particles.iter_mut().for_each(|p| {
                force(p);
            });
            false
        }
    }
}

/// One item of the [`Forced`] query.
type ForcedItem<'a> = (
    &'a ParticleId,
    &'a Position,
    &'a Velocity,
    &'a Mass,
    &'a Radius,
    Mut<'a, Force>,
    Option<&'a Group>,
    Option<Mut<'a, Fluctuation>>,
);

pub use crate::step::{
    Particle, StepForce, boundary_force, material_around, neighbour_bit, steady_force,
    wrapping_axes,
};

#[cfg(test)]
mod tests;
