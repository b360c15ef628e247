//! Runs the examples the book includes, so that the book's code cannot rot: `custom_force`
//! checks its own result against the terminal velocity, `settle` and `state_cells` must run to the end,
//! `mixing_plot`'s reading and interpolation are checked on a known table.

use glam::DVec3;

#[path = "../examples/custom_force.rs"]
mod custom_force;
#[path = "../examples/mixing_plot.rs"]
#[allow(dead_code)] // its `main` is the example's, not the test's
mod mixing_plot;
#[path = "../examples/settle.rs"]
mod settle;
#[path = "../examples/silo_rate.rs"]
#[allow(dead_code)] // its `main` is the example's, not the test's
mod silo_rate;
#[path = "../examples/silo_stl.rs"]
#[allow(dead_code)] // its `main` is the example's, not the test's
mod silo_stl;
#[path = "../examples/state_cells.rs"]
#[allow(dead_code)] // its `main` is the example's, not the test's
mod state_cells;

#[test]
fn custom_force_example_reaches_terminal_velocity() {
    custom_force::main().unwrap();
}

#[test]
fn state_cells_example_reads_the_bundled_state() {
    let (full, flowing) = state_cells::summarize(state_cells::BUNDLED).unwrap();
    // The drum's bed fills about a third of its 21 × 21 cross-section of cells.
    assert!(
        full > 300 && flowing > 10 && flowing < full,
        "{full} {flowing}"
    );
}

/// The committed silo mesh is what `cargo run --example silo_stl` writes, and it is a closed
/// cylinder wall and an annular floor: 192 triangles whose areas add up to the wall's
/// `2πRH` and the floor's `π(R² − r²)`, less the polygons' shortfall (below 0.3 %).
#[test]
fn the_bundled_silo_mesh_is_what_the_generator_writes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let silo = silo_stl::BUNDLED;
    let committed = std::fs::read_to_string(root.join(silo_stl::PATH)).unwrap();
    assert!(
        committed == silo.ascii_stl(),
        "regenerate with `cargo run --example silo_stl`"
    );
    let area = |t: &[[f64; 3]; 3]| {
        let (a, b, c) = (DVec3::from(t[0]), DVec3::from(t[1]), DVec3::from(t[2]));
        0.5 * (b - a).cross(c - a).length()
    };
    let tris = silo.triangles();
    assert_eq!(tris.len(), 4 * silo.segments);
    let total: f64 = tris.iter().map(|(_, t)| area(t)).sum();
    let (r, h, ri) = (silo.radius, silo.height, 0.5 * silo.orifice);
    let smooth = std::f64::consts::PI * (2.0 * r * h + r * r - ri * ri);
    assert!(
        total < smooth && total > 0.997 * smooth,
        "{total} against {smooth}"
    );
}

/// The discharge rate is minus the slope of the mass inside, fitted in the window only, from
/// either code's output; Beverloo's correlation is `C·ρ_b·√g·(D − k·d)^(5/2)`.
#[test]
fn silo_rate_fits_the_slope_in_its_window() {
    let csv = "step,time,particles,inside.mass,wall_time\n\
               0,0e0,0,NaN,0.0\n\
               1,5e-1,9,9e-1,0.1\n\
               2,1e0,8,8.8e-1,0.2\n\
               3,1.5e0,7,8.6e-1,0.3\n\
               4,2e0,6,5e-1,0.4\n";
    let curve = silo_rate::grist_curve(csv).unwrap();
    assert_eq!(curve.len(), 4, "the NaN row is dropped");
    let (w, n) = silo_rate::rate(&curve, 0.4, 1.6);
    assert_eq!(n, 3);
    assert!((w - 0.04).abs() < 1e-12, "{w}");
    let log = "    Step              t    Atoms            nin            min \n\
               2000 0.5 10 9 0.9\n\
               insertion: proc 0 at 10 %\n\
               4000 1.0 10 8 0.88\n";
    assert_eq!(
        silo_rate::liggghts_curve(log),
        vec![(0.5, 0.9), (1.0, 0.88)]
    );
    let b = silo_rate::beverloo(0.58, 1500.0, 0.012, 1.5, 0.002);
    assert!((b - 0.58 * 1500.0 * 9.81f64.sqrt() * 0.009f64.powf(2.5)).abs() < 1e-15);
}

#[test]
fn settle_example_runs() {
    settle::main().unwrap();
}

#[test]
fn mixing_plot_reads_thermo_columns_and_interpolates_the_crossing() {
    let csv = "step,time,particles,mixing.lacey,wall_time\n\
               0,0e0,10,NaN,0.0\n\
               10,1e0,10,5e-1,0.1\n\
               20,2e0,10,9e-1,0.2\n";
    let c = mixing_plot::curve(csv, "mixing.lacey").unwrap();
    assert_eq!(c, vec![(1.0, 0.5), (2.0, 0.9)]);
    // 0.8 lies three quarters of the way from 0.5 to 0.9.
    let t = mixing_plot::time_to_reach(&c, 0.8).unwrap();
    assert!((t - 1.75).abs() < 1e-12, "{t}");
    assert_eq!(mixing_plot::time_to_reach(&c, 0.95), None);
    let e = mixing_plot::curve(csv, "other.lacey").unwrap_err();
    assert!(e.contains("no column `other.lacey`"), "{e}");
    let svg = mixing_plot::svg(&[("a", "red", &c)]);
    assert!(
        svg.starts_with("<svg") && svg.contains("0.8 at 1.75 s"),
        "{svg}"
    );
}

/// Every example is registered in the root manifest and opens with one `//!` line saying what
/// it shows, followed by a blank doc line or the code.
#[test]
fn every_example_is_registered_and_opens_with_one_line_saying_what_it_shows() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let mut n = 0;
    for e in std::fs::read_dir(root.join("examples")).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "rs") {
            continue;
        }
        n += 1;
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        assert!(
            manifest.contains(&format!("name = \"{name}\"\npath = \"examples/{name}.rs\"")),
            "{name} is not registered in Cargo.toml"
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        let first = lines.next().unwrap_or_default();
        let second = lines.next().unwrap_or_default();
        assert!(
            first.starts_with("//! ") && first.ends_with('.') && !second.starts_with("//! "),
            "{name}: the first line must say in one `//!` sentence what it shows"
        );
    }
    assert!(n >= 9, "{n} examples");
}
