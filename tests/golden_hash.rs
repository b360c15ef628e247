//! The state hash (every particle's id, position, velocity and angular velocity bits) of each
//! bundled scenario after a few steps, against the value recorded when the arithmetic last
//! changed on purpose. A change that should not alter any result (a redesign, a faster
//! loop that does the same operations) must keep every hash; one that does must say why and
//! update the table, which this test prints when it fails.

use std::path::Path;

/// Scenario file, steps, hash (`{:016x}`). `drum_diffusion` only samples the DEM of
/// `drum_dem_mixing`, so the two share a hash. The silo runs until its first beads reach the
/// mesh floor.
const GOLDEN: &[(&str, u64, &str)] = &[
    ("chute.ron", 200, "98f8186593b9ef69"),
    ("drum_dem_mixing.ron", 200, "e2efd67e99e0207b"),
    ("drum_diffusion.ron", 200, "e2efd67e99e0207b"),
    ("drum_extrapolate.ron", 200, "68a5e29bf2353dc7"),
    ("drum_sample.ron", 200, "758860a33e5006d1"),
    ("settle.ron", 200, "fe16171d26ba0ad8"),
    ("silo.ron", 10000, "690e3aee02e72ead"),
];

#[test]
fn every_bundled_scenario_keeps_its_state_hash() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let mut bundled: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ron"))
        .collect();
    bundled.sort();
    let listed: Vec<String> = GOLDEN.iter().map(|(f, _, _)| (*f).to_owned()).collect();
    assert_eq!(
        bundled, listed,
        "every bundled scenario has a recorded hash"
    );
    let out = std::env::temp_dir().join(format!("grist_golden_{}", std::process::id()));
    let mut table = String::new();
    let mut wrong = Vec::new();
    for &(file, steps, want) in GOLDEN {
        let loaded = grist::scenario::load(&root.join(file), Some(&out.join(file)))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        let mut sim = loaded.build(1).unwrap_or_else(|e| panic!("{file}: {e}"));
        sim.run(steps).unwrap_or_else(|e| panic!("{file}: {e}"));
        let got = format!("{:016x}", sim.state_hash());
        table.push_str(&format!("    (\"{file}\", {steps}, \"{got}\"),\n"));
        if got != want {
            wrong.push(file);
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        wrong.is_empty(),
        "state hashes changed for {wrong:?}; if on purpose, the table is now:\n{table}"
    );
}
