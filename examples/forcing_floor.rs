//! Measures the contact-free step of the drum's extrapolation against plain-array loops.
//!
//! It shows how close that step is to the plainest loops that do the same arithmetic. On the
//! bundled extrapolation (5,000 beads, correlated walk, boundary force, density
//! correction), one thread, it times:
//! - `ecs`: the simulation's own step without the `Mixing` system and the forcing's own
//!   averaging (which run every 7 steps and are not part of the per-step work);
//! - `floor, 5 passes`: the same work on structure-of-arrays copies of the beads, in the
//!   simulation's order of passes (first half kick and drift, periodic wrap, density count,
//!   force, second half kick), with Grist's own [`StepForce::on`] and [`DensityField`];
//! - `floor, 2 passes`: the same, fused into two passes (kick, drift and wrap; then force,
//!   count and kick), with the drift from the count of the step before as the forcing has it;
//! - `floor, force only`: the force pass alone;
//! - `floor, bare force`: the force of the bundled mode with every option decided beforehand
//!   (no group, region, interpolation or mode to test per bead), from Grist's own pieces;
//! - `floor, normals only` (the six Gaussian numbers of the walk).
//!
//! The difference between `ecs` and the floors is what the passes over the entities cost; the
//! floors are what any loop over these beads pays for the arithmetic.
//!
//! `cargo run --release --example forcing_floor -- [STEPS]` (default 3000). Each figure is
//! the fastest of five blocks of `STEPS / 5` steps.

use std::{path::Path, time::Instant};

use glam::{BVec3, IVec3};
use grist::core::{RngStream, StepKey};
use grist::euler::grid::CellFinder;
use grist::prelude::*;
use grist::steady::{
    BoundaryForce, Fluctuation, SteadyTarget, TargetField,
    density::DensityField,
    step::{StepForce, boundary_force, neighbour_bit, wrapping_axes},
    walk::{CellWalk, normal6},
};

#[path = "common/args.rs"]
mod args;
use args::positional as arg;

/// The beads, one array per field.
struct Beads {
    id: Vec<u64>,
    x: Vec<DVec3>,
    v: Vec<DVec3>,
    w: Vec<DVec3>,
    f: Vec<DVec3>,
    t: Vec<DVec3>,
    m: Vec<f64>,
    r: Vec<f64>,
    eta: Vec<Fluctuation>,
}

impl Beads {
    fn of(sim: &mut Simulation) -> Self {
        let world = sim.world_mut();
        let mut q = world.query::<(
            &ParticleId,
            &Position,
            &Velocity,
            &Omega,
            &Mass,
            &Radius,
            &Fluctuation,
        )>();
        let mut b = Beads {
            id: vec![],
            x: vec![],
            v: vec![],
            w: vec![],
            f: vec![],
            t: vec![],
            m: vec![],
            r: vec![],
            eta: vec![],
        };
        for (id, x, v, w, m, r, eta) in q.iter(world) {
            b.id.push(id.0);
            b.x.push(x.0);
            b.v.push(v.0);
            b.w.push(w.0);
            b.f.push(DVec3::ZERO);
            b.t.push(DVec3::ZERO);
            b.m.push(m.0);
            b.r.push(r.0);
            b.eta.push(*eta);
        }
        b
    }

    /// `v += ½·dt·f/m`, `ω += ½·dt·τ/I` for bead `i`.
    #[inline]
    fn kick(&mut self, i: usize, half: f64) {
        self.v[i] += self.f[i] * (half / self.m[i]);
        self.w[i] += self.t[i] * (half / (0.4 * self.m[i] * self.r[i] * self.r[i]));
    }
}

/// The simulation of the bundled extrapolation without its every-7-steps systems.
fn simulation() -> anyhow::Result<Simulation> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = root.join("assets/scenarios/drum_extrapolate.ron");
    let text = std::fs::read_to_string(&file)?
        .lines()
        .filter(|l| !l.contains("Mixing(") && !l.contains("DumpParticles"))
        .filter(|l| !l.trim_start().starts_with("nevery") && !l.contains("properties: [Vf, Vel]"))
        .filter(|l| !l.trim_start().starts_with("cell_size_relative"))
        .collect::<Vec<_>>()
        .join("\n");
    let out = std::env::temp_dir().join(format!("grist_forcing_floor_{}", std::process::id()));
    let mut sim = grist::scenario::load_str(&file, &text, Some(&out))?.build(1)?;
    sim.run(10)?;
    Ok(sim)
}

/// The fastest of five blocks of `steps / 5` calls of `step`, ns per bead and step.
fn fastest(n: usize, steps: u64, mut step: impl FnMut(u64)) -> f64 {
    let block = (steps / 5).max(1);
    let mut best = f64::INFINITY;
    for b in 0..5 {
        let start = Instant::now();
        for s in 0..block {
            step(b * block + s);
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    best * 1e9 / (n as f64 * block as f64)
}

/// What every step of the floors shares.
struct Ctx<'a> {
    target: &'a SteadyTarget,
    field: &'a TargetField,
    domain: Domain,
    wrap: BVec3,
    dt: f64,
    seed: u64,
    scale: f64,
}

impl Ctx<'_> {
    /// First half kick and drift of bead `i`, forces cleared, wrapped into the domain.
    #[inline]
    fn drift(&self, b: &mut Beads, i: usize) {
        b.kick(i, 0.5 * self.dt);
        b.x[i] += b.v[i] * self.dt;
        b.f[i] = DVec3::ZERO;
        b.t[i] = DVec3::ZERO;
        if !self.domain.contains_half_open(b.x[i]) {
            b.x[i] = self.domain.wrap(b.x[i]);
        }
    }

    /// Counts bead `i` into `density`.
    #[inline]
    fn count(&self, b: &Beads, density: &mut DensityField, i: usize) {
        if let Some(k) = self.field.grid.cell_of(b.x[i]) {
            density.count(k, b.r[i], self.scale);
        }
    }

    /// The density correction's update after the count.
    fn update(&self, density: &mut DensityField) {
        let d = self.target.config.density.expect("the density correction");
        let f = self.field;
        density.update(&f.grid, &f.filled, &f.vf, d, self.dt);
    }

    /// The forcing of step `s`, with the walk's key set.
    fn forcing<'a>(&'a self, walk: &'a mut CellWalk, drift: &'a [DVec3], s: u64) -> StepForce<'a> {
        walk.key = StepKey::new(self.seed, s, RngStream::RandomWalk);
        let mut shared = StepForce::new(self.field, &self.target.config, (self.seed, s), self.dt);
        shared.walk = Some(walk);
        shared.drift = Some(drift);
        shared.around = self.target.around.as_deref();
        shared.wrap = self.wrap;
        shared
    }
}

/// The force of `shared` on bead `i`, added to its force; the bead's cell.
#[inline]
fn force(shared: &StepForce, b: &mut Beads, i: usize) -> Option<usize> {
    let eta = Some(&mut b.eta[i]);
    let (f, home) = shared.on_parts(b.id[i], &b.x[i], &b.v[i], b.m[i], eta);
    b.f[i] += f;
    home
}

/// The second half kick of bead `i` and the finite check.
#[inline]
fn finish(b: &mut Beads, i: usize, half: f64) {
    b.kick(i, half);
    assert!(b.x[i].is_finite() && b.v[i].is_finite() && b.w[i].is_finite());
}

/// What the bare force of the bundled mode reads of the field, per cell.
struct Bare<'a> {
    finder: CellFinder,
    walk: &'a CellWalk,
    around: &'a [u32],
    field: &'a TargetField,
    drift: &'a [DVec3],
    boundary: BoundaryForce,
    wrap: BVec3,
    dt: f64,
}

impl Bare<'_> {
    /// The bundled mode's force on bead `i` with every option decided beforehand: the cell
    /// looked up once, the walk's step ([`CellWalk::advance`]), the mean flow and the drift,
    /// and the boundary force's mask ([`neighbour_bit`]), with [`boundary_force`] (uncapped)
    /// where the mask cannot tell, for about 1 % of the beads.
    #[inline(always)]
    fn force(&self, b: &mut Beads, i: usize) {
        let (x, v) = (&b.x[i], &b.v[i]);
        let Some(c) = self.finder.coords_of(*x) else {
            return;
        };
        let k = self.finder.index(c);
        if !self.field.filled[k] {
            return;
        }
        let (eta, dx) = self
            .walk
            .advance(k, b.eta[i].0, &mut self.walk.key.particle(b.id[i]));
        b.eta[i].0 = eta;
        let inv_dt = 1.0 / self.dt;
        let u = self.field.vel[k] + self.drift[k] + dx * inv_dt;
        let mut f = (u - *v) * (b.m[i] * inv_dt);
        let next = *x + *v * self.dt;
        let lands = self.finder.coords_of(next).is_some_and(|to| {
            let d = to.as_ivec3() - c.as_ivec3() + IVec3::ONE;
            d.cmpge(IVec3::ZERO).all()
                && d.cmple(IVec3::splat(2)).all()
                && (self.around[k] >> neighbour_bit(d)) & 1 == 1
        });
        if !lands {
            f += boundary_force(self.field, self.boundary, self.wrap, *x, next) * b.m[i];
        }
        b.f[i] += f;
    }
}

fn main() -> anyhow::Result<()> {
    let steps = arg(1, 3000);
    let mut sim = simulation()?;
    let ecs = fastest(sim.particle_count(), steps, |_| {
        sim.run(1).expect("a step");
    });
    let mut b = Beads::of(&mut sim);
    let world = sim.world_mut();
    let domain = *world.resource::<Domain>();
    let (dt, seed) = (
        world.resource::<SimClock>().dt,
        world.resource::<SimSeed>().0,
    );
    let mut q = world.query::<&SteadyTarget>();
    let target = q.iter(world).next().expect("the forcing");
    let field = target.field.as_ref().expect("a field");
    let ctx = Ctx {
        target,
        field,
        domain,
        wrap: wrapping_axes(&field.grid, &domain),
        dt,
        seed,
        scale: DensityField::scale(field.grid.cell_volume()),
    };
    let mut walk = target.walk.clone().expect("the correlated walk");
    let mut density = target.density.clone();
    let n = b.id.len();
    let half = 0.5 * dt;
    let five = fastest(n, steps, |s| {
        (0..n).for_each(|i| ctx.drift(&mut b, i));
        density.clear();
        (0..n).for_each(|i| ctx.count(&b, &mut density, i));
        ctx.update(&mut density);
        let shared = ctx.forcing(&mut walk, &density.drift, s);
        (0..n).for_each(|i| {
            force(&shared, &mut b, i);
        });
        (0..n).for_each(|i| finish(&mut b, i, half));
    });
    // As the forcing does: the drift from the count of the step before, and this step's count
    // made in the force pass.
    let two = fastest(n, steps, |s| {
        for i in 0..n {
            ctx.drift(&mut b, i);
        }
        ctx.update(&mut density);
        let (drift, mut count) = density.drift_and_count(ctx.scale);
        let shared = ctx.forcing(&mut walk, drift, s);
        for i in 0..n {
            if let Some(k) = force(&shared, &mut b, i) {
                count.add(k, b.r[i]);
            }
            finish(&mut b, i, half);
        }
    });
    let alone = fastest(n, steps, |s| {
        let shared = ctx.forcing(&mut walk, &density.drift, s);
        (0..n).for_each(|i| {
            force(&shared, &mut b, i);
        });
    });
    let bare = fastest(n, steps, |s| {
        walk.key = StepKey::new(seed, s, RngStream::RandomWalk);
        let bare = Bare {
            finder: field.grid.finder(),
            walk: &walk,
            around: target.around.as_deref().expect("the boundary force's mask"),
            field,
            drift: &density.drift,
            boundary: target.config.boundary.expect("the boundary force"),
            wrap: ctx.wrap,
            dt,
        };
        (0..n).for_each(|i| bare.force(&mut b, i));
    });
    let mut sum = DVec3::ZERO;
    let normals = fastest(n, steps, |s| {
        let key = StepKey::new(seed, s, RngStream::RandomWalk);
        for &id in &b.id {
            let (n1, n2) = normal6(&mut key.particle(id));
            sum += n1 + n2;
        }
    });
    println!("{n} beads, dt = {dt} s, one thread, ns per bead and step (checksum {sum:.3}):");
    println!("  ecs (the simulation's step)   {ecs:6.1}");
    println!("  floor, 5 passes               {five:6.1}");
    println!("  floor, 2 passes               {two:6.1}");
    println!("  floor, force only             {alone:6.1}");
    println!("  floor, bare force             {bare:6.1}");
    println!("  floor, normals only           {normals:6.1}");
    Ok(())
}
