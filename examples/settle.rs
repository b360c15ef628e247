//! Builds a simulation in code, without RON: 4,000 beads poured into a box settle.
//!
//! It pours 4,000 one-millimetre beads into a box periodic in x and y and lets them settle on the
//! floor, printing the kinetic energy as the bed comes to rest and its final packing.

use std::time::Instant;

use grist::prelude::*;

/// Runs the example (also called by `tests/examples.rs`).
pub fn main() -> anyhow::Result<()> {
    // ANCHOR: materials
    let mut materials = Materials::default();
    let glass = materials.add(
        "glass",
        Material {
            density: 2500.0,       // kg/m³
            youngs_modulus: 1e7,   // Pa (softened, as usual in DEM)
            poisson_ratio: 0.3,    // -
            restitution: 0.5,      // -
            friction: 0.5,         // Coulomb μ
            rolling_friction: 0.0, // CDT μ_r
        },
    );
    // ANCHOR_END: materials

    // ANCHOR: simulation
    let side = 15e-3; // m
    let mut sim = Simulation::builder()
        .dt(5e-6) // s, about 12 % of the Rayleigh time of a 1 mm bead
        .seed(42)
        .threads(std::thread::available_parallelism().map_or(1, |n| n.get()))
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(side, side, 0.05),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, glass)],
            insert: vec![Insert::Pack {
                region: Region::Box {
                    lo: DVec3::new(0.0, 0.0, 1e-3),
                    hi: DVec3::new(side, side, 0.045),
                },
                target: PackTarget::Count(4000),
                template: Template::new(RadiusDistribution::Constant(5e-4), glass),
                max_attempts: 200,
            }],
        })
        .plugin(ContactPlugin(ContactConfig {
            model: ContactModel::HertzMindlin,
            skin: 2e-4,
            ..ContactConfig::default()
        }))
        .plugin(GravityPlugin {
            g: DVec3::new(0.0, 0.0, -9.81),
        })
        .build()?;
    // ANCHOR_END: simulation
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }

    // ANCHOR: run
    let n = sim.particle_count();
    let start = Instant::now();
    let blocks = 30;
    for _ in 0..blocks {
        sim.run(1000)?;
        let ke = grist::dem::measure::kinetic_energy(sim.world_mut());
        println!(
            "step {:>6}  t = {:.3} s  kinetic energy = {ke:.3e} J",
            sim.clock().step,
            sim.clock().time()
        );
    }
    // ANCHOR_END: run
    let wall = start.elapsed().as_secs_f64();
    let top = {
        let world = sim.world_mut();
        let mut q = world.query::<&Position>();
        q.iter(world).map(|x| x.0.z).fold(0.0, f64::max)
    };
    println!(
        "{n} particles settled: bed top at {:.2} mm; {:.2e} particle-steps/s",
        top * 1e3,
        n as f64 * (blocks * 1000) as f64 / wall
    );
    Ok(())
}
