//! The averaging systems: `EulerAverage` (cell averages every `nevery` steps) and
//! `TemporalAverage` (their running time averages), one plugin with an optional temporal part.

use bevy_ecs::prelude::*;
use bevy_ecs::system::SystemParam;
use glam::DVec3;
use grist_core::{
    GlobalScalars, Mass, Omega, ParticleId, PluginLabel, Position, Radius, SimClock, SimError,
    SimPlugin, SimStep, Simulation, StepSystems, Velocity,
};
use grist_dem::{
    ContactConfig, ContactState, Region,
    contact::{ContactSlot, virial::contact_virials},
};

use crate::{
    accumulate::{Accumulator, Deposit, Sample},
    cells::*,
    diffusivity::{Seen, Tracks},
    grid::EulerGrid,
    property::{Layout, Property},
    steady::Steady,
    temporal::Temporal,
};

pub use crate::config::{CellSize, EulerConfig, TemporalConfig, VolumeCorrection};

/// The state of one averaging system, on its grid entity.
#[derive(Component, Debug)]
pub struct EulerField {
    /// The system's configuration.
    pub config: EulerConfig,
    /// The grid.
    pub grid: EulerGrid,
    /// Row layout of the properties.
    pub layout: Layout,
    /// Per cell: the fraction of its volume that counts.
    pub fraction: Vec<f64>,
    /// The last evaluation's values (`grid.len()` rows).
    pub current: Vec<f64>,
    /// The last evaluation's cell masses, kg.
    pub current_mass: Vec<f64>,
    /// The last evaluation's (deposition-weighted) particle counts.
    pub current_count: Vec<f64>,
    /// The running time averages (temporal systems).
    pub temporal: Option<Temporal>,
    /// The steady-state detection (steady-state systems).
    pub steady: Option<Steady>,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Step of the last evaluation.
    pub last_step: Option<u64>,
    /// `Diffusivity`: the open particle windows.
    pub(crate) tracks: Option<Tracks>,
    /// `Diffusivity`: the last evaluation's mass of the windows that ended per cell, kg.
    pub(crate) current_window_mass: Vec<f64>,
    pub(crate) window_sums: Vec<DVec3>,
    pub(crate) seen: Vec<Seen>,
    samples: Vec<Sample>,
    /// Contact virials per contact slot, then per sample (stress only).
    slot_virials: Vec<[f64; 6]>,
    virials: Vec<[f64; 6]>,
    accumulator: Accumulator,
}

impl EulerField {
    /// The value a cell reports for component `k` of its row: the time mean for temporal
    /// systems, the last evaluation otherwise.
    pub fn value(&self, cell: usize, k: usize) -> f64 {
        match &self.temporal {
            Some(t) => t.mean(cell, k),
            None => self.current[cell * self.layout.width + k],
        }
    }

    /// [`Self::value`] of every component of cell `cell`, into `out` (one row of the layout).
    pub fn row_into(&self, cell: usize, out: &mut [f64]) {
        match &self.temporal {
            Some(t) => t.mean_row(cell, out),
            None => {
                let w = self.layout.width;
                out.copy_from_slice(&self.current[cell * w..(cell + 1) * w]);
            }
        }
    }
}

/// Adds one averaging system (cells spawned at build, evaluation in the `Measure` phase).
#[derive(Clone, Debug, PartialEq)]
pub struct EulerPlugin(pub EulerConfig);

/// Fraction of each cell inside `region`, from 24³ midpoint samples in cells the region's
/// boundary cuts (cells whose corners and centre agree are taken as fully in or out).
fn region_fractions(grid: &EulerGrid, region: &Region) -> Vec<f64> {
    const S: usize = 24;
    (0..grid.len())
        .map(|c| {
            let lo = grid.center(c) - 0.5 * grid.h;
            let probe = |f: DVec3| region.contains(lo + f * grid.h);
            let corners: Vec<bool> = (0..8)
                .map(|k| {
                    probe(DVec3::new(
                        (k & 1) as f64,
                        ((k >> 1) & 1) as f64,
                        ((k >> 2) & 1) as f64,
                    ))
                })
                .chain([probe(DVec3::splat(0.5))])
                .collect();
            if corners.iter().all(|&b| b) {
                return 1.0;
            }
            let mut inside = 0usize;
            for i in 0..S {
                for j in 0..S {
                    for k in 0..S {
                        let f = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) / S as f64;
                        inside += probe(f) as usize;
                    }
                }
            }
            inside as f64 / (S * S * S) as f64
        })
        .collect()
}

impl SimPlugin for EulerPlugin {
    /// Across processes, every process averages the samples of all (`grist_euler::gathered`), so
    /// that the cells, time averages and steady-state decisions are the same everywhere.
    fn across_ranks(&self) -> bool {
        true
    }

    fn label(&self) -> PluginLabel {
        PluginLabel::of::<Self>().with_id(&self.0.id)
    }

    fn build(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let at = sim.at();
        let owner = EulerField::spawn(sim.world_mut(), &self.0, &at)?;
        sim.add_systems_in(
            SimStep,
            StepSystems::Measure,
            (move || owner).pipe(average_cells),
        );
        Ok(())
    }
}

impl EulerField {
    /// Spawns the grid entity of the averaging system `c` (with its cell entities and its
    /// published scalars) and returns it; the caller schedules [`average_cells`] for it. Its
    /// errors name the keywords under `at` ([`Simulation::at`]).
    pub fn spawn(world: &mut World, c: &EulerConfig, at: &str) -> Result<Entity, SimError> {
        c.validate(at)?;
        let grid = EulerGrid::for_world(world, c.cell_size, c.region.as_ref(), at)?;
        grid.check_memory(
            &format!("{at}.{}", c.cell_size.keyword()),
            crate::cells::bytes_per_cell(&c.properties, c.temporal.is_some(), c.steady.is_some()),
        )?;
        let layout = Layout::new(&c.properties)
            .map_err(|m| SimError::config(format!("{at}.properties"), m.to_string()))?;
        let fraction = match (&c.region, c.cell_volume_correction) {
            (Some(r), VolumeCorrection::ByRegion) => region_fractions(&grid, r),
            _ => vec![1.0; grid.len()],
        };
        let temporal = c
            .temporal
            .as_ref()
            .map(|t| Temporal::for_config(t, &c.properties, &layout, grid.len()));
        let steady = c
            .steady
            .as_ref()
            .map(|st| Steady::new(grid.len(), &layout, st.clone()));
        let tracks = match layout.has(Property::Diffusivity) {
            true => Some(crate::diffusivity::tracks_for(world, c, at)?),
            false => None,
        };
        let windows = if tracks.is_some() { grid.len() } else { 0 };
        let field = EulerField {
            steady,
            config: c.clone(),
            grid,
            current: vec![0.0; grid.len() * layout.width],
            current_mass: vec![0.0; grid.len()],
            current_count: vec![0.0; grid.len()],
            layout,
            fraction,
            temporal,
            evaluations: 0,
            last_step: None,
            tracks,
            current_window_mass: vec![0.0; windows],
            window_sums: vec![DVec3::ZERO; windows],
            seen: Vec::new(),
            samples: Vec::new(),
            slot_virials: Vec::new(),
            virials: Vec::new(),
            accumulator: Accumulator::default(),
        };
        let temporal_system = c.temporal.is_some();
        let owner = world.spawn(field).id();
        crate::cells::spawn_cells(world, owner, &grid, &c.properties, temporal_system);
        world
            .get_resource_or_init::<grist_core::StateRegistry>()
            .register(
                format!("euler:{}", c.id),
                crate::saved::FIELD_VERSION,
                crate::saved::FieldState { owner },
            )?;
        let published = Published::register(&mut world.resource_mut::<GlobalScalars>(), c);
        world.entity_mut(owner).insert(published);
        if c.properties
            .iter()
            .any(|p| matches!(p, Property::Stress | Property::Pressure))
        {
            world
                .get_resource_or_init::<grist_dem::contact::VirialRequests>()
                .0
                .push(c.nevery);
        }
        Ok(owner)
    }
}

/// What the averaging reads of a particle.
pub type Particle = (
    &'static ParticleId,
    &'static Position,
    &'static Velocity,
    &'static Omega,
    &'static Radius,
    &'static Mass,
    Option<&'static ContactSlot>,
);

/// The contact state the stress needs (absent without a contact system).
#[derive(SystemParam)]
pub struct Contacts<'w> {
    state: Option<Res<'w, ContactState>>,
    config: Option<Res<'w, ContactConfig>>,
    materials: Option<Res<'w, grist_dem::Materials>>,
    walls: Option<Res<'w, grist_dem::Walls>>,
    domain: Res<'w, grist_core::Domain>,
}

/// Indices of the global scalars a system publishes.
#[derive(Component, Clone, Debug, Default)]
pub struct Published {
    samples: Option<usize>,
    converged: Option<usize>,
    ratios: Vec<usize>,
    proposed: Vec<usize>,
}

impl Published {
    /// Registers the scalars of the system `c`: `<id>.samples` for time averages,
    /// `<id>.converged` and `<id>.<property>.ratio` for steady-state detection, and
    /// `<id>.<property>.proposed_variance` when asked for.
    fn register(scalars: &mut GlobalScalars, c: &EulerConfig) -> Self {
        let at = &c.id;
        let per_property = |scalars: &mut GlobalScalars, what: &str| -> Vec<usize> {
            c.properties
                .iter()
                .map(|p| scalars.register(format!("{at}.{}.{what}", p.name())))
                .collect()
        };
        let steady = c.steady.is_some();
        Self {
            samples: c
                .temporal
                .is_some()
                .then(|| scalars.register(format!("{at}.samples"))),
            converged: steady.then(|| scalars.register(format!("{at}.converged"))),
            ratios: match steady {
                true => per_property(scalars, "ratio"),
                false => Vec::new(),
            },
            proposed: match steady && c.display_proposed_values {
                true => per_property(scalars, "proposed_variance"),
                false => Vec::new(),
            },
        }
    }
}

/// The averaging system of the grid entity `owner`: on steps that are multiples of its
/// `nevery`, averages the particles into cells, updates the time averages and the
/// steady-state test, writes the cell entities and the global scalars.
pub fn average_cells(
    In(owner): In<Entity>,
    clock: Res<SimClock>,
    particles: Query<Particle>,
    mut fields: Query<(&mut EulerField, &Published)>,
    mut cells: Query<CellValues>,
    mut scalars: ResMut<GlobalScalars>,
    contacts: Contacts,
    ranks: Option<Res<grist_core::ranks::Ranks>>,
) {
    let Ok((mut field, published)) = fields.get_mut(owner) else {
        return;
    };
    if !clock.step.is_multiple_of(field.config.nevery) {
        return;
    }
    // The stress needs each particle's contact virial: tallied by the contact kernel on the
    // steps this system evaluates (it asked for them), else recomputed from the contact state.
    let mut kernel_virials = None;
    if field.layout.needs_stress() {
        let f = &mut *field;
        match (
            &contacts.state,
            &contacts.config,
            &contacts.materials,
            &contacts.walls,
        ) {
            (Some(state), _, _, _) if state.virials_at(clock.step).is_some() => {
                kernel_virials = state.virials_at(clock.step);
            }
            (Some(state), Some(config), Some(materials), Some(walls)) => contact_virials(
                state,
                &contacts.domain,
                materials,
                walls,
                config.model,
                &mut f.slot_virials,
            ),
            _ => f.slot_virials.clear(),
        }
    }
    match ranks.as_deref() {
        Some(ranks) => evaluate_gathered(&mut field, &particles, kernel_virials, ranks),
        None => evaluate(&mut field, &particles, kernel_virials),
    }
    if field.tracks.is_some() {
        if ranks.is_none() {
            crate::diffusivity::see_particles(&mut field, &particles);
        }
        crate::diffusivity::follow_windows(&mut field, clock.time(), &contacts.domain);
    }
    add_to_time_average(&mut field);
    field.last_step = Some(clock.step);
    write_cells(&field, owner, &mut cells);
    if let (Some(k), Some(t)) = (published.samples, &field.temporal) {
        scalars.set(k, t.samples as f64);
    }
    if let (Some(k), Some(st)) = (published.converged, &field.steady) {
        scalars.set(k, if st.convergence.converged { 1.0 } else { 0.0 });
        for (k, r) in published.ratios.iter().zip(&st.convergence.ratios) {
            scalars.set(*k, *r);
        }
        for (k, r) in published.proposed.iter().zip(&st.proposed) {
            scalars.set(*k, *r);
        }
    }
}

/// A particle as the averaging sees it, with its contact virial (J) when `stress`.
#[inline]
fn sample_of(
    (id, x, v, w, r, m, slot): bevy_ecs::query::QueryItem<'_, '_, Particle>,
    stress: bool,
    slot_virials: &[[f64; 6]],
) -> (Sample, [f64; 6]) {
    let virial = if stress {
        slot.and_then(|s| slot_virials.get(s.0 as usize))
            .copied()
            .unwrap_or_default()
    } else {
        [0.0; 6]
    };
    let p = Sample {
        id: id.0,
        x: x.0,
        v: v.0,
        w: w.0,
        r: r.0,
        m: m.0,
    };
    (p, virial)
}

/// One evaluation: average (streamed from the query when it yields particles in id order,
/// gathered and sorted otherwise), and (temporal systems) add the sample.
fn evaluate(
    field: &mut EulerField,
    particles: &Query<Particle>,
    kernel_virials: Option<&[[f64; 6]]>,
) {
    let f = &mut *field;
    let slot_virials = kernel_virials.unwrap_or(&f.slot_virials);
    let stress = f.layout.needs_stress();
    let to = Deposit::new(&f.grid, f.config.deposition, stress);
    let sample = |item, slot_virials: &[[f64; 6]]| sample_of(item, stress, slot_virials);
    let region = f.config.region.as_ref();
    let inside = |x: &Position| region.is_none_or(|reg| reg.contains(x.0));
    let acc = &mut f.accumulator;
    acc.begin(f.grid.len(), stress);
    let mut streamed = true;
    for item in particles {
        if !inside(item.1) {
            continue;
        }
        let (p, virial) = sample(item, slot_virials);
        if acc.add(to, &p, &virial).is_err() {
            streamed = false;
            break;
        }
    }
    if streamed {
        f.accumulator
            .finish(to, &f.fraction, &f.layout, &mut f.current);
    } else {
        collect_samples(f, particles, kernel_virials);
        average_samples(f);
    }
    keep_masses(f);
}

/// A decomposed run's evaluation: this process's samples, gathered from every process
/// ([`crate::gathered`]) and averaged in id order as one process does; the gathered samples
/// are also what `Diffusivity` follows.
fn evaluate_gathered(
    field: &mut EulerField,
    particles: &Query<Particle>,
    kernel_virials: Option<&[[f64; 6]]>,
    ranks: &grist_core::ranks::Ranks,
) {
    let f = &mut *field;
    collect_samples(f, particles, kernel_virials);
    let stress = f.layout.needs_stress();
    crate::gathered::gather(ranks, &mut f.samples, &mut f.virials, stress);
    average_samples(f);
    keep_masses(f);
    if f.tracks.is_some() {
        f.seen.clear();
        (f.seen).extend(f.samples.iter().map(|p| Seen {
            id: p.id,
            x: p.x,
            v: p.v,
            m: p.m,
        }));
        f.seen.sort_unstable_by_key(|p| p.id);
    }
}

/// This process's particles inside the region, into `f.samples` (and their contact virials,
/// J, into `f.virials`: the kernel's per slot, else `f.slot_virials`).
fn collect_samples(
    f: &mut EulerField,
    particles: &Query<Particle>,
    kernel_virials: Option<&[[f64; 6]]>,
) {
    let slot_virials = kernel_virials.unwrap_or(&f.slot_virials);
    let stress = f.layout.needs_stress();
    let region = f.config.region.as_ref();
    f.samples.clear();
    f.virials.clear();
    for item in particles {
        if region.is_none_or(|reg| reg.contains(item.1.0)) {
            let (p, virial) = sample_of(item, stress, slot_virials);
            f.samples.push(p);
            f.virials.push(virial);
        }
    }
}

/// Averages `f.samples` (any order) into the current rows.
fn average_samples(f: &mut EulerField) {
    f.accumulator.average(
        &f.grid,
        &f.samples,
        &f.virials,
        f.config.deposition,
        &f.fraction,
        &f.layout,
        &mut f.current,
    );
}

/// Copies the evaluation's cell masses and counts out of the accumulator.
fn keep_masses(f: &mut EulerField) {
    for (c, (m, n)) in f
        .current_mass
        .iter_mut()
        .zip(&mut f.current_count)
        .enumerate()
    {
        *m = f.accumulator.mass(c);
        *n = f.accumulator.count(c);
    }
}

/// Ends an evaluation: (temporal systems) tests and adds the sample, and counts it.
fn add_to_time_average(f: &mut EulerField) {
    if let Some(t) = &mut f.temporal {
        if let Some(st) = &mut f.steady {
            st.check(
                &f.layout,
                t,
                &f.current,
                &f.current_mass,
                &f.current_window_mass,
            );
        }
        t.add(&f.current, &f.current_mass, &f.current_window_mass);
    }
    f.evaluations += 1;
}
