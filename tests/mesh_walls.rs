//! Mesh walls against the plane wall they approximate: a flat mesh of two triangles gives a
//! sphere the same impact, rebound, spin and sliding, to 1e-12 relative, on its faces and on
//! the shared diagonal edge, with the tangential history carried across the edge.

mod common;

use common::*;
use grist::dem::mesh::TriMesh;
use grist::prelude::*;

const R: f64 = 5e-4;

/// The floor `z = 0` over `[-0.4, 0.4]²` m as two triangles sharing the diagonal `x = y`.
fn floor_mesh(id: MaterialId) -> Wall {
    let (a, b, c, d) = (
        DVec3::new(-0.4, -0.4, 0.0),
        DVec3::new(0.4, -0.4, 0.0),
        DVec3::new(0.4, 0.4, 0.0),
        DVec3::new(-0.4, 0.4, 0.0),
    );
    let mesh = TriMesh::new(vec![[a, b, c], [a, c, d]]).unwrap();
    Wall::mesh("floor", mesh, DVec3::ZERO, id)
}

/// One sphere over `wall` with velocity `v` and spin `w`, without gravity.
fn shot(wall: Wall, x: DVec3, v: DVec3, w: DVec3) -> Simulation {
    let (mats, id) = materials(bead(0.5, 0.5));
    assert_eq!(id, MaterialId(0));
    Simulation::builder()
        .dt(1e-6)
        .domain(Domain::new(
            DVec3::splat(-0.5),
            DVec3::splat(0.5),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![wall],
            insert: vec![Insert::Particles(vec![
                ParticleSpec::new(x, R, id).with_velocity(v).with_omega(w),
            ])],
        })
        .plugin(ContactPlugin::default())
        .build()
        .unwrap()
}

/// Relative difference of two vectors, against the larger.
fn vrel(a: DVec3, b: DVec3) -> f64 {
    (a - b).length() / a.length().max(b.length()).max(f64::MIN_POSITIVE)
}

/// Straight and oblique impacts (with spin, so the tangential spring loads), on a face and on
/// the shared diagonal, step by step: the mesh's trajectory is the plane's to 1e-12.
#[test]
fn impacts_on_a_flat_mesh_are_the_plane_walls_to_1e_12() {
    let id = MaterialId(0);
    let cases = [
        (
            DVec3::new(0.1, -0.2, R * 1.001),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::ZERO,
        ),
        (
            DVec3::new(0.05, 0.05, R * 1.001),
            DVec3::new(0.3, 0.2, -1.0),
            DVec3::new(0.0, 50.0, 0.0),
        ),
        // Sliding along the diagonal edge, then off it onto a face.
        (
            DVec3::new(0.0, 0.0, R * 1.001),
            DVec3::new(0.5, 0.45, -0.5),
            DVec3::new(-20.0, 10.0, 0.0),
        ),
    ];
    for (x, v, w) in cases {
        let mut mesh = shot(floor_mesh(id), x, v, w);
        let mut plane = shot(Wall::plane("floor", DVec3::ZERO, DVec3::Z, id), x, v, w);
        for step in 0..200 {
            mesh.run(1).unwrap();
            plane.run(1).unwrap();
            let (xm, vm, wm) = particle(&mut mesh, 0);
            let (xp, vp, wp) = particle(&mut plane, 0);
            assert!(vrel(xm, xp) < 1e-12, "step {step}: x {xm} against {xp}");
            assert!(vrel(vm, vp) < 1e-12, "step {step}: v {vm} against {vp}");
            assert!(vrel(wm, wp) < 1e-12, "step {step}: w {wm} against {wp}");
        }
        let (_, vm, _) = particle(&mut mesh, 0);
        assert!(vm.z > 0.0, "no rebound: {vm}");
    }
}

/// A bed falling into a mesh box (floor and four sides, 10 triangles, the floor turning
/// about the z axis): the same bits on one and two threads, and the mesh holds the bed (no
/// particle below the floor).
#[test]
fn a_bed_in_a_mesh_box_is_the_same_on_one_and_two_threads() {
    let run = |threads: usize| {
        let (mats, id) = materials(bead(0.5, 0.5));
        let l = 8e-3;
        let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z) * l;
        let quad = |a: DVec3, b: DVec3, c: DVec3, d: DVec3| [[a, b, c], [a, c, d]];
        let mut tris = Vec::new();
        tris.extend(quad(
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.),
        ));
        tris.extend(quad(
            v(0., 0., 0.),
            v(0., 1., 0.),
            v(0., 1., 3.),
            v(0., 0., 3.),
        ));
        tris.extend(quad(
            v(1., 0., 0.),
            v(1., 0., 3.),
            v(1., 1., 3.),
            v(1., 1., 0.),
        ));
        tris.extend(quad(
            v(0., 0., 0.),
            v(0., 0., 3.),
            v(1., 0., 3.),
            v(1., 0., 0.),
        ));
        tris.extend(quad(
            v(0., 1., 0.),
            v(1., 1., 0.),
            v(1., 1., 3.),
            v(0., 1., 3.),
        ));
        let mesh = Wall::mesh("box", TriMesh::new(tris).unwrap(), v(0.5, 0.5, 0.0), id)
            .rotating(DVec3::new(0.0, 0.0, 5.0));
        let mut sim = Simulation::builder()
            .dt(5e-6)
            .seed(3)
            .threads(threads)
            .domain(Domain::new(
                DVec3::splat(-1e-3),
                v(1.0, 1.0, 3.0) + 1e-3,
                [false; 3],
            ))
            .plugin(DemPlugin {
                materials: mats,
                walls: vec![mesh],
                insert: vec![Insert::Pack {
                    region: Region::Box {
                        lo: v(0.0, 0.0, 0.1),
                        hi: v(1.0, 1.0, 2.5),
                    },
                    target: PackTarget::VolumeFraction(0.3),
                    template: Template {
                        radius: RadiusDistribution::Uniform(3e-4, 5e-4),
                        material: id,
                        group: Group::default(),
                        velocity: DVec3::new(0.0, 0.0, -0.5),
                    },
                    max_attempts: 1000,
                }],
            })
            .plugin(ContactPlugin::default())
            .plugin(earth_gravity())
            .build()
            .unwrap();
        assert!(sim.particle_count() > 300, "{}", sim.particle_count());
        sim.run(3000).unwrap();
        let mut q = sim.world_mut().query::<&Position>();
        let lowest = q.iter(sim.world()).map(|p| p.0.z).fold(f64::MAX, f64::min);
        assert!(
            lowest > 0.0,
            "a particle fell through the floor: z = {lowest}"
        );
        sim.state_hash()
    };
    assert_eq!(run(1), run(2));
}

/// `grist run` of a bed in a sinking, turning mesh cup (`tests/scenarios/good/mesh_small.ron`),
/// and `grist resume` from its restart file half way, on one and two threads: the same
/// particles, to the bit, at the end (the mesh's offset and every per-patch history are in
/// the restart file; its triangles come from the scenario again).
#[test]
fn a_run_with_a_mesh_wall_resumes_to_the_same_bits() {
    use std::process::Command;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("grist_mesh_resume_{}", std::process::id()));
    let whole = tmp.join("whole");
    let o = Command::new(env!("CARGO_BIN_EXE_grist"))
        .args(["run", "--quiet", "--out"])
        .arg(&whole)
        .arg(root.join("tests/scenarios/good/mesh_small.ron"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let end = grist::scenario::restart::read(&whole.join("end.restart")).unwrap();
    for threads in ["1", "2"] {
        let resumed = tmp.join(format!("resumed_{threads}"));
        let o = Command::new(env!("CARGO_BIN_EXE_grist"))
            .args(["resume", "--quiet", "--threads", threads, "--out"])
            .arg(&resumed)
            .arg(whole.join("mid.restart"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let again = grist::scenario::restart::read(&resumed.join("end.restart")).unwrap();
        assert_eq!(again.world.step, 600);
        assert_eq!(
            again.world.particles, end.world.particles,
            "{threads} thread(s)"
        );
        assert_eq!(
            std::fs::read(resumed.join("end.csv")).unwrap(),
            std::fs::read(whole.join("end.csv")).unwrap()
        );
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// A layer of 25 beads at rest on a flat mesh floor carries its weight: the mesh's published
/// `fz` is `−m·g` summed (to 1e-6 relative), `fx` and `fy` vanish, and the torque about the
/// floor's centre is the weights' moment `Σ (x − c) × (m g)` (to 1e-6 of its scale). The mesh
/// dump's per-triangle forces, read back by VTK's reader, add up to the published force (to
/// 1e-12), and its pressures times the areas to the weight.
#[test]
fn a_bed_at_rest_on_a_mesh_floor_carries_its_weight() {
    let tmp = std::env::temp_dir().join(format!("grist_mesh_dump_{}", std::process::id()));
    let (mats, id) = materials(bead(0.5, 0.5));
    let mut list = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            let x = DVec3::new(
                -0.004 + 1.5e-3 * i as f64,
                -0.003 + 1.5e-3 * j as f64,
                R * 0.999,
            );
            list.push(ParticleSpec::new(x, R, id));
        }
    }
    let mut sim = Simulation::builder()
        .dt(2e-6)
        .domain(Domain::new(
            DVec3::splat(-0.5),
            DVec3::splat(0.5),
            [false; 3],
        ))
        .plugin(DemPlugin {
            materials: mats,
            walls: vec![floor_mesh(id)],
            insert: vec![Insert::Particles(list)],
        })
        .plugin(ContactPlugin::default())
        .plugin(earth_gravity())
        .plugin(grist::io::DumpMeshPlugin {
            every: 40_000,
            dir: tmp.clone(),
            name: "floor".into(),
            walls: vec![],
        })
        .build()
        .unwrap();
    sim.run(40_000).unwrap();
    let scalars = sim.world().resource::<grist::core::GlobalScalars>().clone();
    let get = |n: &str| scalars.get(&format!("floor.{n}")).unwrap();
    let mut q = sim.world_mut().query::<(&Position, &Mass)>();
    let (mut weight, mut moment) = (DVec3::ZERO, DVec3::ZERO);
    for (x, m) in q.iter(sim.world()) {
        let w = DVec3::new(0.0, 0.0, -9.81) * m.0;
        weight += w;
        moment += DVec3::new(x.0.x, x.0.y, 0.0).cross(w);
    }
    assert!(
        rel(get("fz"), weight.z) < 1e-6,
        "fz {} against {}",
        get("fz"),
        weight.z
    );
    assert!(get("fx").abs() < 1e-9 * weight.z.abs() && get("fy").abs() < 1e-9 * weight.z.abs());
    let scale = weight.length() * 4e-3;
    let torque = DVec3::new(get("tx"), get("ty"), get("tz"));
    assert!(
        (torque - moment).length() < 1e-6 * scale,
        "torque {torque} against {moment}"
    );
    let force = DVec3::new(get("fx"), get("fy"), get("fz"));
    let (f, pressure) = dumped_loads(&tmp.join("floor/floor_40000.vtp"));
    assert_eq!(f.len(), 2, "two triangles");
    let total: DVec3 = f.iter().sum();
    assert!(vrel(total, force) < 1e-12, "dump {total} against {force}");
    let pushed: f64 = pressure.iter().map(|p| p * 0.32).sum();
    assert!(
        rel(pushed, -weight.z) < 1e-6,
        "{pushed} against {}",
        -weight.z
    );
    let pvd = std::fs::read_to_string(tmp.join("floor.pvd")).unwrap();
    assert!(pvd.contains("floor/floor_40000.vtp"), "{pvd}");
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// The per-triangle forces (N) and pressures (Pa) of a mesh dump, read by VTK's reader.
fn dumped_loads(file: &std::path::Path) -> (Vec<DVec3>, Vec<f64>) {
    let vtk = vtkio::Vtk::import(file).unwrap();
    let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("not poly data")
    };
    let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
        panic!("not inline")
    };
    let array = |name: &str| -> Vec<f64> {
        (piece.data.cell.iter())
            .find_map(|a| match a {
                vtkio::model::Attribute::DataArray(d) if d.name == name => {
                    d.data.cast_into::<f64>()
                }
                _ => None,
            })
            .unwrap_or_else(|| panic!("no array `{name}`"))
    };
    let f = array("f").chunks(3).map(DVec3::from_slice).collect();
    (f, array("pressure"))
}

/// An STL file larger than the memory cap allows is refused before it is read: exit 2, the
/// scenario's `file:line:col` and field, the file's size and the limit, and no output folder.
#[test]
fn an_stl_too_large_for_memory_is_refused_before_reading() {
    use std::process::Command;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("grist_mesh_cap_{}", std::process::id()));
    // The silo's STL is 39,769 bytes; a cap of 100 kB leaves 20 kB for a mesh file.
    let o = Command::new(env!("CARGO_BIN_EXE_grist"))
        .env("GRIST_MAX_MEMORY", "1e5")
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(root.join("assets/scenarios/silo.ron"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("silo.ron:20:51"), "{err}");
    assert!(err.contains("`walls[0].file`"), "{err}");
    assert!(
        err.contains("39769 bytes, larger than the 20000 bytes"),
        "{err}"
    );
    assert!(!out.exists(), "output written for a refused scenario");
}
