//! The grid a rank count gets, ownership against the bricks' bounds, and the ghosts' ranks.

use super::*;
use crate::{CounterRng, RngStream};

fn domain(l: [f64; 3], periodic: [bool; 3]) -> Domain {
    Domain::new(DVec3::ZERO, DVec3::from_array(l), periodic)
}

/// The settle bed (25 × 25 × 80 mm) is cut across its height, the chute (long in x) along
/// x, and a cube of four ranks into two by two; the inner faces are the smallest possible.
#[test]
fn the_grid_follows_the_domains_shape() {
    let settle = domain([0.025, 0.025, 0.08], [true, true, false]);
    assert_eq!(Bricks::choose(&settle, 1).unwrap().grid(), [1, 1, 1]);
    assert_eq!(Bricks::choose(&settle, 2).unwrap().grid(), [1, 1, 2]);
    assert_eq!(Bricks::choose(&settle, 3).unwrap().grid(), [1, 1, 3]);
    let chute = domain([0.2, 0.02, 0.05], [true, true, false]);
    assert_eq!(Bricks::choose(&chute, 4).unwrap().grid(), [4, 1, 1]);
    let cube = domain([1.0, 1.0, 1.0], [false; 3]);
    assert_eq!(Bricks::choose(&cube, 4).unwrap().grid(), [1, 2, 2]);
    assert_eq!(Bricks::choose(&cube, 8).unwrap().grid(), [2, 2, 2]);
    assert!(Bricks::choose(&cube, 0).is_err());
}

/// `--procs` is three positive counts whose product is the rank count.
#[test]
fn a_given_grid_must_have_one_brick_per_rank() {
    assert_eq!(Bricks::parse_grid("2x1x1"), Ok([2, 1, 1]));
    assert_eq!(Bricks::parse_grid("1x3x2"), Ok([1, 3, 2]));
    for bad in ["2x0x1", "2x1", "2x1x1x1", "axbxc", "", "-1x1x1"] {
        let e = Bricks::parse_grid(bad).unwrap_err();
        assert!(e.contains("three positive counts"), "{bad}: {e}");
    }
    let d = domain([1.0, 1.0, 1.0], [false; 3]);
    assert!(Bricks::with_grid(&d, [2, 1, 1], 2, "--procs").is_ok());
    let e = Bricks::with_grid(&d, [2, 2, 1], 2, "--procs").unwrap_err();
    assert!(e.to_string().contains("--procs"), "{e}");
    assert!(e.to_string().contains("2x2x1"), "{e}");
}

/// Every point is owned by the rank whose bounds hold it, to the bit at the boundaries
/// themselves, and a point beyond a non-periodic edge by the edge brick.
#[test]
fn the_owner_is_the_brick_that_holds_the_point() {
    // A grid of 3 along x puts boundaries at thirds, which round.
    let d = Domain::new(
        DVec3::new(-0.1, 0.0, 0.0),
        DVec3::new(0.2, 0.3, 0.7),
        [true, false, false],
    );
    let bricks = Bricks::with_grid(&d, [3, 2, 5], 30, "--procs").unwrap();
    let mut rng = CounterRng::new(3, 0, 0, RngStream::Insertion);
    for rank in 0..30 {
        let (lo, hi) = bricks.bounds(rank);
        assert_eq!(bricks.owner(lo), rank, "lower corner of {rank}");
        assert_eq!(bricks.rank_of(bricks.brick_of(rank)), rank);
        for _ in 0..2000 {
            let u = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let x = lo + (hi - lo) * u;
            let x = DVec3::from_array([0, 1, 2].map(|a| x[a].min(hi[a].next_down())));
            assert_eq!(bricks.owner(x), rank, "{x} in {lo}..{hi}");
        }
    }
    assert_eq!(
        bricks.owner(DVec3::new(0.0, -5.0, 9.0)),
        bricks.rank_of([1, 0, 4])
    );
}

/// A particle deep in its brick has no ghost; one near a face goes to the neighbour across it,
/// near an edge to the three bricks around it, and across a periodic boundary to the brick at
/// the far end. Along a non-periodic edge, nothing is sent out of the domain.
#[test]
fn ghosts_go_to_the_bricks_within_range() {
    let d = domain([1.0, 1.0, 1.0], [true, false, false]);
    let bricks = Bricks::with_grid(&d, [4, 2, 1], 8, "--procs").unwrap();
    let range = 0.05;
    let mut out = Vec::new();
    bricks.ghost_ranks(DVec3::new(0.375, 0.25, 0.5), range, &mut out);
    assert!(out.is_empty(), "{out:?}");
    // Near the face x = 0.5 between bricks (1, 0) and (2, 0).
    bricks.ghost_ranks(DVec3::new(0.48, 0.25, 0.5), range, &mut out);
    assert_eq!(out, vec![bricks.rank_of([2, 0, 0])]);
    // Near the edge x = 0.5, y = 0.5.
    bricks.ghost_ranks(DVec3::new(0.48, 0.47, 0.5), range, &mut out);
    let mut want = vec![
        bricks.rank_of([2, 0, 0]),
        bricks.rank_of([1, 1, 0]),
        bricks.rank_of([2, 1, 0]),
    ];
    want.sort_unstable();
    assert_eq!(out, want);
    // Across the periodic boundary x = 0 ≡ 1.
    bricks.ghost_ranks(DVec3::new(0.01, 0.25, 0.5), range, &mut out);
    assert_eq!(out, vec![bricks.rank_of([3, 0, 0])]);
    // Near the non-periodic face y = 0: no brick beyond it.
    bricks.ghost_ranks(DVec3::new(0.375, 0.01, 0.5), range, &mut out);
    assert!(out.is_empty(), "{out:?}");
    // Two bricks on a periodic axis are each other's neighbour on both sides, sent once.
    let ring = Bricks::with_grid(&d, [2, 1, 1], 2, "--procs").unwrap();
    ring.ghost_ranks(DVec3::new(0.99, 0.5, 0.5), range, &mut out);
    assert_eq!(out, vec![0]);
    ring.ghost_ranks(DVec3::new(0.01, 0.5, 0.5), range, &mut out);
    assert_eq!(out, vec![1]);
}

/// Against brute force: a rank gets a ghost exactly when the particle lies within range of
/// its brick along every axis (the minimum image along the periodic one).
#[test]
fn ghosts_match_the_distance_to_every_brick() {
    let d = domain([0.3, 0.2, 0.4], [true, true, false]);
    let bricks = Bricks::with_grid(&d, [3, 2, 2], 12, "--procs").unwrap();
    let range = 0.02;
    let mut rng = CounterRng::new(11, 0, 0, RngStream::Insertion);
    let mut out = Vec::new();
    let mut sent = 0;
    for _ in 0..20_000 {
        let x = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * d.length();
        bricks.ghost_ranks(x, range, &mut out);
        sent += out.len();
        let owner = bricks.owner(x);
        for rank in (0..12).filter(|&r| r != owner) {
            let (lo, hi) = bricks.bounds(rank);
            let c = 0.5 * (lo + hi);
            let sep = d.minimum_image(x - c).abs() - 0.5 * (hi - lo);
            let within = sep.x < range && sep.y < range && sep.z < range;
            assert_eq!(out.contains(&rank), within, "{x} to {rank}: {out:?}");
        }
    }
    assert!(sent > 2_000, "only {sent} ghosts");
}

/// A brick narrower than the interaction range is refused, naming the field and the axis.
#[test]
fn bricks_narrower_than_the_range_are_refused() {
    let d = domain([0.025, 0.025, 0.08], [true, true, false]);
    let ok = Bricks::with_grid(&d, [1, 1, 4], 4, "--procs").unwrap();
    assert!(ok.check_range(0.0012, "--procs").is_ok());
    let thin = Bricks::with_grid(&d, [1, 1, 80], 80, "--procs").unwrap();
    let e = thin.check_range(0.0012, "--procs").unwrap_err().to_string();
    assert!(e.contains("--procs") && e.contains("along z"), "{e}");
}

/// The invariant the exchange rests on: of two particles closer than the range (minimum
/// image) with different owners, each is a ghost on the other's owner, so each rank sees every
/// partner of the particles it owns.
#[test]
fn every_partner_of_an_owned_particle_is_on_its_rank() {
    let d = domain([0.3, 0.2, 0.4], [true, false, true]);
    let bricks = Bricks::with_grid(&d, [3, 2, 2], 12, "--procs").unwrap();
    let range = 0.03;
    let mut rng = CounterRng::new(12, 0, 0, RngStream::Insertion);
    let (mut a, mut b, mut straddling) = (Vec::new(), Vec::new(), 0);
    for _ in 0..50_000 {
        let x = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * d.length();
        let dir = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
        let y = d.wrap(x + dir.normalize_or_zero() * range * 0.999 * rng.uniform());
        let y = DVec3::new(y.x, y.y.clamp(0.0, 0.2), y.z);
        if d.minimum_image(x - y).length() >= range {
            continue;
        }
        let (ox, oy) = (bricks.owner(x), bricks.owner(y));
        if ox == oy {
            continue;
        }
        straddling += 1;
        bricks.ghost_ranks(x, range, &mut a);
        bricks.ghost_ranks(y, range, &mut b);
        assert!(
            a.contains(&oy),
            "{x} (rank {ox}) is not on rank {oy} of {y}: {a:?}"
        );
        assert!(
            b.contains(&ox),
            "{y} (rank {oy}) is not on rank {ox} of {x}: {b:?}"
        );
    }
    assert!(straddling > 5_000, "only {straddling} straddling pairs");
}
