//! Measures how close the contact kernel is to the simplest loop that computes the same forces.
//!
//! On the benchmark's settled bed, one thread, it times two things on the same positions,
//! each without and with the contact virial tally: Grist's `compute_contacts` system, and a
//! floor: Grist's own contact law ([`ContactModel::force`]) called from the plainest possible
//! loop over the same half list — structure-of-arrays copies in slot order, no walls, no
//! chunking, no scatter to the entities. The difference is what the kernel's structure costs;
//! the floor is what any loop over these pairs pays for the law.
//!
//! `cargo run --release --example kernel_floor -- [SETTLE_STEPS] [REPEATS]` (defaults 15000,
//! 600). With `GRIST_BENCH_CACHE=<prefix>` the settled bed is cached (see `profile_step`).
//! Each figure is the fastest of six blocks of `REPEATS / 6` force evaluations.

use std::time::Instant;

use grist::core::MinimumImage;
use grist::dem::{
    MaterialId, Materials,
    contact::{
        self, ContactConfig, ContactInput, ContactState, VirialRequests,
        virial::{Sym6, sym_outer},
    },
};
use grist::prelude::*;

#[path = "common/args.rs"]
mod args;
#[path = "common/bench_bed.rs"]
mod bench_bed;
use args::positional as arg;

/// The particles in slot order, one array per field.
struct Columns {
    x: Vec<DVec3>,
    v: Vec<DVec3>,
    w: Vec<DVec3>,
    r: Vec<f64>,
    m: Vec<f64>,
    mat: Vec<u16>,
}

/// A half neighbour list in CSR form: `nbr[first[i]..first[i + 1]]` are the partners `j > i`.
struct HalfList {
    first: Vec<u32>,
    nbr: Vec<u32>,
}

/// Grist's own half list, copied: the floor loop visits the same pairs in the same order.
fn half_list(state: &ContactState) -> HalfList {
    let (mut first, mut nbr) = (vec![0u32], Vec::with_capacity(state.listed_pairs()));
    for (i, j, _) in state.pairs() {
        while first.len() <= i {
            first.push(nbr.len() as u32);
        }
        nbr.push(j as u32);
    }
    while first.len() <= state.len() {
        first.push(nbr.len() as u32);
    }
    HalfList { first, nbr }
}

/// One evaluation of every pair force of `list` with Grist's law, and with `VIRIAL` each
/// particle's contact virial into `vir` (contact point in the middle of the overlap, as the
/// kernel's); returns the touching pairs.
#[allow(clippy::too_many_arguments)]
fn floor_forces<const VIRIAL: bool>(
    c: &Columns,
    list: &HalfList,
    image: MinimumImage,
    materials: &Materials,
    model: ContactModel,
    dt: f64,
    shear: &mut [DVec3],
    f: &mut [DVec3],
    t: &mut [DVec3],
    vir: &mut [Sym6],
) -> usize {
    f.fill(DVec3::ZERO);
    t.fill(DVec3::ZERO);
    if VIRIAL {
        vir.fill([0.0; 6]);
    }
    let mut touching = 0;
    for i in 0..c.x.len() {
        let (mut fi, mut ti, mut wi) = (DVec3::ZERO, DVec3::ZERO, [0.0; 6]);
        let pairs = list.first[i] as usize..list.first[i + 1] as usize;
        for (&j, sh) in list.nbr[pairs.clone()].iter().zip(&mut shear[pairs]) {
            let j = j as usize;
            let d = image.apply(c.x[i] - c.x[j]);
            let rsum = c.r[i] + c.r[j];
            let dsq = d.length_squared();
            if dsq >= rsum * rsum {
                *sh = DVec3::ZERO;
                continue;
            }
            touching += 1;
            let dist = dsq.sqrt();
            let normal = d * (1.0 / dist);
            let overlap = rsum - dist;
            let input = ContactInput {
                overlap,
                normal,
                r_star: c.r[i] * c.r[j] / rsum,
                m_star: c.m[i] * c.m[j] / (c.m[i] + c.m[j]),
                v_rel: c.v[i] - c.v[j],
                spin: c.r[i] * c.w[i] + c.r[j] * c.w[j],
                omega_rel: c.w[i] - c.w[j],
            };
            let out = model.force(materials.pair(c.mat[i], c.mat[j]), &input, sh, dt);
            let nxt = normal.cross(out.tangential);
            fi += out.force;
            ti += -c.r[i] * nxt + out.rolling_torque;
            f[j] -= out.force;
            t[j] += -c.r[j] * nxt - out.rolling_torque;
            if VIRIAL {
                let s = sym_outer(-normal, out.force);
                let (a, b) = (c.r[i] - 0.5 * overlap, c.r[j] - 0.5 * overlap);
                for (q, x) in s.into_iter().enumerate() {
                    wi[q] += a * x;
                    vir[j][q] += b * x;
                }
            }
        }
        f[i] += fi;
        t[i] += ti;
        if VIRIAL {
            for (q, x) in wi.into_iter().enumerate() {
                vir[i][q] += x;
            }
        }
    }
    touching
}

fn main() -> anyhow::Result<()> {
    let (settle, repeats) = (arg(1, 15_000), arg(2, 600).max(6));
    let mut sim = bench_bed::settled(1, settle)?;
    let world = sim.world_mut();
    world.insert_resource(Threads(1));
    let neighbours = world.register_system(contact::update_neighbors);
    let kernel = world.register_system(contact::compute_contacts);
    world.run_system(neighbours)?;

    let entities = world.resource::<ContactState>().entities().to_vec();
    let get = |e: bevy_ecs::entity::Entity| {
        let p = world.entity(e);
        (
            p.get::<Position>().map(|c| c.0),
            p.get::<Velocity>().map(|c| c.0),
            p.get::<Omega>().map(|c| c.0),
            p.get::<Radius>().map(|c| c.0),
            p.get::<Mass>().map(|c| c.0),
            p.get::<MaterialId>().map(|c| c.0),
        )
    };
    let mut c = Columns {
        x: Vec::new(),
        v: Vec::new(),
        w: Vec::new(),
        r: Vec::new(),
        m: Vec::new(),
        mat: Vec::new(),
    };
    for &e in &entities {
        let (Some(x), Some(v), Some(w), Some(r), Some(m), Some(mat)) = get(e) else {
            anyhow::bail!("particle {e:?} lacks a component the contact loop reads");
        };
        c.x.push(x);
        c.v.push(v);
        c.w.push(w);
        c.r.push(r);
        c.m.push(m);
        c.mat.push(mat);
    }
    let domain = *world.resource::<Domain>();
    let config = world.resource::<ContactConfig>().clone();
    let materials = world.resource::<Materials>().clone();
    let dt = world.resource::<SimClock>().dt;
    let list = half_list(world.resource::<ContactState>());
    let n = c.x.len();

    let per_block = repeats / 6;
    let mut shear = vec![DVec3::ZERO; list.nbr.len()];
    let (mut f, mut t) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let mut vir = vec![[0.0; 6]; n];
    let mut touching = 0;
    // Fastest block of: kernel, kernel with virial, floor, floor with virial.
    let mut best = [f64::INFINITY; 4];
    for _ in 0..6 {
        for (v, requests) in [(0, vec![]), (1, vec![1])] {
            world.insert_resource(VirialRequests(requests));
            let start = Instant::now();
            for _ in 0..per_block {
                world.run_system(kernel)?;
            }
            best[v] = best[v].min(start.elapsed().as_secs_f64());
        }
        for v in [2, 3] {
            let floor = if v == 2 {
                floor_forces::<false>
            } else {
                floor_forces::<true>
            };
            let start = Instant::now();
            for _ in 0..per_block {
                touching = floor(
                    &c,
                    &list,
                    domain.image(),
                    &materials,
                    config.model,
                    dt,
                    &mut shear,
                    &mut f,
                    &mut t,
                    &mut vir,
                );
            }
            best[v] = best[v].min(start.elapsed().as_secs_f64());
        }
    }
    let ns = |s: f64| s * 1e9 / (per_block * n as u64) as f64;
    println!(
        "{n} particles; {:.2} listed and {:.2} touching pairs per particle",
        list.nbr.len() as f64 / n as f64,
        touching as f64 / n as f64
    );
    for (name, k) in [("compute_contacts", 0), ("floor loop", 2)] {
        println!(
            "{name:>18}: {:6.1} ns/particle-step, {:6.1} with the virial (+{:.1})",
            ns(best[k]),
            ns(best[k + 1]),
            ns(best[k + 1] - best[k])
        );
    }
    Ok(())
}
