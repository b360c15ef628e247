//! The settle-bed benchmark of `../shared/peers/liggghts/in.bench_settle`, shared by the
//! benchmark and the profiler: ~30,000 beads (d = 1 mm, ρ = 2500 kg/m³, Y = 1e7 Pa, ν = 0.3,
//! e = 0.5, μ = 0.5) packed at solid fraction 0.35 in a 25 mm × 25 mm box periodic in x and y,
//! above a floor at z = 0; Hertz-Mindlin, dt = 5e-6 s, skin 0.2 mm, gravity −z.

use grist::prelude::*;

/// Builds the benchmark bed (inserted, not settled), running on `threads` threads.
#[allow(dead_code)] // Not every example that includes this file builds the plain bed.
pub fn build(threads: usize) -> Result<Simulation, SimError> {
    build_wide(threads, 1.0, false)
}

/// The beads' material (glass, softened as in LIGGGHTS' benchmark).
const BEAD: Material = Material {
    density: 2500.0,
    youngs_modulus: 1e7,
    poisson_ratio: 0.3,
    restitution: 0.5,
    friction: 0.5,
    rolling_friction: 0.0,
};

/// The benchmark bed with `area` times the floor area (both sides `sqrt(area)` times as
/// long; as many more beads), running on `threads` threads; with `lattice`, the beads are
/// put on a simple cubic lattice of the same solid fraction instead of packed at random.
pub fn build_wide(threads: usize, area: f64, lattice: bool) -> Result<Simulation, SimError> {
    build_wide_with(threads, area, lattice, ContactConfig::default())
}

/// [`build_wide`] with the contacts configured by `contacts` (the law, the skin, how often
/// the storage is sorted).
pub fn build_wide_with(
    threads: usize,
    area: f64,
    lattice: bool,
    contacts: ContactConfig,
) -> Result<Simulation, SimError> {
    let mut materials = Materials::default();
    let bead = materials.add("bead", BEAD);
    let l = 0.025 * area.sqrt();
    Simulation::builder()
        .dt(5e-6)
        .seed(32_452_867)
        .threads(threads)
        .domain(Domain::new(
            DVec3::ZERO,
            DVec3::new(l, l, 0.08),
            [true, true, false],
        ))
        .plugin(DemPlugin {
            materials,
            walls: vec![Wall::plane("floor", DVec3::ZERO, DVec3::Z, bead)],
            insert: vec![insertion(l, bead, lattice)],
        })
        .plugin(ContactPlugin(contacts))
        .plugin(GravityPlugin {
            g: DVec3::new(0.0, 0.0, -9.81),
        })
        .build()
}

/// Writes the particle CSV `csv` to a fresh folder under the system's temporary one, for
/// [`from_file`]; returns the folder.
#[allow(dead_code)] // Only `bench_scaling` loads a bed from a file.
pub fn write_bed_file(csv: &str) -> anyhow::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("grist_bench_bed_{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("bed.csv"), csv)?;
    Ok(dir)
}

/// The bed of [`build_wide`] as a scenario that loads its beads from `dir/bed.csv`
/// (`FromFile`): the time of this call is a `FromFile` set-up.
#[allow(dead_code)] // Only `bench_scaling` loads a bed from a file.
pub fn from_file(threads: usize, area: f64, dir: &std::path::Path) -> anyhow::Result<Simulation> {
    let l = 0.025 * area.sqrt();
    let m = BEAD;
    let text = format!(
        r#"Scenario(
    name: "bench_bed", seed: 32452867, dt: 5e-6,
    domain: (lo: (0.0, 0.0, 0.0), hi: ({l:e}, {l:e}, 0.08), periodic: (true, true, false)),
    materials: {{"bead": (density: {:e}, youngs_modulus: {:e}, poisson_ratio: {:e},
        restitution: {:e}, friction: {:e}, rolling_friction: {:e})}},
    walls: [Plane(id: "floor", material: "bead", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0))],
    insert: [FromFile(path: "bed.csv", material: "bead")],
    systems: [Contacts(model: HertzMindlin, skin: 2e-4), Gravity(g: (0.0, 0.0, -9.81))],
    stages: [Run(steps: 1)],
)"#,
        m.density, m.youngs_modulus, m.poisson_ratio, m.restitution, m.friction, m.rolling_friction
    );
    let loaded = grist::scenario::load_str(&dir.join("bed.ron"), &text, Some(dir));
    loaded
        .and_then(|l| l.build(threads))
        .map_err(|e| anyhow::anyhow!("{e}"))
}

/// The bed's insertion over a floor of side `l` (m): packed at random to solid fraction 0.35,
/// or on a simple cubic lattice of that fraction (spacing `d·(π/6/0.35)^(1/3)`).
fn insertion(l: f64, bead: MaterialId, lattice: bool) -> Insert {
    let region = Region::Box {
        lo: DVec3::new(0.0, 0.0, 0.0015),
        hi: DVec3::new(l, l, 0.078),
    };
    let template = Template::new(RadiusDistribution::Constant(5e-4), bead);
    if lattice {
        let spacing = 1e-3 * (std::f64::consts::PI / 6.0 / 0.35).cbrt();
        return Insert::Lattice {
            region,
            spacing,
            template,
        };
    }
    Insert::Pack {
        region,
        target: PackTarget::VolumeFraction(0.35),
        template,
        max_attempts: 200,
    }
}

/// The benchmark bed after `settle` steps on `threads` threads. With the environment variable
/// `GRIST_BENCH_CACHE` set to a path prefix, the settled state is read from
/// `<prefix>.<settle>` when that file exists and written there otherwise, so that repeated
/// profiling skips the settling (the state is the restart file's, so the run continues
/// exactly as it would have).
#[allow(dead_code)] // Not every example that includes this file settles the bed.
pub fn settled(threads: usize, settle: u64) -> anyhow::Result<Simulation> {
    use grist::scenario::restart::{WorldState, capture, restore};
    let mut sim = build(threads)?;
    let Ok(prefix) = std::env::var("GRIST_BENCH_CACHE") else {
        sim.run(settle)?;
        return Ok(sim);
    };
    let path = format!("{prefix}.{settle}");
    if let Ok(text) = std::fs::read_to_string(&path) {
        let state: WorldState = ron::from_str(&text)?;
        restore(sim.world_mut(), &state)?;
        return Ok(sim);
    }
    sim.run(settle)?;
    std::fs::write(&path, ron::to_string(&capture(sim.world_mut())?)?)?;
    Ok(sim)
}
