//! `AddForceSteadyState` (`addforce/steadystate`, SPEC section 5): per particle and step, a
//! force that relaxes the velocity towards the steady state's `u` (with a random walk from its
//! variance), and a boundary force that keeps particles where the steady state has material.

use crate::{
    compare::{Comparison, OwnAveraging, compare_with_state_0, grid_difference},
    density::{DensityCorrection, DensityField},
    fluctuation::OuStep,
    target::TargetField,
    walk::{CellWalk, Fluctuation, RandomWalk, advance_with, attach_fluctuations, normal3},
};
use bevy_ecs::prelude::*;
use glam::{DVec3, IVec3, UVec3};
use grist_core::{
    CounterRng, Force, GlobalScalars, Group, Mass, ParticleId, Position, Radius, RngStream,
    SimClock, SimError, SimPlugin, SimSeed, SimStatus, SimStep, Simulation, StepKey, StepSystems,
    Threads, Velocity, parallel::one_batch_per_thread,
};
use grist_dem::Region;
use grist_euler::{
    Convergence, EulerConfig, EulerField, EulerGrid, Property, average::average_cells,
    grid::CellFinder,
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
            id: self.id.clone(),
            nevery: a.nevery,
            cell_size: a.cell_size,
            region: self.region.clone(),
            properties: a.properties.clone(),
            deposition: a.deposition,
            cell_volume_correction: a.cell_volume_correction,
            temporal: None,
            steady: None,
            display_proposed_values: false,
            diffusivity_window: None,
        }
    }
}

/// The state of one forcing system, on its own entity.
#[derive(Component, Debug)]
pub struct SteadyTarget {
    /// The configuration.
    pub config: AddForceConfig,
    /// The field in use (`None` until a live source has evaluated).
    pub field: Option<TargetField>,
    /// The live volume fraction and drift of the density correction.
    pub density: DensityField,
    /// The evaluation count of a live source when the field was last taken from it.
    pub seen: Option<u64>,
    /// The correlated walk's per-cell update for the field in use and the time step
    /// (rebuilt from them when either changes; not saved).
    pub walk: Option<CellWalk>,
    /// Per cell of the field in use, with the boundary force: whether it and its 26
    /// neighbours all hold material (`vf ≥ limit`), so that a particle there that moves less
    /// than a cell in a step gets no boundary force (rebuilt with the field; not saved).
    pub interior: Option<Vec<bool>>,
}

/// Adds one forcing system to the `PostForce` phase.
#[derive(Clone, Debug, PartialEq)]
pub struct AddForcePlugin(pub AddForceConfig);

impl SimPlugin for AddForcePlugin {
    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let c = &self.0;
        c.validate(&c.id)?;
        let field = match &c.state_0 {
            StateSource::Field(t) => Some((**t).clone()),
            StateSource::System(_) => None,
        };
        let owner = sim
            .world_mut()
            .spawn(SteadyTarget {
                config: c.clone(),
                field,
                density: DensityField::default(),
                seen: None,
                walk: None,
                interior: None,
            })
            .id();
        let force = (move || owner).pipe(apply_steady_force);
        if c.random_walk == RandomWalk::Correlated {
            sim.add_systems_in(
                SimStep,
                StepSystems::PostForce,
                (attach_fluctuations, force).chain(),
            );
        } else {
            sim.add_systems_in(SimStep, StepSystems::PostForce, force);
        }
        if let Some(a) = &c.averaging {
            let own = self.spawn_own_averaging(sim.world_mut(), a, owner)?;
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
    /// and the comparison's scalars on `owner`; returns the grid entity.
    fn spawn_own_averaging(
        &self,
        world: &mut World,
        a: &OwnAveraging,
        owner: Entity,
    ) -> Result<Entity, SimError> {
        let c = &self.0;
        let (grid, layout) = match &c.state_0 {
            StateSource::Field(t) => (t.grid, t.reference.as_ref().map(|r| r.layout.clone())),
            StateSource::System(id) => {
                let mut q = world.query::<&EulerField>();
                let f = q.iter(world).find(|f| f.config.id == *id).ok_or_else(|| {
                    SimError::config(
                        format!("{}.state_0", c.id),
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
                format!("{}.properties", c.id),
                format!("`{p:?}` is not averaged by state_0, so it cannot be compared"),
            ));
        }
        let own_config = c.own_euler_config(a);
        let key = a.cell_size.keyword();
        let own_grid = EulerGrid::for_world(world, a.cell_size, c.region.as_ref(), &c.id)?;
        if let Some(why) = grid_difference(&own_grid, &grid) {
            let over = match c.region {
                Some(_) => format!("`{}.region`", c.id),
                None => "`domain`".to_owned(),
            };
            return Err(SimError::config(
                format!("{}.{key}", c.id),
                format!("over {over}, {why}"),
            ));
        }
        let own = EulerField::spawn(world, &own_config)?;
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
    mut targets: Query<&mut SteadyTarget>,
    fields: Query<&EulerField>,
    mut status: ResMut<SimStatus>,
    threads: Res<Threads>,
) {
    let Ok(mut target) = targets.get_mut(owner) else {
        return;
    };
    if let StateSource::System(id) = &target.config.state_0 {
        let Some(f) = fields.iter().find(|f| f.config.id == *id) else {
            return;
        };
        if target.seen != Some(f.evaluations) {
            let Some(t) = &f.temporal else {
                status.fail(SimError::config(
                    format!("{}.state_0", target.config.id),
                    format!("`{id}` has no time averages"),
                ));
                return;
            };
            match TargetField::from_temporal(&f.grid, &f.layout, t, target.config.random_walk) {
                Ok(field) => {
                    target.field = Some(field);
                    target.walk = None;
                    target.interior = None;
                }
                Err(p) => {
                    status.fail(SimError::config(
                        format!("{}.state_0", target.config.id),
                        format!("`{id}` does not average `{p}`"),
                    ));
                    return;
                }
            }
            target.seen = Some(f.evaluations);
        }
    }
    let target = &mut *target;
    let Some(field) = &target.field else {
        return;
    };
    let c = &target.config;
    let dt = clock.dt;
    if c.random_walk == RandomWalk::Correlated && target.walk.as_ref().is_none_or(|w| w.dt != dt) {
        target.walk = Some(CellWalk::new(field, dt));
    }
    if let Some(w) = &mut target.walk {
        w.key = StepKey::new(seed.0, clock.step, RngStream::RandomWalk);
    }
    if let Some(b) = c.boundary
        && target.interior.is_none()
    {
        target.interior = Some(interior_cells(field, b.limit));
    }
    let walk = target.walk.as_ref();
    let selected = |x: DVec3, g: Option<&Group>| {
        c.group
            .is_none_or(|want| g.copied().unwrap_or_default() == want)
            && c.region.as_ref().is_none_or(|r| r.contains(x))
    };
    let finder = field.grid.finder();
    if let Some(d) = c.density {
        let density = &mut target.density;
        if density.vf.len() != field.grid.len() {
            *density = DensityField::new(&field.grid);
        }
        density.clear();
        let scale = DensityField::scale(field.grid.cell_volume());
        for (_, x, _, _, r, _, g, _) in &particles {
            if selected(x.0, g)
                && let Some(k) = finder.cell_of(x.0)
            {
                density.count(k, r.0, scale);
            }
        }
        density.update(&field.grid, &field.filled, &field.vf, d, dt);
    }
    let mut shared = StepForce::new(field, c, (seed.0, clock.step), dt);
    shared.walk = walk;
    shared.interior = target.interior.as_deref();
    shared.drift = c.density.map(|_| target.density.drift.as_slice());
    // Each particle's force depends on that particle alone: any split over threads gives
    // the same bits.
    let force = |(id, x, v, m, _, mut f, g, eta): ForcedItem| {
        if !selected(x.0, g) {
            return;
        }
        let particle = Particle {
            id: id.0,
            x: x.0,
            v: v.0,
            m: m.0,
        };
        f.0 += shared.on(particle, eta.map(Mut::into_inner));
    };
    if threads.parallel_pass(particles.iter().len()) {
        particles
            .par_iter_mut()
            .batching_strategy(one_batch_per_thread())
            .for_each(force);
    } else {
        particles.iter_mut().for_each(force);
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

/// One particle as the forcing sees it (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// `ParticleId`.
    pub id: u64,
    /// Position, m.
    pub x: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
    /// Mass, kg.
    pub m: f64,
}

/// What the force on every particle of one step shares: the field, the keywords, the cell
/// lookup and the step's constants, computed once per step.
#[derive(Clone, Copy)]
pub struct StepForce<'a> {
    /// The field in use.
    pub field: &'a TargetField,
    /// The keywords.
    pub config: &'a AddForceConfig,
    /// The correlated walk's per-cell update, when that walk is on.
    pub walk: Option<&'a CellWalk>,
    /// The density correction's drift per cell, m/s, when it is on.
    pub drift: Option<&'a [DVec3]>,
    /// Per cell, whether the boundary force is zero for any move of less than a cell
    /// ([`interior_cells`]); `None`: always evaluate it.
    pub interior: Option<&'a [bool]>,
    /// The run's seed and the step, for the random walk.
    pub rng: (u64, u64),
    /// Timestep, s.
    pub dt: f64,
    finder: CellFinder,
    inv_dt: f64,
}

impl<'a> StepForce<'a> {
    /// The step's shared part of the force of `config` on the field `field`.
    pub fn new(
        field: &'a TargetField,
        config: &'a AddForceConfig,
        rng: (u64, u64),
        dt: f64,
    ) -> Self {
        Self {
            field,
            config,
            walk: None,
            drift: None,
            interior: None,
            rng,
            dt,
            finder: field.grid.finder(),
            inv_dt: 1.0 / dt,
        }
    }

    /// The force of SPEC section 5 on one particle `p` (N): the velocity force towards `u`
    /// (with the random walk, advancing the particle's fluctuation `eta` for the correlated
    /// one), the density correction's drift and the boundary force. The particle's cell is
    /// looked up once.
    #[inline]
    pub fn on(&self, p: Particle, eta: Option<&mut Fluctuation>) -> DVec3 {
        let (field, c) = (self.field, self.config);
        let home = self.finder.cell_of(p.x);
        let cell = home.filter(|&k| field.filled[k]);
        // The mean flow, and (only where a walk needs them) the variance and `τ`: from the
        // interpolation, or read from the particle's cell.
        let target = if c.interpolate {
            interpolated(field, p.x).map(|(u, var, tau)| (u, Some((var, tau))))
        } else {
            cell.map(|k| (field.vel[k], None))
        };
        let mut f = DVec3::ZERO;
        let per_step = c.force_vel_factor * p.m * self.inv_dt;
        if let Some((mut u, around)) = target {
            match (c.random_walk, self.walk.zip(eta)) {
                (RandomWalk::White, _) => {
                    let var = match (around, cell) {
                        (Some((var, _)), _) => var,
                        (None, Some(k)) => field.vel_var[k],
                        (None, None) => DVec3::ZERO,
                    };
                    let mut rng =
                        CounterRng::new(self.rng.0, p.id, self.rng.1, RngStream::RandomWalk);
                    u += normal3(&mut rng) * var.max(DVec3::ZERO).sqrt();
                }
                (RandomWalk::Correlated, Some((walk, eta))) => {
                    let mut rng = walk.key.particle(p.id);
                    let (eta_new, dx) = match (around, cell) {
                        (Some((var, tau)), _) => {
                            interpolated_walk(var, tau, self.dt, eta.0, &mut rng)
                        }
                        (None, Some(k)) => walk.advance(k, eta.0, &mut rng),
                        (None, None) => (eta.0, DVec3::ZERO),
                    };
                    eta.0 = eta_new;
                    u += dx * self.inv_dt;
                }
                _ => {}
            }
            f += (u - p.v) * per_step;
        }
        if let (Some(drift), Some(k)) = (self.drift, cell) {
            f += drift[k] * per_step;
        }
        if let Some(b) = c.boundary {
            let step = p.v * self.dt;
            let inside = match (self.interior, home) {
                (Some(deep), Some(k)) => deep[k] && step.abs().cmplt(field.grid.h).all(),
                _ => false,
            };
            if !inside {
                let a = boundary_force_with(field, &self.finder, b, p.x, p.x + step);
                f += self.capped(a) * p.m;
            }
        }
        f
    }
}

impl StepForce<'_> {
    /// The boundary acceleration `a` (m/s²), scaled down where over one step it would move a
    /// particle by more than a quarter of the smallest cell edge (`|a|·dt² > h/4`). The
    /// reference's force is meant for DEM time steps, where `|a|·dt²` is tiny; summed over up
    /// to 26 neighbours it reaches ~10 × `factor`, and at the large steps of a contact-free
    /// run it would throw particles across the bed's surface and back (in the drum, from
    /// dt = 5 ms). The cap leaves it untouched where it is small (Grist's addition).
    #[inline]
    fn capped(&self, a: DVec3) -> DVec3 {
        let reach = a.length() * self.dt * self.dt;
        let most = 0.25 * self.field.grid.h.min_element();
        if reach > most { a * (most / reach) } else { a }
    }
}

/// Per cell of `field`: whether it and its 26 neighbours are all on the grid with a volume
/// fraction of at least `limit`. A particle in such a cell that moves less than a cell edge
/// along every axis in a step ends in one of them, where [`boundary_force`] is zero.
pub fn interior_cells(field: &TargetField, limit: f64) -> Vec<bool> {
    let g = &field.grid;
    let n = g.n.as_ivec3();
    (0..g.len())
        .map(|k| {
            let c = g.coords(k).as_ivec3();
            (-1..=1).all(|dz| {
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dx| {
                        let q = c + IVec3::new(dx, dy, dz);
                        q.cmpge(IVec3::ZERO).all()
                            && q.cmplt(n).all()
                            && field.vf[g.index(q.as_uvec3())] >= limit
                    })
                })
            })
        })
        .collect()
}

/// The correlated walk's step where the field is interpolated: the update for the
/// interpolated `σ²` (`var`) and `τ`, computed for this particle.
fn interpolated_walk(
    var: DVec3,
    tau: Option<DVec3>,
    dt: f64,
    eta: DVec3,
    rng: &mut CounterRng,
) -> (DVec3, DVec3) {
    let sigma = var.max(DVec3::ZERO).sqrt();
    let tau = tau.unwrap_or(DVec3::ZERO);
    let step = OuStep::new(DVec3::ONE, tau, dt);
    let active = DVec3::select((sigma * tau).cmpgt(DVec3::ZERO), DVec3::ONE, DVec3::ZERO);
    let (n1, n2) = (normal3(rng), normal3(rng));
    advance_with(&step, sigma, active, eta, n1, n2)
}

/// The force of SPEC section 5 on one particle `p` (N) without the density correction:
/// [`StepForce::on`] for one particle. `rng` is the run's seed and the step; `walker` is the
/// correlated walk's table and the particle's fluctuation, advanced here.
pub fn steady_force(
    field: &TargetField,
    c: &AddForceConfig,
    rng: (u64, u64),
    p: Particle,
    walker: Option<(&CellWalk, &mut Fluctuation)>,
    dt: f64,
) -> DVec3 {
    let mut step = StepForce::new(field, c, rng, dt);
    let eta = match walker {
        Some((w, eta)) => {
            step.walk = Some(w);
            Some(eta)
        }
        None => None,
    };
    step.on(p, eta)
}

/// The trilinear interpolation of `u`, its variance and (when sampled) `τ` at `x` over the
/// filled ones of the 8 nearest cell centres (weights renormalised), or `None` when none is
/// filled or `x` is outside the grid.
fn interpolated(field: &TargetField, x: DVec3) -> Option<(DVec3, DVec3, Option<DVec3>)> {
    let g = &field.grid;
    g.cell_of(x)?;
    let s = (x - g.lo) / g.h + 0.5;
    let b = s.as_ivec3() - 1;
    let frac = s - (b + 1).as_dvec3();
    let top = g.n.as_ivec3() - 1;
    let (mut u, mut var, mut tau, mut wsum) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 0.0);
    for corner in 0..8 {
        let mut w = 1.0;
        let mut cell = IVec3::ZERO;
        for a in 0..3 {
            let up = (corner >> a) & 1 == 1;
            w *= if up { frac[a] } else { 1.0 - frac[a] };
            cell[a] = (b[a] + up as i32).clamp(0, top[a]);
        }
        let k = g.index(cell.as_uvec3());
        if w > 0.0 && field.filled[k] {
            u += w * field.vel[k];
            var += w * field.vel_var[k];
            tau += w * field.tau.get(k).copied().unwrap_or(DVec3::ZERO);
            wsum += w;
        }
    }
    let sampled = !field.tau.is_empty();
    (wsum > 0.0).then(|| (u / wsum, var / wsum, sampled.then(|| tau / wsum)))
}

/// The boundary acceleration (m/s²) at a particle at `x` heading for `x_next`: when the cell
/// holding `x_next` has a volume fraction below `limit` (outside the grid counts as 0, and
/// the nearest cell inside is used), `factor` towards the centre of each of its 26 neighbours
/// whose volume fraction exceeds `limit`.
pub fn boundary_force(field: &TargetField, b: BoundaryForce, x: DVec3, x_next: DVec3) -> DVec3 {
    boundary_force_with(field, &field.grid.finder(), b, x, x_next)
}

/// [`boundary_force`] with the grid's cell lookup made once for many particles.
#[inline]
fn boundary_force_with(
    field: &TargetField,
    finder: &CellFinder,
    b: BoundaryForce,
    x: DVec3,
    x_next: DVec3,
) -> DVec3 {
    let g = &field.grid;
    let (home, vf) = match finder.cell_of(x_next) {
        Some(k) => (k, field.vf[k]),
        None => {
            let s = ((x_next - g.lo) / g.h).floor();
            let c = s.clamp(DVec3::ZERO, g.n.as_dvec3() - 1.0).as_uvec3();
            (g.index(c), 0.0)
        }
    };
    if vf >= b.limit {
        return DVec3::ZERO;
    }
    let c = g.coords(home).as_ivec3();
    let n = g.n.as_ivec3();
    let mut a = DVec3::ZERO;
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let q = c + IVec3::new(dx, dy, dz);
                if (dx, dy, dz) == (0, 0, 0) || q.cmplt(IVec3::ZERO).any() || q.cmpge(n).any() {
                    continue;
                }
                let k = g.index(UVec3::new(q.x as u32, q.y as u32, q.z as u32));
                if field.vf[k] > b.limit {
                    a += b.factor * (g.center(k) - x).normalize_or_zero();
                }
            }
        }
    }
    a
}
