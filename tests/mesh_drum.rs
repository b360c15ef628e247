//! A rotating drum drawn as a mesh against the `Cylinder` wall it approximates: the same bed,
//! end plates and spin give the same kinetic energy and the same angle of the bed (the angle
//! of its centre of mass from the vertical) within a few per cent, and the torque the bed puts
//! on the mesh drum has the sign and the size of the bed's weight's moment about the axis.

mod common;

use common::*;
use grist::dem::mesh::TriMesh;
use grist::prelude::*;
use std::f64::consts::TAU;

const R_DRUM: f64 = 1e-2;
const DEPTH: f64 = 6e-3;
const OMEGA: f64 = 12.0;

/// The drum's side, radius [`R_DRUM`] along y from 0 to [`DEPTH`], as `n` segments of two
/// triangles.
fn drum_mesh(n: usize) -> TriMesh {
    let at = |k: usize, y: f64| {
        let a = TAU * (k % n) as f64 / n as f64;
        DVec3::new(R_DRUM * a.cos(), y, R_DRUM * a.sin())
    };
    let tris = (0..n)
        .flat_map(|k| {
            let (a0, a1, b0, b1) = (at(k, 0.0), at(k + 1, 0.0), at(k, DEPTH), at(k + 1, DEPTH));
            [[a0, a1, b1], [a0, b1, b0]]
        })
        .collect();
    TriMesh::new(tris).unwrap()
}

/// What a drum run gives, averaged over its last 0.1 s: the kinetic energy (J), the angle of
/// the bed's centre of mass from straight down (degrees, positive in the drum's sense) and,
/// for the mesh, the torque on the drum about y (N·m) and the weight's moment about the axis.
struct Drum {
    kinetic: f64,
    angle: f64,
    torque: f64,
    moment: f64,
}

fn run(side: Wall, seed: u64) -> Drum {
    let (mats, id) = materials(bead(0.5, 0.5));
    let w = DVec3::new(0.0, OMEGA, 0.0);
    let plate = |y: f64, n: f64| {
        Wall::plane(
            &format!("plate{y}"),
            DVec3::new(0.0, y, 0.0),
            DVec3::Y * n,
            id,
        )
        .rotating(w)
    };
    let mut sim = Simulation::builder()
        .dt(5e-6)
        .seed(seed)
        .domain(Domain::new(
            DVec3::new(-0.011, -0.001, -0.011),
            DVec3::new(0.011, DEPTH + 0.001, 0.011),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![side.rotating(w), plate(0.0, 1.0), plate(DEPTH, -1.0)],
            insert: vec![Insert::Pack {
                region: Region::Cylinder {
                    axis: Axis::Y,
                    center: (0.0, 0.0),
                    radius: 0.009,
                    lo: 0.0006,
                    hi: DEPTH - 0.0006,
                },
                target: PackTarget::Count(300),
                template: Template::new(RadiusDistribution::Constant(5e-4), id),
                max_attempts: 1000,
            }],
        })
        .plugin(ContactPlugin::default())
        .plugin(earth_gravity())
        .build()
        .unwrap();
    sim.run(40_000).unwrap();
    let (mut sum, mut samples) = (
        Drum {
            kinetic: 0.0,
            angle: 0.0,
            torque: 0.0,
            moment: 0.0,
        },
        0.0,
    );
    for _ in 0..20 {
        sim.run(1000).unwrap();
        let torque = (sim.world().resource::<grist::core::GlobalScalars>())
            .get("drum.ty")
            .unwrap_or(0.0);
        let world = sim.world_mut();
        let mut q = world.query::<(&Position, &Velocity, &Mass)>();
        let (mut ke, mut m, mut com) = (0.0, 0.0, DVec3::ZERO);
        for (x, v, mass) in q.iter(world) {
            ke += 0.5 * mass.0 * v.0.length_squared();
            m += mass.0;
            com += mass.0 * x.0;
        }
        com /= m;
        let moment = DVec3::new(com.x, 0.0, com.z)
            .cross(DVec3::new(0.0, 0.0, -9.81) * m)
            .y;
        // Straight down is -z; the drum turns about +y, which takes +x down and lifts the
        // bed on the -x side: the angle is negative.
        sum.kinetic += ke;
        sum.angle += com.x.atan2(-com.z).to_degrees();
        sum.torque += torque;
        sum.moment += moment;
        samples += 1.0;
    }
    Drum {
        kinetic: sum.kinetic / samples,
        angle: sum.angle / samples,
        torque: sum.torque / samples,
        moment: sum.moment / samples,
    }
}

/// The mean of the runs of `side` with the seeds 9 to 12 (four packings): the bed's angle
/// varies by about 0.8° (one standard deviation) from one packing to the next and its kinetic
/// energy by about 8 %, so the difference of two means of four scatters by about 0.6°.
fn mean_of_four(side: impl Fn() -> Wall) -> Drum {
    let runs: Vec<Drum> = (9..=12).map(|seed| run(side(), seed)).collect();
    let mean = |f: fn(&Drum) -> f64| runs.iter().map(f).sum::<f64>() / runs.len() as f64;
    Drum {
        kinetic: mean(|d| d.kinetic),
        angle: mean(|d| d.angle),
        torque: mean(|d| d.torque),
        moment: mean(|d| d.moment),
    }
}

/// Measured: bed angles -27.16, -27.74, -26.76 and -26.44° (cylinder) against -26.16,
/// -25.20, -25.18 and -25.93° (mesh, 96 segments), means -27.0° and -25.6° (5.2 %); over six
/// packings -26.8° and -26.0°. The bars allow for the packings' scatter: the angles within
/// 7 % (1.8°, three standard deviations of the difference of the means), the kinetic
/// energies within 10 %; the mesh's torque 0.9 of the weight's moment (the end plates take
/// the rest).
#[test]
fn a_mesh_drum_turns_its_bed_as_the_cylinder_wall_does() {
    let id = MaterialId(0);
    let smooth = mean_of_four(|| Wall::cylinder("drum", Axis::Y, DVec3::ZERO, R_DRUM, true, id));
    let mesh = mean_of_four(|| Wall::mesh("drum", drum_mesh(96), DVec3::ZERO, id));
    println!(
        "kinetic energy {:e} J (cylinder) {:e} J (mesh); angle {:.2}° {:.2}°; mesh torque {:e} N·m, weight's moment {:e} N·m",
        smooth.kinetic, mesh.kinetic, smooth.angle, mesh.angle, mesh.torque, mesh.moment
    );
    assert!(rel(mesh.kinetic, smooth.kinetic) < 0.1);
    assert!((mesh.angle - smooth.angle).abs() < 0.07 * smooth.angle.abs());
    assert!(smooth.angle.abs() > 10.0, "the bed is lifted");
    assert!(
        mesh.torque * mesh.moment > 0.0,
        "the torque has the moment's sign"
    );
    let ratio = mesh.torque / mesh.moment;
    assert!(ratio > 0.5 && ratio < 1.0, "torque / moment = {ratio}");
}
