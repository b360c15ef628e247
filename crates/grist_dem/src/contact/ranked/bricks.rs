//! The bricks of a decomposed run: chosen at the first build (or when a restart file is
//! resumed) with their boundaries balanced over the bed every process holds alike, and moved
//! again at a joint rebuild when the load has become uneven.

use bevy_ecs::prelude::*;
use glam::DVec3;
use grist_core::{Domain, Position, Radius, SimError, bricks::Bricks, ranks::Ranks};

use super::Halo;
use crate::contact::{ContactConfig, ContactState};

/// The wrapped positions (m) of the particles this process holds, and their largest radius
/// (m).
pub(super) fn held_positions(world: &mut World, domain: &Domain) -> (Vec<DVec3>, f64) {
    let mut q = world.query::<(&Position, &Radius)>();
    (q.iter(world)).fold((Vec::new(), 0.0), |(mut p, r), (x, rad)| {
        p.push(domain.wrap(x.0));
        (p, rad.0.max(r))
    })
}

/// The bricks of `ranks` over `domain`: the grid given (`--procs`) or chosen, wide enough for
/// the interaction `range` (m), with their boundaries moved to share out `points` (m, the
/// same on every process) evenly ([`Bricks::balanced`]).
pub(super) fn choose_bricks(
    ranks: &Ranks,
    domain: &Domain,
    points: &[DVec3],
    range: f64,
) -> Result<Bricks, SimError> {
    let even = match ranks.grid {
        Some(g) => Bricks::with_grid(domain, g, ranks.size(), "--procs"),
        None => Bricks::choose(domain, ranks.size()),
    }?;
    even.check_range(range, "--procs")?;
    let counts = even.histograms(points.iter().copied());
    Ok(even.balanced(&counts, range))
}

/// The load above which a joint rebuild moves the brick boundaries: the largest process's
/// particle count over the mean (LIGGGHTS `fix balance` threshold).
const REBALANCE_ABOVE: f64 = 1.1;

/// Joint rebuilds between two moves of the brick boundaries, at least.
const REBALANCE_AFTER: u64 = 20;

/// At a joint rebuild (a collective): when the load is uneven ([`REBALANCE_ABOVE`]) and the
/// boundaries have not moved for [`REBALANCE_AFTER`] rebuilds, moves them to share out the
/// owned particles evenly ([`Bricks::balanced`], from the histograms of every process's
/// particles); the migration that follows takes each particle to its new owner. The physics
/// does not depend on the bricks, so neither do the bits.
pub(super) fn rebalance(world: &mut World, ranks: &Ranks) -> Result<(), SimError> {
    let mut halo = world.resource_mut::<Halo>();
    halo.since_balance += 1;
    if halo.since_balance < REBALANCE_AFTER || ranks.size() < 2 {
        return Ok(());
    }
    let mut q = world.query::<&Radius>();
    let (owned, r_max) = (q.iter(world)).fold((0u64, 0.0), |(n, r), rad| (n + 1, rad.0.max(r)));
    // Every process's particle count and largest radius, in one collective.
    let all = ranks.gather_words(&[owned, r_max.to_bits()]);
    let counts: Vec<u64> = all.iter().map(|w| w[0]).collect();
    if Bricks::imbalance(&counts) <= REBALANCE_ABOVE {
        return Ok(());
    }
    let r_max = all.iter().map(|w| f64::from_bits(w[1])).fold(0.0, f64::max);
    let bricks = world
        .resource::<Halo>()
        .bricks
        .clone()
        .expect("chosen at the first build");
    let domain = *world.resource::<Domain>();
    let (points, _) = held_positions(world, &domain);
    let mut histograms = bricks.histograms(points.into_iter());
    for h in &mut histograms {
        ranks.sum_counts(h);
    }
    let range = 2.0 * r_max + world.resource::<ContactConfig>().skin;
    let mut halo = world.resource_mut::<Halo>();
    halo.bricks = Some(bricks.balanced(&histograms, range));
    halo.since_balance = 0;
    Ok(())
}

/// The bricks a run resumed from a restart file localises to: balanced over the restored
/// bed's build positions, which every process holds alike, chosen once
/// ([`RestoredBricks`]).
pub(super) fn restored_bricks(world: &World, ranks: &Ranks) -> Result<Bricks, SimError> {
    let choose = || {
        let state = world.resource::<ContactState>();
        let r_max = state.bodies.iter().map(|b| b.r).fold(0.0, f64::max);
        let range = 2.0 * r_max + world.resource::<ContactConfig>().skin;
        choose_bricks(ranks, world.resource::<Domain>(), &state.x_build, range)
    };
    match world.get_resource::<RestoredBricks>() {
        Some(cache) => cache.0.get_or_init(choose).clone(),
        None => choose(),
    }
}

/// The bricks of a run resumed from a restart file, chosen the first time they are asked for
/// (by a pour or an outlet of the first step, or by the localisation of the restored bed).
#[derive(Resource, Debug, Default)]
pub(crate) struct RestoredBricks(std::sync::OnceLock<Result<Bricks, SimError>>);
