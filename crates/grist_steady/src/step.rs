//! The force of one step on each particle (SPEC section 5): the velocity force towards the
//! steady state's `u` with the random walk, the density correction's drift and the boundary
//! force, with what every particle of a step shares computed once ([`StepForce`]).

use glam::{BVec3, DVec3, IVec3, UVec3};
use grist_core::Domain;
use grist_core::{CounterRng, RngStream};
use grist_euler::{EulerGrid, grid::CellFinder};

use crate::{
    fluctuation::OuStep,
    force::{AddForceConfig, BoundaryForce},
    target::TargetField,
    walk::{CellWalk, Fluctuation, RandomWalk, normal3, normal6},
};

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
    /// Per cell, which of it and its 26 neighbours hold material ([`material_around`]), so
    /// that a move into one of them needs no boundary force; `None`: always evaluate it.
    pub around: Option<&'a [u32]>,
    /// The grid's axes that wrap round ([`wrapping_axes`]).
    pub wrap: BVec3,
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
            around: None,
            wrap: BVec3::FALSE,
            rng,
            dt,
            finder: field.grid.finder(),
            inv_dt: 1.0 / dt,
        }
    }

    /// The force of SPEC section 5 on one particle `p` (N): the velocity force towards `u`
    /// (with the random walk, advancing the particle's fluctuation `eta` for the correlated
    /// one), the density correction's drift and the boundary force.
    #[inline]
    pub fn on(&self, p: Particle, eta: Option<&mut Fluctuation>) -> DVec3 {
        self.on_parts(p.id, &p.x, &p.v, p.m, eta).0
    }

    /// [`StepForce::on`] for the particle `id` at `x` (m) with velocity `v` (m/s) and mass
    /// `m` (kg), read where they are stored (a copy through the stack stalls the loads
    /// that follow it), and the index of the cell that holds it (`None` off the grid). The
    /// cell is looked up once.
    #[inline]
    pub fn on_parts(
        &self,
        id: u64,
        x: &DVec3,
        v: &DVec3,
        m: f64,
        eta: Option<&mut Fluctuation>,
    ) -> (DVec3, Option<usize>) {
        let p = Particle {
            id,
            x: *x,
            v: *v,
            m,
        };
        let (field, c) = (self.field, self.config);
        let home = self
            .finder
            .coords_of(p.x)
            .map(|c| (c, self.finder.index(c)));
        let cell = home.map(|(_, k)| k).filter(|&k| field.filled[k]);
        // The mean flow, and (only where a walk needs them) the variance and `τ`: from the
        // interpolation, or read from the particle's cell.
        let target = if c.interpolate {
            interpolated(field, p.x).map(|(u, var, tau)| (u, Some((var, tau))))
        } else {
            cell.map(|k| (field.vel[k], None))
        };
        let per_step = c.force_vel_factor * p.m * self.inv_dt;
        // The density correction's drift is part of the target velocity.
        let drift = match (self.drift, cell) {
            (Some(drift), Some(k)) => drift[k],
            _ => DVec3::ZERO,
        };
        let mut f = drift * per_step;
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
            f = (u + drift - p.v) * per_step;
        }
        if let Some(b) = c.boundary {
            let next = p.x + p.v * self.dt;
            if !self.lands_in_material(home, next) {
                let a = boundary_force_with(field, &self.finder, b, self.wrap, p.x, next);
                if a != DVec3::ZERO {
                    f += self.capped(a) * p.m;
                }
            }
        }
        (f, home.map(|(_, k)| k))
    }
}

impl StepForce<'_> {
    /// Whether a particle in the cell `home` (grid coordinates and index) that moves to
    /// `next` ends in a cell next to it (or in it) that holds material, by the cell's
    /// [`material_around`] mask; `false` when it cannot tell (no mask, off the grid, a move
    /// of more than a cell), so that [`boundary_force`] decides.
    #[inline]
    fn lands_in_material(&self, home: Option<(UVec3, usize)>, next: DVec3) -> bool {
        let (Some(around), Some((c, k))) = (self.around, home) else {
            return false;
        };
        let Some(to) = self.finder.coords_of(next) else {
            return false;
        };
        let d = to.as_ivec3() - c.as_ivec3() + IVec3::ONE;
        d.cmpge(IVec3::ZERO).all()
            && d.cmple(IVec3::splat(2)).all()
            && (around[k] >> neighbour_bit(d)) & 1 == 1
    }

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

/// The axes along which `grid` spans a periodic axis of `domain` from face to face (within
/// 1e-9 of a cell edge), so that its cells wrap round: the boundary force then sees the
/// material across that face as a neighbour, as the particles do.
pub fn wrapping_axes(grid: &EulerGrid, domain: &Domain) -> BVec3 {
    let tol = 1e-9 * grid.h;
    let spans = (grid.lo - domain.lo).abs().cmple(tol) & (grid.hi() - domain.hi).abs().cmple(tol);
    spans & BVec3::from(domain.periodic)
}

/// The cell of the grid coordinates `q`, with the axes of `wrap` taken round the grid;
/// `None` when `q` lies off the grid along another axis.
#[inline]
fn wrapped_index(g: &EulerGrid, wrap: BVec3, q: IVec3) -> Option<usize> {
    let n = g.n.as_ivec3();
    let q = IVec3::select(wrap, q.rem_euclid(n), q);
    (q.cmpge(IVec3::ZERO).all() && q.cmplt(n).all()).then(|| g.index(q.as_uvec3()))
}

/// The bit of [`material_around`]'s mask for the neighbour at offset `d − 1` (`d` in
/// `{0, 1, 2}³`; bit 13 is the cell itself).
#[inline]
pub fn neighbour_bit(d: IVec3) -> i32 {
    d.x + 3 * d.y + 9 * d.z
}

/// Per cell of `field`: a mask of which of it and its 26 neighbours (round the axes of
/// `wrap`, bit [`neighbour_bit`]) lie on the grid with a volume fraction of at least `limit`.
/// A particle that moves into one of them needs no [`boundary_force`]: most particles are
/// told so by one bit of their own cell's mask.
pub fn material_around(field: &TargetField, limit: f64, wrap: BVec3) -> Vec<u32> {
    let g = &field.grid;
    (0..g.len())
        .map(|k| {
            let c = g.coords(k).as_ivec3() - IVec3::ONE;
            let mut mask = 0;
            for dz in 0..3 {
                for dy in 0..3 {
                    for dx in 0..3 {
                        let d = IVec3::new(dx, dy, dz);
                        if wrapped_index(g, wrap, c + d).is_some_and(|q| field.vf[q] >= limit) {
                            mask |= 1 << neighbour_bit(d);
                        }
                    }
                }
            }
            mask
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
    let step = OuStep::normalised(sigma, tau.unwrap_or(DVec3::ZERO), dt);
    let (n1, n2) = normal6(rng);
    step.advance(eta, n1, n2)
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
#[inline(never)]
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
/// whose volume fraction exceeds `limit`. Along the axes of `wrap` ([`wrapping_axes`]) the
/// grid wraps round: a step across such a face lands in the cell on the other side, and the
/// neighbours across it pull from where their images lie.
pub fn boundary_force(
    field: &TargetField,
    b: BoundaryForce,
    wrap: BVec3,
    x: DVec3,
    x_next: DVec3,
) -> DVec3 {
    boundary_force_with(field, &field.grid.finder(), b, wrap, x, x_next)
}

/// [`boundary_force`] with the grid's cell lookup made once for many particles (kept out of
/// line: the mask of [`material_around`] spares most particles the call).
#[inline(never)]
fn boundary_force_with(
    field: &TargetField,
    finder: &CellFinder,
    b: BoundaryForce,
    wrap: BVec3,
    x: DVec3,
    x_next: DVec3,
) -> DVec3 {
    let g = &field.grid;
    let home = match finder.cell_of(x_next) {
        Some(k) if field.vf[k] >= b.limit => return DVec3::ZERO,
        Some(k) => g.coords(k).as_ivec3(),
        None => match off_grid(field, wrap, x_next) {
            (_, vf) if vf >= b.limit => return DVec3::ZERO,
            (home, _) => home,
        },
    };
    neighbour_pull(field, b, wrap, home, x)
}

/// The grid coordinates of a point `x` off the grid, unwrapped along the axes of `wrap` and
/// clamped to the nearest cell along the others, and its volume fraction: that of the cell
/// it wraps to, or 0 when it lies off the grid along an axis that does not wrap.
#[inline(never)]
fn off_grid(field: &TargetField, wrap: BVec3, x: DVec3) -> (IVec3, f64) {
    let g = &field.grid;
    let s = ((x - g.lo) / g.h).floor().as_ivec3();
    let top = g.n.as_ivec3() - 1;
    let c = IVec3::select(wrap, s, s.clamp(IVec3::ZERO, top));
    let inside = IVec3::select(wrap, c, s) == c;
    let vf = match wrapped_index(g, wrap, c) {
        Some(k) if inside => field.vf[k],
        _ => 0.0,
    };
    (c, vf)
}

/// The sum of [`boundary_force`]'s pulls on a particle at `x` towards the neighbours of the
/// cell at grid coordinates `home` that hold material (kept out of line: most particles never
/// need it).
#[inline(never)]
fn neighbour_pull(
    field: &TargetField,
    b: BoundaryForce,
    wrap: BVec3,
    home: IVec3,
    x: DVec3,
) -> DVec3 {
    let g = &field.grid;
    let mut a = DVec3::ZERO;
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let d = IVec3::new(dx, dy, dz);
                if d == IVec3::ZERO {
                    continue;
                }
                let q = home + d;
                if let Some(k) = wrapped_index(g, wrap, q)
                    && field.vf[k] > b.limit
                {
                    // The centre of the image of cell k next to `home`.
                    let center = g.lo + (q.as_dvec3() + 0.5) * g.h;
                    a += b.factor * (center - x).normalize_or_zero();
                }
            }
        }
    }
    a
}
