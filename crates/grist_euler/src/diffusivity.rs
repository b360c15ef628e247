//! The `Diffusivity` property: each particle's displacement relative to the mean flow,
//! `X' = ∫ (v − u(x)) dt`, followed over windows of `T` seconds, gives per window and
//! component `X'_i² / (2T)`; its mass-weighted mean over the windows that started in a cell is
//! the cell's self-diffusivity `D_i`, m²/s (Taylor: `D = ∫ ⟨v'(0) v'(t)⟩ dt`, the growth rate
//! of the mean square fluctuating displacement once `T` exceeds the velocity correlation time).
//!
//! Choices:
//! - `X'` is the particle's true displacement (from its positions, unwrapped across periodic
//!   boundaries) less the mean flow integrated along its path with the trapezoidal rule over the
//!   averaging system's evaluations, `u` interpolated trilinearly from the cell means (the time
//!   means of a temporal system, this evaluation's otherwise). The velocity itself is never
//!   integrated, so collisions between evaluations cost no accuracy; only the mean flow, which
//!   is smooth along the path, is sampled.
//! - A window is deposited in the cell where it started: the diffusivity belongs to where a
//!   particle's spreading begins, as the forcing that uses it applies it where a particle is.
//! - The windows are staggered: a particle's window ends on the evaluations `e` with
//!   `(e + id) mod W = 0` (`W` evaluations per window), so that a `W`-th of the particles
//!   report on every evaluation and the field fills evenly. A particle's first, partial window
//!   is not counted; a window is dropped when its particle leaves the grid (or the region) or
//!   reaches a place where no neighbouring cell has mass.
//! - `diffusivity_reference` chooses what the displacement is measured against: the mean
//!   flow (`MeanFlow`, the default: Taylor's self-diffusivity), or, with `Neighbours`, the
//!   mean flow plus the motion the other particles in its cell share at each evaluation: the
//!   mass-weighted mean of their `v − u(x)` (each at its own position, so that the mean flow's
//!   gradient inside a cell still counts as flow; the particle itself left out; where it is
//!   alone in its cell, the mean flow alone). `Neighbours` leaves out the motion
//!   that a cell's particles share (in dense flows the cell velocity fluctuates about twice
//!   as much as independent particles would make it), which moves them together and does not
//!   mix them with each other: it is the spreading of a particle among its neighbours, the
//!   part that a walk of independent particles should carry.
//! - For a fluctuation of correlation time `τ` the estimate is low by about `τ/T`
//!   (`⟨X'²⟩ = 2D [T − τ (1 − e^{−T/τ})]`): choose `T` long against `τ` and short against
//!   the time a particle takes to cross the region of the flow it should describe.

use glam::{DVec3, IVec3};
use grist_core::{Domain, SimError};
use serde::{Deserialize, Serialize};

use bevy_ecs::system::Query;

use crate::{
    average::{EulerField, Particle},
    grid::EulerGrid,
    property::Property,
};

/// What a particle's fluctuating displacement is measured against (`diffusivity_reference`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DiffusivityReference {
    /// The mean flow `u(x)` from the cell means: Taylor's self-diffusivity.
    #[default]
    MeanFlow,
    /// The mean flow plus the motion the other particles of the particle's cell share at that
    /// evaluation (the mass-weighted mean of their `v − u(x)`).
    Neighbours,
}

/// Windows, in evaluations, when `diffusivity_window` is not given.
pub const DEFAULT_WINDOW_EVALUATIONS: u64 = 20;

/// One particle's open window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// `ParticleId`.
    pub id: u64,
    /// Position at the last evaluation, m.
    pub x: DVec3,
    /// Mean flow there, m/s.
    pub u: DVec3,
    /// Fluctuating displacement since the window started, m.
    pub xp: DVec3,
    /// Time of the window's start, s (`NaN` while waiting for the first window to start).
    pub start_time: f64,
    /// Cell where the window started.
    pub start_cell: u32,
}

/// The open windows of one averaging system, in ascending particle id.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tracks {
    /// Evaluations per window (≥ 2).
    pub window: u64,
    /// Open windows, by id.
    pub open: Vec<Track>,
    /// Time of the last evaluation, s.
    pub last_time: f64,
    #[serde(skip)]
    spare: Vec<Track>,
}

/// One particle at an evaluation, as the windows see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// `ParticleId`.
    pub id: u64,
    /// Position, m.
    pub x: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
    /// Mass, kg.
    pub m: f64,
}

/// Where the ended windows go: per cell `Σ m·X'⊙X'/(2T)` and `Σ m`.
pub struct WindowSums<'a> {
    /// Per cell, 3 components.
    pub sums: &'a mut [DVec3],
    /// Per cell, kg.
    pub mass: &'a mut [f64],
}

impl Tracks {
    /// Windows of `window` evaluations.
    pub fn new(window: u64) -> Self {
        Self {
            window,
            ..Self::default()
        }
    }

    /// One evaluation `evaluation` at `time` (s) of the particles `seen` (ascending id):
    /// advances every open window with the reference velocity `flow(p)` of each particle
    /// (`None` where no cell near it has mass), deposits the windows that end into `out`, and
    /// opens the next ones.
    pub fn evaluate(
        &mut self,
        evaluation: u64,
        time: f64,
        seen: &[Seen],
        grid: &EulerGrid,
        domain: &Domain,
        flow: impl Fn(&Seen) -> Option<DVec3>,
        out: WindowSums,
    ) {
        let dt = time - self.last_time;
        self.last_time = time;
        let mut next = std::mem::take(&mut self.spare);
        next.clear();
        let mut old = self.open.iter().peekable();
        let finder = grid.finder();
        for p in seen {
            while old.next_if(|t| t.id < p.id).is_some() {}
            let previous = old.next_if(|t| t.id == p.id);
            let (Some(cell), Some(u)) = (finder.cell_of(p.x), flow(p)) else {
                continue;
            };
            let boundary = (evaluation + p.id).is_multiple_of(self.window);
            let mut t = match previous {
                Some(t) => *t,
                None => Track {
                    id: p.id,
                    x: p.x,
                    u,
                    xp: DVec3::ZERO,
                    start_time: f64::NAN,
                    start_cell: cell as u32,
                },
            };
            t.xp += domain.minimum_image(p.x - t.x) - 0.5 * (t.u + u) * dt;
            t.x = p.x;
            t.u = u;
            if boundary {
                let length = time - t.start_time;
                if length > 0.0 {
                    let k = t.start_cell as usize;
                    out.sums[k] += p.m * t.xp * t.xp / (2.0 * length);
                    out.mass[k] += p.m;
                }
                t.start_time = time;
                t.start_cell = cell as u32;
                t.xp = DVec3::ZERO;
            }
            next.push(t);
        }
        self.spare = std::mem::replace(&mut self.open, next);
    }
}

/// `Diffusivity`: the particles of this process inside the region, in ascending id, into
/// `f.seen` (a decomposed run sees the gathered samples instead).
pub(crate) fn see_particles(f: &mut EulerField, particles: &Query<Particle>) {
    let region = f.config.region.as_ref();
    f.seen.clear();
    for (id, x, v, _, _, m, _) in particles {
        if region.is_none_or(|reg| reg.contains(x.0)) {
            f.seen.push(Seen {
                id: id.0,
                x: x.0,
                v: v.0,
                m: m.0,
            });
        }
    }
    if !f.seen.is_sorted_by_key(|p| p.id) {
        f.seen.sort_unstable_by_key(|p| p.id);
    }
}

/// `Diffusivity`: advances the particle windows of `f.seen` to this evaluation at `time` (s),
/// relative to the mean flow (the time means up to the previous evaluation for a temporal
/// system, this evaluation's cell means otherwise), and writes the windows that ended into
/// the current rows and window masses.
pub(crate) fn follow_windows(f: &mut EulerField, time: f64, domain: &Domain) {
    let (Some(o_vel), Some(o_d)) = (
        f.layout.offset(Property::Vel),
        f.layout.offset(Property::Diffusivity),
    ) else {
        return;
    };
    f.window_sums.fill(DVec3::ZERO);
    f.current_window_mass.fill(0.0);
    let w = f.layout.width;
    let (grid, temporal, current, mass) = (&f.grid, &f.temporal, &f.current, &f.current_mass);
    let v3 = |c: usize| match temporal {
        Some(t) if t.samples > 0 => {
            DVec3::new(t.mean(c, o_vel), t.mean(c, o_vel + 1), t.mean(c, o_vel + 2))
        }
        _ => DVec3::from_slice(&current[c * w + o_vel..c * w + o_vel + 3]),
    };
    let weight = |c: usize| match temporal {
        Some(t) if t.samples > 0 => t.mass[c],
        _ => mass[c],
    };
    let mean_flow = |x: DVec3| interpolate(grid, x, weight, v3);
    let neighbours = f.config.diffusivity_reference == Some(DiffusivityReference::Neighbours);
    let shared = neighbours.then(|| SharedMotion::of(grid, &f.seen, mean_flow));
    let flow = |p: &Seen| {
        let u = mean_flow(p.x)?;
        Some(
            u + shared
                .as_ref()
                .map_or(DVec3::ZERO, |s| s.others(grid, p, u)),
        )
    };
    let evaluation = f.evaluations;
    if let Some(tracks) = &mut f.tracks {
        tracks.evaluate(
            evaluation,
            time,
            &f.seen,
            grid,
            domain,
            flow,
            WindowSums {
                sums: &mut f.window_sums,
                mass: &mut f.current_window_mass,
            },
        );
    }
    for (c, (s, &m)) in f.window_sums.iter().zip(&f.current_window_mass).enumerate() {
        let d = if m > 0.0 { *s / m } else { DVec3::ZERO };
        f.current[c * w + o_d..c * w + o_d + 3].copy_from_slice(&d.to_array());
    }
}

/// Per cell, the mass and `Σ m (v − u(x))` of the particles of one evaluation: the motion
/// they share beyond the mean flow (`diffusivity_reference: Neighbours`).
struct SharedMotion {
    sums: Vec<(DVec3, f64)>,
}

impl SharedMotion {
    /// The sums of the particles `seen`, with the mean flow `flow(x)`.
    fn of(grid: &EulerGrid, seen: &[Seen], flow: impl Fn(DVec3) -> Option<DVec3>) -> Self {
        let mut sums = vec![(DVec3::ZERO, 0.0); grid.len()];
        let finder = grid.finder();
        for p in seen {
            if let (Some(c), Some(u)) = (finder.cell_of(p.x), flow(p.x)) {
                sums[c].0 += p.m * (p.v - u);
                sums[c].1 += p.m;
            }
        }
        Self { sums }
    }

    /// The mean of `v − u(x)` over the other particles in `p`'s cell (`u` is the mean flow at
    /// `p`), or zero where `p` is alone in it.
    fn others(&self, grid: &EulerGrid, p: &Seen, u: DVec3) -> DVec3 {
        let Some(c) = grid.cell_of(p.x) else {
            return DVec3::ZERO;
        };
        let (s, m) = self.sums[c];
        let rest = m - p.m;
        if rest > 0.5 * p.m {
            (s - p.m * (p.v - u)) / rest
        } else {
            DVec3::ZERO
        }
    }
}

/// The mean flow at `x` from the vectors `value(cell)` at the cell centres: trilinear over
/// the 8 nearest centres, extended linearly beyond the outermost centres (exact for a linear
/// field up to the grid's faces) when all of them have weight `weight(cell) > 0`; otherwise
/// over those that have, weights renormalised and clamped at the outermost centres. `None`
/// outside the grid or when none of the 8 has weight.
pub fn interpolate(
    grid: &EulerGrid,
    x: DVec3,
    weight: impl Fn(usize) -> f64,
    value: impl Fn(usize) -> DVec3,
) -> Option<DVec3> {
    grid.cell_of(x)?;
    let n = grid.n.as_ivec3();
    let s = (x - grid.lo) / grid.h - 0.5;
    // Base corner per axis, kept so that the pair (b, b + 1) lies on the grid.
    let b = s
        .floor()
        .as_ivec3()
        .clamp(IVec3::ZERO, (n - 2).max(IVec3::ZERO));
    let frac = s - b.as_dvec3();
    let corner = |k: usize, a: usize| (k >> a) & 1 == 1;
    let cell_of = |k: usize, clamp: bool| {
        let mut c = IVec3::ZERO;
        for a in 0..3 {
            c[a] = (b[a] + corner(k, a) as i32).min(n[a] - 1);
            if clamp {
                c[a] = c[a].clamp(0, n[a] - 1);
            }
        }
        grid.index(c.as_uvec3())
    };
    // Linear, extended to the faces: weights (1 − f, f) per axis, f unclamped; a flat axis
    // (one cell) counts its only cell once.
    let linear = |k: usize, a: usize| match (n[a] > 1, corner(k, a)) {
        (false, false) => 1.0,
        (false, true) => 0.0,
        (true, false) => 1.0 - frac[a],
        (true, true) => frac[a],
    };
    let mut sum = DVec3::ZERO;
    let mut complete = true;
    for k in 0..8 {
        let w = linear(k, 0) * linear(k, 1) * linear(k, 2);
        if w == 0.0 && (0..3).any(|a| n[a] == 1 && corner(k, a)) {
            continue;
        }
        let c = cell_of(k, false);
        if weight(c) > 0.0 {
            sum += w * value(c);
        } else {
            complete = false;
            break;
        }
    }
    if complete {
        return Some(sum);
    }
    let f = frac.clamp(DVec3::ZERO, DVec3::ONE);
    let (mut sum, mut wsum) = (DVec3::ZERO, 0.0);
    for k in 0..8 {
        let mut w = 1.0;
        for a in 0..3 {
            w *= match (n[a] > 1, corner(k, a)) {
                (false, up) => (!up) as u8 as f64,
                (true, true) => f[a],
                (true, false) => 1.0 - f[a],
            };
        }
        let c = cell_of(k, true);
        if w > 0.0 && weight(c) > 0.0 {
            sum += w * value(c);
            wsum += w;
        }
    }
    (wsum > 0.0).then(|| sum / wsum)
}

/// The window length in evaluations for `window` seconds (default
/// [`DEFAULT_WINDOW_EVALUATIONS`] evaluations) of a system evaluating every `nevery` steps of
/// `dt` seconds: the nearest whole number. Below 2, or not a time, the error names the
/// keyword `at`.
pub fn window_evaluations(
    window: Option<f64>,
    nevery: u64,
    dt: f64,
    at: &str,
) -> Result<u64, SimError> {
    let Some(t) = window else {
        return Ok(DEFAULT_WINDOW_EVALUATIONS);
    };
    let every = nevery as f64 * dt;
    let refuse = |why: String| Err(SimError::config(at, why));
    if !(t.is_finite() && t > 0.0) {
        return refuse(format!("must be a time > 0 s, got {t}"));
    }
    let w = (t / every).round();
    if w < 2.0 {
        return refuse(format!(
            "must span at least two evaluations, 2 × nevery × `dt` = {} s, got {t} s",
            2.0 * every
        ));
    }
    if w > 1e9 {
        return refuse(format!(
            "spans more than 1e9 evaluations of nevery × `dt` = {every} s, got {t} s"
        ));
    }
    Ok(w as u64)
}

/// The particle windows of the averaging system `c`'s `Diffusivity`, `diffusivity_window`
/// long (in evaluations at the world's time step); an error names `<at>.diffusivity_window`.
pub(crate) fn tracks_for(
    world: &bevy_ecs::world::World,
    c: &crate::EulerConfig,
    at: &str,
) -> Result<Tracks, SimError> {
    let dt = world
        .get_resource::<grist_core::SimClock>()
        .map_or(0.0, |c| c.dt);
    let at = format!("{at}.diffusivity_window");
    let w = window_evaluations(c.diffusivity_window, c.nevery, dt, &at)?;
    Ok(Tracks::new(w))
}
