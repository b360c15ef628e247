//! Seeded insertion: random non-overlapping packing, lattices, pouring at a rate, and explicit
//! particle lists.

mod covered;
mod draws;
pub mod memory;
mod order;
mod overlap;
mod pour;
pub mod radius;
mod validate;

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{
    CounterRng, Domain, Force, GlobalScalars, Group, Mass, Omega, ParticleId, Position, Radius,
    RngStream, SimError, SimSeed, SimStatus, Torque, Velocity,
};

use crate::{
    contact::ContactSlot,
    material::{MaterialId, Materials},
};
pub use grist_core::Region;
use overlap::OverlapIndex;
pub use pour::pour_particles;
pub use radius::RadiusDistribution;

/// One particle to create.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSpec {
    /// Explicit `ParticleId` (unique); `None` takes the next free id.
    pub id: Option<u64>,
    /// Centre, m.
    pub position: DVec3,
    /// Velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity, rad/s.
    pub omega: DVec3,
    /// Radius, m.
    pub radius: f64,
    /// Material.
    pub material: MaterialId,
    /// Group tag.
    pub group: Group,
}

impl ParticleSpec {
    /// A particle at rest.
    pub fn new(position: DVec3, radius: f64, material: MaterialId) -> Self {
        Self {
            id: None,
            position,
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            radius,
            material,
            group: Group::default(),
        }
    }

    /// With velocity `v`, m/s.
    pub fn with_velocity(mut self, v: DVec3) -> Self {
        self.velocity = v;
        self
    }

    /// With angular velocity `w`, rad/s.
    pub fn with_omega(mut self, w: DVec3) -> Self {
        self.omega = w;
        self
    }
}

/// How much a `Pack` inserts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PackTarget {
    /// A number of particles.
    Count(usize),
    /// Solid volume over region volume, in (0, 0.6].
    VolumeFraction(f64),
}

/// Properties shared by every inserted particle of one insertion.
#[derive(Clone, Debug, PartialEq)]
pub struct Template {
    /// Radius distribution.
    pub radius: RadiusDistribution,
    /// Material.
    pub material: MaterialId,
    /// Group tag.
    pub group: Group,
    /// Initial velocity, m/s.
    pub velocity: DVec3,
}

impl Template {
    /// Particles of `radius` (m) from `material`, in the default group, at rest.
    pub fn new(radius: RadiusDistribution, material: MaterialId) -> Self {
        Self {
            radius,
            material,
            group: Group::default(),
            velocity: DVec3::ZERO,
        }
    }

    /// The particle this template makes at `position` (m) with radius `radius` (m).
    pub fn particle(&self, position: DVec3, radius: f64) -> ParticleSpec {
        ParticleSpec {
            id: None,
            position,
            velocity: self.velocity,
            omega: DVec3::ZERO,
            radius,
            material: self.material,
            group: self.group,
        }
    }
}

/// One insertion command.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Insert {
    /// Random sequential, non-overlapping packing inside `region` at startup (LIGGGHTS
    /// `insert/pack ... all_in yes overlapcheck yes`).
    Pack {
        /// Where.
        region: Region,
        /// How many.
        target: PackTarget,
        /// What.
        template: Template,
        /// Random draws per requested particle (LIGGGHTS `maxattempt`). Running out before a
        /// `Count` is placed is an error; a `VolumeFraction` is filled as far as it goes, with
        /// a warning (as LIGGGHTS).
        max_attempts: usize,
    },
    /// A simple cubic lattice of spacing `spacing` (m) filling `region`, at startup.
    Lattice {
        /// Where.
        region: Region,
        /// Lattice spacing, m (at least the largest diameter).
        spacing: f64,
        /// What.
        template: Template,
    },
    /// Pours `rate` particles per second into `region` until time `until` (s); particles that
    /// do not fit yet are retried on later steps.
    Pour {
        /// Where.
        region: Region,
        /// Particles per second.
        rate: f64,
        /// End time, s.
        until: f64,
        /// What.
        template: Template,
    },
    /// Explicit particles, at startup.
    Particles(Vec<ParticleSpec>),
}

/// The insertion commands of a simulation and the pour progress.
#[derive(Resource, Clone, Debug, Default)]
pub struct Insertions {
    /// Commands, in order.
    pub commands: Vec<Insert>,
    /// Particles poured so far by each command (zero for non-pour commands).
    pub(crate) poured: Vec<u64>,
    /// The `insert[k].inserted` scalar of each pour command (`None` for the others).
    pub scalars: Vec<Option<usize>>,
}

impl Insertions {
    /// The commands, with the scalar `insert[k].inserted` registered in `scalars` for each
    /// `Pour` (0 until it pours).
    pub fn new(commands: Vec<Insert>, scalars: &mut GlobalScalars) -> Self {
        let handles = commands
            .iter()
            .enumerate()
            .map(|(k, c)| {
                matches!(c, Insert::Pour { .. }).then(|| {
                    let h = scalars.register(format!("insert[{k}].inserted"));
                    scalars.set(h, 0.0);
                    h
                })
            })
            .collect();
        Self {
            poured: vec![0; commands.len()],
            commands,
            scalars: handles,
        }
    }

    /// A warning for each `Pour` that has placed fewer particles than its rate asks for by
    /// simulated time `time` (s), with the numbers (LIGGGHTS: "less insertions than
    /// requested").
    pub fn shortfalls(&self, time: f64) -> Vec<String> {
        let mut out = Vec::new();
        for (k, cmd) in self.commands.iter().enumerate() {
            if let Insert::Pour { rate, until, .. } = cmd {
                let due = (rate * time.min(*until)).floor() as u64;
                let done = self.poured[k];
                if done < due {
                    out.push(format!(
                        "insert[{k}]: less insertions than requested: poured {done} of the {due} particles due by t = {time:e} s ({rate} per s until {until} s); the region had no room for the rest: enlarge it or lower the rate"
                    ));
                }
            }
        }
        out
    }
}

/// The next unused particle id.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NextParticleId(pub u64);

/// The components of a particle entity but its contact slot: what it has wherever it is, and
/// what it takes along when it moves to another process.
pub(crate) type ParticleComponents = (
    ParticleId,
    Position,
    Velocity,
    Omega,
    Force,
    Torque,
    Radius,
    Mass,
    Group,
    MaterialId,
);

/// The components of particle `p`: the id `id`, its position wrapped into `domain`, the mass of
/// `density` (kg/m³), no force, and no contact slot yet.
fn bundle(
    p: &ParticleSpec,
    id: u64,
    density: f64,
    domain: &Domain,
) -> (ParticleComponents, ContactSlot) {
    let components = (
        ParticleId(id),
        Position(domain.wrap(p.position)),
        Velocity(p.velocity),
        Omega(p.omega),
        Force::default(),
        Torque::default(),
        Radius(p.radius),
        Mass::sphere(p.radius, density),
        p.group,
        p.material,
    );
    (components, ContactSlot::NEW)
}

/// The id of `p`: its own, or `next`; `next` then stays above every id given.
fn take_id(next: &mut u64, p: &ParticleSpec) -> u64 {
    let id = p.id.unwrap_or(*next);
    *next = (*next).max(id + 1);
    id
}

/// Spawns one particle entity with every component the DEM systems need.
pub fn spawn_particle(world: &mut World, p: &ParticleSpec) -> Entity {
    let density = world.resource::<Materials>().get(p.material).density;
    let id = take_id(&mut world.get_resource_or_init::<NextParticleId>().0, p);
    let domain = *world.resource::<Domain>();
    world.spawn(bundle(p, id, density, &domain)).id()
}

/// Spawns `list` in order, as [`spawn_particle`] one at a time would (the same ids, entities
/// and storage order), in one batch: the entity storage grows once, not by doubling.
pub fn spawn_particles(world: &mut World, list: impl IntoIterator<Item = ParticleSpec>) {
    let materials = world.resource::<Materials>().clone();
    let domain = *world.resource::<Domain>();
    let mut next = world.get_resource_or_init::<NextParticleId>().0;
    let bundles = list.into_iter().map(|p| {
        let id = take_id(&mut next, &p);
        bundle(&p, id, materials.get(p.material).density, &domain)
    });
    // Spawns as the iterator is dropped, reserving for its length first.
    drop(world.spawn_batch(bundles));
    world.resource_mut::<NextParticleId>().0 = next;
}

/// Fewest particles an insertion must ask for to mark the centre space its particles close
/// ([`OverlapIndex::with_cover`]): a pour's few particles per step cost less to search for
/// than the bitmap costs to mark (which changes no answer either way).
const COVER_FROM: u64 = 64;

/// The centre and radius (m) of every particle of this process.
fn particle_rows(world: &mut World) -> Vec<(DVec3, f64)> {
    let mut q = world.query::<(&Position, &Radius)>();
    q.iter(world).map(|(x, r)| (x.0, r.0)).collect()
}

/// Whether a particle at `x` of radius `r` may touch a new sphere of radius up to `reach`
/// (m) with its centre in `region`: a new sphere's centre lies in the region's box, so a
/// particle further from the box than `r + reach` cannot overlap one (along a periodic
/// axis, every particle may).
fn may_touch(domain: &Domain, region: &Region, reach: f64) -> impl Fn(DVec3, f64) -> bool {
    let (lo, hi) = region.bounds();
    let periodic = domain.periodic;
    move |x, r| {
        (0..3).all(|a| periodic[a] || (x[a] > lo[a] - r - reach && x[a] < hi[a] + r + reach))
    }
}

/// The particles `rows` indexed for about `requested` new spheres of `radius` drawn with
/// centres in `region` (with the bitmap of covered centres when `cover`).
fn index_of<'d>(
    rows: Vec<(DVec3, f64)>,
    domain: &'d Domain,
    region: &Region,
    radius: &RadiusDistribution,
    (requested, cover): (u64, bool),
) -> OverlapIndex<'d> {
    let near = may_touch(domain, region, radius.max());
    let rows: Vec<_> = rows.into_iter().filter(|&(x, r)| near(x, r)).collect();
    let r_max = rows.iter().map(|p| p.1).fold(radius.max(), f64::max);
    let (lo, hi) = region.bounds();
    let count = rows
        .len()
        .saturating_add(requested.try_into().unwrap_or(usize::MAX));
    let mut index = OverlapIndex::new(domain, (lo, hi), r_max, count);
    if cover {
        index = index.with_cover(lo, hi, radius.min());
    }
    for (x, r) in rows {
        index.add(x, r);
    }
    index
}

/// Places up to `count` (or up to `volume` m³) particles from `template` in `region`, clear
/// of the particles already in the world, by random sequential addition ([`draw_random`]).
/// The particles are spawned (and numbered) in the order of their position, not of their
/// placement. Returns how many were placed and their volume (m³).
fn place_random(
    world: &mut World,
    rng: &mut CounterRng,
    region: &Region,
    template: &Template,
    count: Option<u64>,
    volume: Option<f64>,
    max_attempts: usize,
) -> (u64, f64) {
    let domain = *world.resource::<Domain>();
    let rows = particle_rows(world);
    let want = Wanted {
        count,
        volume,
        max_attempts,
    };
    let (spots, placed_volume) = draw_random(rows, &domain, rng, region, template, want);
    spawn_particles(world, spots.iter().map(|&(x, r)| template.particle(x, r)));
    (spots.len() as u64, placed_volume)
}

/// How many particles an insertion asks for: up to `count`, or up to `volume` (m³), in at
/// most `max_attempts` draws per requested particle.
#[derive(Clone, Copy, Debug)]
struct Wanted {
    count: Option<u64>,
    volume: Option<f64>,
    max_attempts: usize,
}

/// Random sequential addition in `region`, clear of the spheres `existing`: each particle
/// draws random centres until one does not overlap; the whole insertion may use
/// `max_attempts` draws per requested particle (as LIGGGHTS `insert/pack maxattempt`).
/// Returns the centres and radii (m) in the order of their position, and their volume (m³).
fn draw_random(
    existing: Vec<(DVec3, f64)>,
    domain: &Domain,
    rng: &mut CounterRng,
    region: &Region,
    template: &Template,
    want: Wanted,
) -> (Vec<(DVec3, f64)>, f64) {
    let Wanted {
        count,
        volume,
        max_attempts,
    } = want;
    let requested = count
        .unwrap_or_else(|| (volume.unwrap_or(0.0) / template.radius.mean_volume()).ceil() as u64);
    let cover = requested >= COVER_FROM;
    let mut index = index_of(
        existing,
        domain,
        region,
        &template.radius,
        (requested, cover),
    );
    let mut budget = requested.saturating_mul(max_attempts as u64);
    let (mut placed, mut placed_volume) = (0u64, 0.0);
    let mut spots = Vec::new();
    while budget > 0
        && !(count.is_some_and(|c| placed >= c) || volume.is_some_and(|v| placed_volume >= v))
    {
        let r = template.radius.sample(rng);
        let Some(x) = draws::first_clear(&index, region, rng, r, &mut budget) else {
            break;
        };
        index.add(x, r);
        spots.push((x, r));
        placed += 1;
        placed_volume += 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    }
    order::sort_by_bin(&mut spots, region.bounds().0, 2.0 * template.radius.max());
    (spots, placed_volume)
}

/// Startup insertion: runs every non-pour command in order. The first that fails stops the
/// run with its error. Nothing while a run is built to resume from a restart file
/// ([`grist_core::saved::Resuming`]).
pub fn insert_initial(world: &mut World) {
    if world.contains_resource::<grist_core::saved::Resuming>() {
        // The restart file's particles replace whatever the startup would make.
        return;
    }
    let commands = world.resource::<Insertions>().commands.clone();
    let seed = world.resource::<SimSeed>().0;
    for (k, cmd) in commands.iter().enumerate() {
        let mut rng = CounterRng::new(seed, k as u64, 0, RngStream::Insertion);
        let done = match cmd {
            Insert::Pack {
                region,
                target,
                template,
                max_attempts,
            } => {
                let pack = Pack {
                    region,
                    target: *target,
                    template,
                    max_attempts: *max_attempts,
                };
                pack.insert(world, k, &mut rng)
            }
            Insert::Lattice {
                region,
                spacing,
                template,
            } => {
                insert_lattice(world, &mut rng, region, *spacing, template);
                Ok(())
            }
            Insert::Particles(list) => insert_list(world, k, list),
            Insert::Pour { .. } => Ok(()),
        };
        if let Err(e) = done {
            world.resource_mut::<SimStatus>().fail(e);
            return;
        }
    }
}

/// An `Insert::Pack` command.
struct Pack<'a> {
    region: &'a Region,
    target: PackTarget,
    template: &'a Template,
    max_attempts: usize,
}

impl Pack<'_> {
    /// Packs the region at random (command `k`). Short of a count, the error names
    /// `insert[k].count`; short of a volume fraction, a warning says how short (as LIGGGHTS:
    /// a volume fraction is filled as far as random packing goes).
    fn insert(&self, world: &mut World, k: usize, rng: &mut CounterRng) -> Result<(), SimError> {
        let (count, volume, wanted) = match self.target {
            PackTarget::Count(n) => (Some(n as u64), None, format!("{n} particles")),
            PackTarget::VolumeFraction(f) => (
                None,
                Some(f * self.region.volume()),
                format!("volume fraction {f}"),
            ),
        };
        let max_attempts = self.max_attempts;
        let (placed, placed_volume) = place_random(
            world,
            rng,
            self.region,
            self.template,
            count,
            volume,
            max_attempts,
        );
        let short = count.is_some_and(|c| placed < c) || volume.is_some_and(|v| placed_volume < v);
        if short && count.is_some() {
            return Err(SimError::config(
                format!("insert[{k}].count"),
                format!(
                    "cannot fit {wanted} in the region: placed {placed} after {max_attempts} attempts per requested particle (random sequential packing jams near volume fraction 0.35); enlarge the region, lower the count or raise max_attempts"
                ),
            ));
        }
        if short {
            world.resource_mut::<SimStatus>().warnings.push(format!(
                "insert[{k}]: placed {placed} particles, short of {wanted}, after {max_attempts} attempts per requested particle"
            ));
        }
        Ok(())
    }
}

/// Fills the region's bounding box with a cubic lattice of `spacing`, m, keeping the sites
/// whose ball (of a radius drawn from the template) lies inside the region.
fn insert_lattice(
    world: &mut World,
    rng: &mut CounterRng,
    region: &Region,
    spacing: f64,
    template: &Template,
) {
    let (lo, hi) = region.bounds();
    let n = ((hi - lo) / spacing).floor().as_ivec3();
    let mut list = Vec::new();
    for k in 0..n.z.max(0) {
        for j in 0..n.y.max(0) {
            for i in 0..n.x.max(0) {
                let x = lo + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * spacing;
                let r = template.radius.sample(rng);
                if region.contains_ball(x, r) {
                    list.push(template.particle(x, r));
                }
            }
        }
    }
    spawn_particles(world, list);
}

/// Spawns the listed particles (command `k`); an id already taken is refused by
/// `insert[k].particles[j].id` before any is spawned.
fn insert_list(world: &mut World, k: usize, list: &[ParticleSpec]) -> Result<(), SimError> {
    let taken: std::collections::HashSet<u64> = world
        .query::<&ParticleId>()
        .iter(world)
        .map(|i| i.0)
        .collect();
    if let Some((j, p)) = list
        .iter()
        .enumerate()
        .find(|(_, p)| p.id.is_some_and(|i| taken.contains(&i)))
    {
        return Err(SimError::config(
            format!("insert[{k}].particles[{j}].id"),
            format!(
                "id {} is already used by another particle",
                p.id.unwrap_or(0)
            ),
        ));
    }
    spawn_particles(world, list.iter().cloned());
    Ok(())
}
