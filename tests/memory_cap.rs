//! The memory cap: the estimates of what a grid of Euler cells and a packing allocate hold
//! against what they do allocate (measured by a counting allocator), and a grid or a packing
//! whose estimate is twice the machine's available memory is refused at once, allocating
//! nothing large.

mod counting;

use std::{path::Path, time::Instant};

use grist::euler::{Property, cells::bytes_per_cell};

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;

/// A scenario of a `side`-metre cube with `count` beads of 0.5 mm packed in a corner box of
/// edge `pack` m and a `SteadyState` system on cells of `cell` m.
fn scenario(side: f64, pack: f64, count: u64, cell: f64) -> String {
    format!(
        r#"Scenario(
    name: "memory",
    dt: 1e-6,
    domain: (lo: (0, 0, 0), hi: ({side}, {side}, {side})),
    materials: {{
        "glass": (density: 2500.0, youngs_modulus: 1e7, poisson_ratio: 0.3, restitution: 0.5, friction: 0.5),
    }},
    insert: [
        Pack(region: Box(lo: (0, 0, 0), hi: ({pack}, {pack}, {pack})), count: {count}, radius: Constant(5e-4), material: "glass"),
    ],
    systems: [
        Contacts(),
        SteadyState(id: "s", nevery: 10, cell_size_absolute: {cell}, properties: [Vf, Vel, VelMsq, Stress],
            weighting_factor: 0.01, convergence_ratios: [0.9, 0.9, 0.9, 0.9],
            variances: [2.0, 2.0, 2.0, 2.0], nconverged: 5, window_size: 5),
    ],
    stages: [Run(steps: 10)],
)"#
    )
}

/// Peak bytes allocated while loading and building `text` (and `steps` steps), and the
/// error, if any.
fn peak_of(text: &str, steps: u64) -> (usize, Option<String>) {
    let out = std::env::temp_dir().join(format!("grist_memory_{}", std::process::id()));
    let base = counting::reset_peak();
    let result = grist::scenario::load_str(Path::new("memory.ron"), text, Some(&out))
        .and_then(|l| l.build(1));
    let error = match result {
        Ok(mut sim) => {
            sim.run(steps).unwrap();
            None
        }
        Err(e) => Some(e.to_string()),
    };
    (counting::peak() - base, error)
}

/// `text` is refused within a second, naming `keyword` and the memory cap, after allocating
/// less than 64 MiB.
fn refused_at_once(text: &str, keyword: &str) {
    let start = Instant::now();
    let (used, e) = peak_of(text, 0);
    let e = e.unwrap_or_else(|| panic!("twice the machine's memory was accepted ({keyword})"));
    assert!(e.contains(keyword) && e.contains("memory cap"), "{e}");
    assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
    assert!(used < 64 << 20, "{used} bytes allocated before the refusal");
    println!("{e}");
}

#[test]
fn estimates_bound_the_allocations_and_twice_the_machine_is_refused_at_once() {
    let properties = [
        Property::Vf,
        Property::Vel,
        Property::VelMsq,
        Property::Stress,
    ];
    let per_cell = bytes_per_cell(&properties, true, true);
    let per_particle = grist::dem::insert::memory::bytes_per_particle(0, false);
    // Cells: 50³ against 5³ (the difference is the cells' own cost).
    let (small, e) = peak_of(&scenario(0.1, 0.01, 100, 0.02), 0);
    assert!(e.is_none(), "{e:?}");
    let (large, e) = peak_of(&scenario(0.1, 0.01, 100, 0.002), 0);
    assert!(e.is_none(), "{e:?}");
    let measured = (large - small) as f64 / (125_000.0 - 125.0);
    println!("per cell: estimate {per_cell:.0} bytes, measured {measured:.0} bytes");
    assert!(
        per_cell >= measured && per_cell <= 2.0 * measured,
        "cell estimate {per_cell} against {measured} measured"
    );
    // Particles: 20,000 against 100, packed and stepped (neighbour lists and histories).
    let (large, e) = peak_of(&scenario(0.1, 0.05, 20_000, 0.02), 20);
    assert!(e.is_none(), "{e:?}");
    let measured = (large - small) as f64 / (20_000.0 - 100.0);
    println!("per particle: estimate {per_particle:.0} bytes, measured {measured:.0} bytes");
    assert!(
        per_particle >= measured && per_particle <= 2.0 * measured,
        "particle estimate {per_particle} against {measured} measured"
    );
    let Some(available) = grist::core::memory::available() else {
        println!("skipped the refusals: this system does not say how much memory it has");
        return;
    };
    // A grid twice the machine: cells of the edge that gives 2·available/per_cell cells.
    let cells = 2.0 * available as f64 / per_cell;
    let text = scenario(1.0, 0.01, 100, 1.0 / cells.cbrt());
    refused_at_once(&text, "`systems[1].cell_size_absolute`");
    // A packing twice the machine.
    let count = (2.0 * available as f64 / per_particle) as u64;
    refused_at_once(&scenario(10.0, 10.0, count, 1.0), "`insert[0].count`");
    assert_eq!(
        counting::REFUSED.load(std::sync::atomic::Ordering::SeqCst),
        0
    );
}
