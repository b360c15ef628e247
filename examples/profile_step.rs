//! Profiles the timestep on the benchmark's settled bed, system by system.
//!
//! It times each system of the timestep on the settled bed of the benchmark, so that optimisation
//! starts from a measured breakdown.
//!
//! `cargo run --release --example profile_step -- [SETTLE_STEPS] [THREADS] [TIMED_STEPS]`
//! (defaults 15000, 1, 600). Prints nanoseconds per particle-step for each system, including
//! `EulerAverage`s on cells of three diameters evaluated every step, of every property but the
//! stress (`euler_average`) and of every property (`euler_with_stress`), which are not part of
//! the DEM step and are reported as fractions of it. Each averaging system is timed alone on
//! the bed, in a phase of its own (`TIMED_STEPS` per phase), on every other step; the steps
//! between are the plain DEM step.
//!
//! The timed steps run in six blocks and every figure is the fastest block's, so that what
//! other tenants of a shared machine take out of one block does not reach the figures; two
//! builds compared this way, alternated, agree to a few per cent where single sums differ by
//! 20 %. With `GRIST_BENCH_CACHE=<prefix>` the settled bed is saved on the first run and read
//! back on later ones (see `common/bench_bed.rs`), which cuts a run from ~50 s to ~8 s.

use std::time::Instant;

use bevy_ecs::system::IntoSystem;
use grist::dem::{contact, gravity, integrate, wall};
use grist::euler::{
    CellSize, EulerConfig, EulerField, Property, average::average_cells, cells::CellOf,
};
use grist::prelude::*;

#[path = "common/args.rs"]
mod args;
#[path = "common/bench_bed.rs"]
mod bench_bed;
use args::positional as arg;

fn main() -> anyhow::Result<()> {
    let (settle, threads, steps) = (arg(1, 15_000), arg(2, 1) as usize, arg(3, 600));
    let mut sim = bench_bed::settled(2, settle)?;

    // The same systems as `SimStep`, in its order, run one by one and timed.
    let world = sim.world_mut();
    world.insert_resource(Threads(threads));
    let systems = [
        (
            "initial_integrate",
            world.register_system(integrate::initial_integrate),
        ),
        ("move_walls", world.register_system(wall::move_walls)),
        (
            "update_neighbors",
            world.register_system(contact::update_neighbors),
        ),
        (
            "compute_contacts",
            world.register_system(contact::compute_contacts),
        ),
        (
            "apply_gravity",
            world.register_system(gravity::apply_gravity),
        ),
        (
            "final_integrate",
            world.register_system(integrate::final_integrate),
        ),
    ];
    // The averaging systems of the Euler benchmark (issue 4): every property but the stress,
    // and every property. Each is timed alone on the bed (its cells the only ones in the
    // world), as a scenario would run it.
    let without_stress: Vec<Property> = Property::ALL
        .into_iter()
        .filter(|p| !matches!(p, Property::Stress | Property::Pressure))
        .collect();
    let builds0 = world.resource::<ContactState>().builds();
    // Every figure is the smallest of its block means, which keeps what other tenants of a
    // shared machine take out of the figures (a block they disturb is slower, never faster).
    const BLOCKS: u64 = 6;
    let per_block = (steps / BLOCKS).max(2) & !1;
    let contacts = systems
        .iter()
        .position(|(name, _)| *name == "compute_contacts")
        .unwrap_or_default();
    // The DEM step without averaging (the reference), over both phases.
    let mut plain = vec![f64::INFINITY; systems.len()];
    let mut euler = Vec::new();
    for (id, properties) in [
        ("euler_average", without_stress),
        ("euler_with_stress", Property::ALL.to_vec()),
    ] {
        let owner = EulerField::spawn(
            world,
            &EulerConfig::new(id, 1, CellSize::Relative(3.0), properties),
            id,
        )?;
        let average = world.register_system((move || owner).pipe(average_cells));
        let stress = world
            .get_resource::<contact::VirialRequests>()
            .is_some_and(|r| !r.0.is_empty());
        // Steps alternate between the plain DEM step and the DEM step followed by the
        // averaging; on the latter, a stress system also has the contact kernel tally the
        // virials (as it asks for them), so the kernel's difference is part of its cost.
        let (mut best, mut best_euler) = (Times::new(systems.len(), f64::INFINITY), f64::INFINITY);
        for _ in 0..BLOCKS {
            let (mut block, mut block_euler) = (Times::new(systems.len(), 0.0), 0.0);
            for step in 0..per_block {
                let k = (step % 2) as usize;
                world.insert_resource(contact::VirialRequests(if stress && k == 1 {
                    vec![1]
                } else {
                    vec![]
                }));
                world.resource_mut::<SimClock>().step += 1;
                for (s, (_, system)) in systems.iter().enumerate() {
                    let t = Instant::now();
                    world.run_system(*system)?;
                    block.half[k][s] += t.elapsed().as_secs_f64();
                }
                if k == 1 {
                    let t = Instant::now();
                    world.run_system(average)?;
                    block_euler += t.elapsed().as_secs_f64();
                }
            }
            best.keep_smaller(&block);
            best_euler = best_euler.min(block_euler);
            // The plain step: the kernel of the plain steps, every other system over all
            // steps (so that neighbour rebuilds count at the rate they happen).
            for (s, p) in plain.iter_mut().enumerate() {
                let t = if s == contacts {
                    block.half[0][s]
                } else {
                    0.5 * (block.half[0][s] + block.half[1][s])
                };
                *p = p.min(t);
            }
        }
        // What the virial adds to the kernel, within this phase.
        let kernel_extra = (best.half[1][contacts] - best.half[0][contacts]).max(0.0);
        euler.push((id, best_euler, stress.then_some(kernel_extra)));
        // Remove this system before timing the next.
        let cells: Vec<bevy_ecs::entity::Entity> = world
            .query::<(bevy_ecs::entity::Entity, &CellOf)>()
            .iter(world)
            .filter(|(_, of)| of.0 == owner)
            .map(|(e, _)| e)
            .collect();
        for e in cells {
            world.despawn(e);
        }
        world.despawn(owner);
        world.insert_resource(contact::VirialRequests(vec![]));
    }
    let n = world.query::<&ParticleId>().iter(world).count() as f64;
    // Seconds per step of one kind → ns per particle-step.
    let per = |s: f64| s / ((per_block / 2) as f64 * n) * 1e9;
    let dem: f64 = plain.iter().sum();
    println!(
        "{n} particles, {BLOCKS} blocks of {per_block} steps per phase, {threads} thread(s); each figure the fastest block's"
    );
    for (s, (name, _)) in systems.iter().enumerate() {
        println!(
            "{name:>18}: {:7.1} ns/particle-step ({:4.1} %)",
            per(plain[s]),
            100.0 * plain[s] / dem
        );
    }
    println!(
        "{:>18}: {:7.1} ns/particle-step; {} neighbour builds in all",
        "total",
        per(dem),
        world.resource::<ContactState>().builds() - builds0
    );
    let touching = contact::pairs_in_contact(world).len() as f64;
    println!(
        "{:>18}: {:.2} listed and {:.2} touching pairs per particle",
        "pairs",
        world.resource::<ContactState>().listed_pairs() as f64 / n,
        touching / n
    );
    // The stress costs its averaging plus what the virial adds to the contact kernel.
    for (name, s, kernel_extra) in euler {
        if let Some(extra) = kernel_extra {
            println!(
                "{:>18}: {:7.1} ns/particle-step",
                "virial in kernel",
                per(extra)
            );
        }
        let cost = s + kernel_extra.unwrap_or(0.0);
        println!(
            "{name:>18}: {:7.1} ns/particle-step ({:.1} % of the DEM step)",
            per(cost),
            100.0 * cost / dem
        );
    }
    Ok(())
}

/// Seconds spent per system over one block, for each kind of step (plain, and followed by
/// the averaging).
struct Times {
    half: [Vec<f64>; 2],
}

impl Times {
    fn new(systems: usize, fill: f64) -> Self {
        Self {
            half: [vec![fill; systems], vec![fill; systems]],
        }
    }

    fn keep_smaller(&mut self, other: &Times) {
        for (mine, theirs) in self.half.iter_mut().zip(&other.half) {
            for (a, b) in mine.iter_mut().zip(theirs) {
                *a = a.min(*b);
            }
        }
    }
}
