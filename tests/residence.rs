//! Residence times against kinematics: particles crossing an inlet and an outlet region at
//! constant velocity are timed to one step of the analytic `distance / speed`.

use glam::DVec3;
use grist::io::{ResidenceConfig, ResidencePlugin};
use grist::prelude::*;

mod common;

#[test]
fn residence_times_of_uniform_motion_match_distance_over_speed_to_a_step() {
    let dir = std::env::temp_dir().join(format!("grist_residence_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = dir.join("residence.csv");
    let (materials, bead) = common::materials(common::bead(0.5, 0.5));
    let dt = 1e-4;
    let speeds: Vec<f64> = (0..20).map(|k| 0.1 + 0.013 * k as f64).collect();
    let list = speeds
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let x = DVec3::new(0.005, 0.002 * k as f64, 0.0);
            ParticleSpec::new(x, 1e-4, bead).with_velocity(DVec3::new(v, 0.0, 0.0))
        })
        .collect();
    let slab = |lo: f64, hi: f64| Region::Box {
        lo: DVec3::new(lo, -1.0, -1.0),
        hi: DVec3::new(hi, 1.0, 1.0),
    };
    let mut sim = Simulation::builder()
        .dt(dt)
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
        .plugin(ResidencePlugin(ResidenceConfig {
            id: "res".into(),
            group: None,
            inlet: slab(0.01, 0.02),
            outlet: slab(0.05, 0.06),
            path: path.clone(),
        }))
        .build()
        .unwrap();
    sim.run(5000).unwrap();
    let csv = std::fs::read_to_string(&path).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("id,t_in,t_out,residence_time"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), speeds.len(), "every particle exits once");
    let mut worst: f64 = 0.0;
    for row in &rows {
        let v = speeds[row[0] as usize];
        let exact = 0.04 / v;
        // Tagging and timing happen at step times: each is late by less than a step.
        assert!(
            (row[3] - exact).abs() < dt,
            "v = {v}: {} vs {exact}",
            row[3]
        );
        assert!((row[3] - (row[2] - row[1])).abs() < 1e-15);
        worst = worst.max((row[3] - exact).abs());
    }
    let scalars = sim.world().resource::<GlobalScalars>();
    assert_eq!(scalars.get("res.exits"), Some(20.0));
    let mean = rows.iter().map(|r| r[3]).sum::<f64>() / 20.0;
    assert!((scalars.get("res.mean_residence_time").unwrap() - mean).abs() < 1e-12);
    println!("20 residence times within {worst:.1e} s of 0.04 m / v (dt = {dt} s)");
    std::fs::remove_dir_all(&dir).unwrap();
}
