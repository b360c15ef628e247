//! Benchmarks what mesh walls cost: the silo closed as an STL-like mesh against the same silo as a `Cylinder` and a `Plane`.
//!
//! Both silos have the bundled silo's size (radius 18 mm, the mesh's side 96 triangles of 48
//! segments, its floor a fan of 48 more) and hold the same beads (2 mm glass, packed and then
//! settled under gravity). Each is timed on one thread in alternating blocks (mesh, plain,
//! mesh, plain, ...), so the two are measured back to back; the difference per particle-step is
//! what the mesh contacts cost over the primitive walls.
//!
//! `cargo run --release --example bench_silo_walls [-- --beads 4000 --settle 20000 --steps 5000
//! --rounds 3]`
//!
//! stdout: `mesh particle_steps_per_second=<n>`, `plain ...` and
//! `mesh_extra_ns_per_particle_step=<x>`; details on stderr.

use std::f64::consts::TAU;
use std::time::Instant;

use grist::dem::mesh::TriMesh;
use grist::dem::wall::Walls;
use grist::prelude::*;

const RADIUS: f64 = 0.018;
const HEIGHT: f64 = 0.08;
const SEGMENTS: usize = 48;

#[path = "common/args.rs"]
mod args;
use args::named as arg;

/// The closed silo: the bundled silo's side and a floor without an orifice (a fan of
/// triangles about the axis), m.
fn closed_silo() -> TriMesh {
    let at = |r: f64, k: usize, z: f64| {
        let a = TAU * (k % SEGMENTS) as f64 / SEGMENTS as f64;
        DVec3::new(r * a.cos(), r * a.sin(), z)
    };
    let tris = (0..SEGMENTS)
        .flat_map(|k| {
            let (a0, a1) = (at(RADIUS, k, 0.0), at(RADIUS, k + 1, 0.0));
            let (b0, b1) = (at(RADIUS, k, HEIGHT), at(RADIUS, k + 1, HEIGHT));
            [[a0, b1, a1], [a0, b0, b1], [DVec3::ZERO, a0, a1]]
        })
        .collect();
    TriMesh::new(tris).expect("the closed silo's triangles are well formed")
}

/// A silo with walls `walls(material)`, `beads` beads packed in it, on `threads` threads.
fn silo(
    walls: impl Fn(MaterialId) -> Vec<Wall>,
    beads: usize,
    threads: usize,
) -> Result<Simulation, SimError> {
    let mut materials = Materials::default();
    let glass = materials.add(
        "glass",
        Material {
            density: 2500.0,
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            restitution: 0.5,
            friction: 0.5,
            rolling_friction: 0.0,
        },
    );
    Simulation::builder()
        .dt(1e-5)
        .seed(20_261_222)
        .threads(threads)
        .domain(Domain::new(
            DVec3::new(-0.02, -0.02, -0.02),
            DVec3::new(0.02, 0.02, 0.085),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials,
            walls: walls(glass),
            insert: vec![Insert::Pack {
                region: Region::Cylinder {
                    axis: Axis::Z,
                    center: (0.0, 0.0),
                    radius: 0.0165,
                    lo: 0.0012,
                    hi: 0.078,
                },
                target: PackTarget::Count(beads),
                template: Template::new(RadiusDistribution::Uniform(9.5e-4, 1.05e-3), glass),
                max_attempts: 1000,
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
        .build()
}

/// The centre (m) and radius (m) of every bead of `sim`.
fn beads(sim: &mut Simulation) -> Vec<(DVec3, f64)> {
    (sim.world_mut())
        .query::<(&Position, &Radius)>()
        .iter(sim.world())
        .map(|(x, r)| (x.0, r.0))
        .collect()
}

/// How many triangles the beads of `sim` look up in `mesh` (its candidates), per bead.
fn candidates_per_bead(sim: &mut Simulation, mesh: &TriMesh) -> f64 {
    let beads = beads(sim);
    let (mut scratch, mut touches, mut count) = (Vec::new(), Vec::new(), 0);
    for &(x, r) in &beads {
        mesh.touches(x, r, &mut scratch, &mut touches);
        count += scratch.len();
    }
    count as f64 / beads.len().max(1) as f64
}

/// How many wall contacts the beads of `sim` have now (a mesh's patches counted once each).
fn wall_contacts(sim: &mut Simulation) -> usize {
    let beads = beads(sim);
    let walls = sim.world().resource::<Walls>();
    let mut count = 0;
    for (x, r) in beads {
        for wall in &walls.0 {
            let row = vec![DVec3::ZERO; wall.history_width()];
            wall.touches_read(x, r, &row, |_, _| count += 1);
        }
    }
    count
}

fn main() -> anyhow::Result<()> {
    let beads = arg("--beads", 4000) as usize;
    let settle = arg("--settle", 20_000);
    let steps = arg("--steps", 5_000);
    let rounds = arg("--rounds", 3);
    let mesh = closed_silo();
    eprintln!("closed silo: {} triangles", mesh.len());
    let mut sims = [
        silo(
            |m| vec![Wall::mesh("silo", mesh.clone(), DVec3::ZERO, m)],
            beads,
            2,
        )?,
        silo(
            |m| {
                vec![
                    Wall::cylinder("side", Axis::Z, DVec3::ZERO, RADIUS, true, m),
                    Wall::plane("floor", DVec3::ZERO, DVec3::Z, m),
                ]
            },
            beads,
            2,
        )?,
    ];
    let names = ["mesh", "plain"];
    for (sim, name) in sims.iter_mut().zip(names) {
        let t = Instant::now();
        sim.run(settle)?;
        let n = sim.particle_count();
        let contacts = wall_contacts(sim);
        eprintln!(
            "{name}: {n} beads settled {settle} steps in {:.1} s (2 threads), {contacts} wall contacts",
            t.elapsed().as_secs_f64()
        );
        sim.world_mut().insert_resource(Threads(1));
    }
    let mut secs = [0.0; 2];
    for round in 0..rounds {
        for (k, sim) in sims.iter_mut().enumerate() {
            let builds = sim.world().resource::<ContactState>().builds();
            let t = Instant::now();
            sim.run(steps)?;
            let s = t.elapsed().as_secs_f64();
            secs[k] += s;
            let rate = sim.particle_count() as f64 * steps as f64 / s;
            let state = sim.world().resource::<ContactState>();
            eprintln!(
                "round {round} {}: {steps} steps in {s:.2} s = {rate:.4e} particle-steps/s ({} neighbour builds, {} listed pairs)",
                names[k],
                state.builds() - builds,
                state.listed_pairs()
            );
        }
    }
    let rates: Vec<f64> = (sims.iter_mut().zip(secs))
        .map(|(sim, s)| sim.particle_count() as f64 * (rounds * steps) as f64 / s)
        .collect();
    let extra = 1e9 / rates[0] - 1e9 / rates[1];
    let contacts = wall_contacts(&mut sims[0]) as f64 / sims[0].particle_count() as f64;
    println!("mesh particle_steps_per_second={:.0}", rates[0]);
    println!("plain particle_steps_per_second={:.0}", rates[1]);
    println!("mesh_extra_ns_per_particle_step={extra:.1}");
    let fitted = mesh.clone().fit_to_radius(1.05e-3);
    eprintln!(
        "mesh / plain time per step {:.2}; {contacts:.3} wall contacts and {:.2} candidate triangles per bead",
        rates[1] / rates[0],
        candidates_per_bead(&mut sims[0], &fitted)
    );
    Ok(())
}
