//! The boundary force of `addforce/steadystate` (SPEC section 5): the formula's direction and
//! magnitude on a hand-built block, its cap at a quarter cell per step, and particles launched
//! through the material's surface kept within a cell of it (and lost without it).

use glam::{BVec3, DVec3, UVec3};
use grist::euler::EulerGrid;
use grist::prelude::*;
use grist::steady::{
    AddForcePlugin, BoundaryForce, TargetField,
    force::{Particle, StepForce, boundary_force, material_around, steady_force, wrapping_axes},
};

mod common;

use common::forcing as config;

/// A steady state at rest on `grid` with the volume fractions `vf` (filled where > 0).
fn at_rest(grid: EulerGrid, vf: Vec<f64>) -> TargetField {
    let n = grid.len();
    TargetField {
        grid,
        filled: vf.iter().map(|v| *v > 0.0).collect(),
        vf,
        vel: vec![DVec3::ZERO; n],
        vel_var: vec![DVec3::ZERO; n],
        tau: Vec::new(),
        reference: None,
    }
}

#[test]
fn boundary_force_on_a_hand_built_block_matches_the_formula() {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(3e-3), 1e-3, "g").unwrap();
    assert_eq!(grid.n, UVec3::splat(3));
    let n = grid.len();
    // Material in the bottom layer and in one corner cell of the middle layer.
    let vf: Vec<f64> = (0..n)
        .map(|k| {
            let c = grid.coords(k);
            if c.z == 0 || (c.x, c.y, c.z) == (2, 2, 1) {
                0.55
            } else {
                0.0
            }
        })
        .collect();
    let field = at_rest(grid, vf.clone());
    let b = BoundaryForce {
        limit: 0.3,
        factor: 20.0,
    };
    let x = DVec3::new(1.4e-3, 1.6e-3, 1.45e-3);
    let got = boundary_force(&field, b, BVec3::FALSE, x, x + DVec3::new(0.0, 0.0, 1e-5));
    // The centre cell (1,1,1) is empty: every neighbour with vf > limit pulls with `factor`.
    let mut want = DVec3::ZERO;
    for (k, &v) in vf.iter().enumerate() {
        if grid.coords(k) != UVec3::splat(1) && v > b.limit {
            want += b.factor * (grid.center(k) - x).normalize();
        }
    }
    assert!(
        (got - want).length() <= 1e-12 * want.length(),
        "{got} vs {want}"
    );
    assert!(got.z < 0.0, "pulled down towards the material");
    // From inside the material (vf above the limit) there is no boundary force.
    let inside = grid.center(grid.index(UVec3::new(1, 1, 0)));
    assert_eq!(
        boundary_force(&field, b, BVec3::FALSE, inside, inside),
        DVec3::ZERO
    );
    // In a step, the boundary force moves a particle by at most a quarter of a cell: at a
    // DEM step it is the formula's; at a step of 50 ms, `|a|·dt² = h/4` in the same direction.
    let mut c = config(field.clone(), 1.0, false);
    c.boundary = Some(b);
    let m = 2.0;
    let at = |dt: f64| Particle {
        id: 1,
        x,
        v: DVec3::new(0.0, 0.0, 1e-5 / dt),
        m,
    };
    let small = steady_force(&field, &c, (0, 1), at(1e-5), None, 1e-5) / m;
    assert!(
        (small - want).length() <= 1e-12 * want.length(),
        "{small} vs {want}"
    );
    let dt = 0.05;
    let big = steady_force(&field, &c, (0, 1), at(dt), None, dt) / m;
    let quarter = 0.25 * field.grid.h.min_element();
    assert!(want.length() * dt * dt > quarter, "the cap must act here");
    assert!(
        (big.length() * dt * dt / quarter - 1.0).abs() < 1e-12,
        "{big} moves by {} m in a step",
        big.length() * dt * dt
    );
    assert!((big.normalize() - want.normalize()).length() < 1e-12);
}

/// The shortcut of the forcing (a particle that moves into a cell its own cell's mask says
/// holds material gets no boundary force) gives the same bits as the full evaluation, for
/// particles everywhere on a grid with a free surface, moving up to a cell and a half per
/// step in every direction, and round a periodic axis.
#[test]
fn the_material_mask_agrees_with_the_full_boundary_force() {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(4e-3), 1e-3, "g").unwrap();
    let n = grid.len();
    // A bed with a sloped surface, and one hole inside it.
    let vf: Vec<f64> = (0..n)
        .map(|k| {
            let c = grid.coords(k);
            let hole = (c.x, c.y, c.z) == (1, 2, 0);
            if c.z <= c.x / 2 + 1 && !hole {
                0.5
            } else {
                0.01
            }
        })
        .collect();
    let field = at_rest(grid, vf);
    let mut c = config(field.clone(), 0.0, false);
    c.boundary = Some(BoundaryForce {
        limit: 0.3,
        factor: 20.0,
    });
    let dt = 1e-3;
    let mut rng = CounterRng::new(3, 0, 0, RngStream::User);
    for wrap in [BVec3::FALSE, BVec3::new(false, true, false)] {
        let around = material_around(&field, 0.3, wrap);
        let mut full = StepForce::new(&field, &c, (0, 1), dt);
        full.wrap = wrap;
        let mut masked = full;
        masked.around = Some(&around);
        let (mut pushed, mut kept) = (0, 0);
        for id in 0..20_000 {
            let mut u = || rng.uniform();
            let x = DVec3::new(u(), u(), u()) * 4e-3;
            let v = (DVec3::new(u(), u(), u()) - 0.5) * 3e-3 / dt;
            let p = Particle { id, x, v, m: 1.0 };
            let want = full.on(p, None);
            assert_eq!(masked.on(p, None), want, "x = {x}, v = {v}");
            if want == DVec3::ZERO {
                kept += 1;
            } else {
                pushed += 1;
            }
        }
        assert!(pushed > 1000 && kept > 1000, "{pushed} pushed, {kept} not");
    }
}

/// Along a periodic axis that the grid spans, the grid wraps round: a step across the face
/// lands in the material on the other side (no force), the material across the face pulls
/// from where its image lies, and cells next to the face can be interior.
#[test]
fn the_boundary_force_wraps_round_periodic_axes() {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(3e-3), 1e-3, "g").unwrap();
    let n = grid.len();
    let domain = Domain::new(DVec3::ZERO, DVec3::splat(3e-3), [false, false, true]);
    let wrap = wrapping_axes(&grid, &domain);
    assert_eq!(wrap, BVec3::new(false, false, true));
    let other = Domain::new(DVec3::ZERO, DVec3::splat(4e-3), [true; 3]);
    assert_eq!(
        wrapping_axes(&grid, &other),
        BVec3::FALSE,
        "it does not span"
    );
    let b = BoundaryForce {
        limit: 0.3,
        factor: 20.0,
    };
    let field = |vf: Vec<f64>| at_rest(grid, vf);
    // All full: a step out through the top face lands in the bottom layer.
    let full = field(vec![0.55; n]);
    let x = DVec3::new(1.5e-3, 1.5e-3, 2.99e-3);
    let out = x + DVec3::new(0.0, 0.0, 2e-5);
    assert_eq!(boundary_force(&full, b, wrap, x, out), DVec3::ZERO);
    assert!(
        boundary_force(&full, b, BVec3::FALSE, x, out).z < 0.0,
        "off the grid"
    );
    // A cell is interior when all 27 bits of its mask are set.
    let interior = |wrap| {
        material_around(&full, b.limit, wrap)
            .into_iter()
            .map(|m| m == (1 << 27) - 1)
            .collect::<Vec<_>>()
    };
    let (deep, plain) = (interior(wrap), interior(BVec3::FALSE));
    let column = |k: usize| (grid.coords(k).x, grid.coords(k).y) == (1, 1);
    assert!(
        (0..n).all(|k| deep[k] == column(k)),
        "the central column, top and bottom too"
    );
    assert!(
        (0..n).all(|k| plain[k] == (grid.coords(k) == UVec3::ONE)),
        "the centre only"
    );
    let all = interior(BVec3::TRUE);
    assert!(
        all.iter().all(|d| *d),
        "a fully wrapped full grid is all interior"
    );
    // Material in the bottom layer only: a particle in the (empty) top layer is pulled up,
    // towards the images of the bottom layer above the top face.
    let bottom = field(
        (0..n)
            .map(|k| if grid.coords(k).z == 0 { 0.55 } else { 0.0 })
            .collect(),
    );
    let x = DVec3::new(1.4e-3, 1.6e-3, 2.5e-3);
    let got = boundary_force(&bottom, b, wrap, x, x);
    let mut want = DVec3::ZERO;
    for k in (0..n).filter(|&k| grid.coords(k).z == 0) {
        want += b.factor * (grid.center(k) + DVec3::new(0.0, 0.0, 3e-3) - x).normalize();
    }
    assert!(
        (got - want).length() <= 1e-12 * want.length(),
        "{got} vs {want}"
    );
    assert!(got.z > 0.0);
}

/// Highest centre (m) any particle reaches in `steps` steps, and the particles left in the
/// grid at the end, for particles launched upward at 0.1 m/s from 1 mm below an interface at
/// z = 5 mm below which the steady state has material (vf 0.5, at rest, random walk σ = 0.01
/// m/s); fvf = 0.001 lets them cross it; the boundary force on or off.
fn launched_through_interface(boundary: Option<BoundaryForce>, steps: u64) -> (f64, usize) {
    let grid = EulerGrid::new(DVec3::ZERO, DVec3::splat(0.01), 1e-3, "g").unwrap();
    let n = grid.len();
    let below: Vec<bool> = (0..n).map(|k| grid.coords(k).z < 5).collect();
    let field = TargetField {
        grid,
        filled: below.clone(),
        vf: below.iter().map(|&b| if b { 0.5 } else { 0.0 }).collect(),
        vel: vec![DVec3::ZERO; n],
        vel_var: vec![DVec3::splat(1e-4); n],
        tau: Vec::new(),
        reference: None,
    };
    let mut c = config(field, 1e-3, true);
    c.boundary = boundary;
    let (materials, bead) = common::materials(common::bead(0.5, 0.5));
    let list = (0..25)
        .map(|k| {
            let x = DVec3::new(3.0 + (k % 5) as f64, 3.0 + (k / 5) as f64, 4.0) * 1e-3;
            ParticleSpec::new(x, 1e-4, bead).with_velocity(DVec3::new(0.0, 0.0, 0.1))
        })
        .collect();
    let mut sim = Simulation::builder()
        .dt(1e-4)
        .seed(5)
        .domain(Domain::new(
            DVec3::splat(-1.0),
            DVec3::splat(1.0),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(AddForcePlugin(c))
        .build()
        .unwrap();
    let mut top = f64::MIN;
    for _ in 0..steps {
        sim.step().unwrap();
        let world = sim.world_mut();
        for x in world.query::<&Position>().iter(world) {
            top = top.max(x.0.z);
        }
    }
    let world = sim.world_mut();
    let inside = world
        .query::<&Position>()
        .iter(world)
        .filter(|x| grid.cell_of(x.0).is_some())
        .count();
    (top, inside)
}

#[test]
fn the_boundary_force_keeps_particles_within_a_cell_of_the_interface() {
    let b = BoundaryForce {
        limit: 0.05,
        factor: 20.0,
    };
    let (top, inside) = launched_through_interface(Some(b), 100_000);
    println!(
        "boundary force on: highest centre {top:.6} m after 100,000 steps, {inside}/25 in the grid"
    );
    assert!(
        top < 6e-3,
        "a particle rose to {top} m (interface at 5 mm, cells of 1 mm)"
    );
    assert_eq!(inside, 25);
    let (top, inside) = launched_through_interface(None, 2_000);
    println!(
        "boundary force off: highest centre {top:.4} m after 2,000 steps, {inside}/25 in the grid"
    );
    assert!(
        top > 0.01 && inside == 0,
        "without it they leave: {top} m, {inside} left"
    );
}
