//! The contact loops over the dense buffers, split into chunks of slots that run in parallel.
//!
//! Pass 1 walks each slot's half list: the force on the first particle is summed in list order,
//! the reaction on the second is stored per pair. Pass 2 adds, per slot, the stored reactions in
//! pair order and the wall contacts. Every sum runs in a fixed order, so the result does not
//! depend on the number of threads or on the chunk boundaries.

use glam::DVec3;
use grist_core::{Domain, Threads};

use super::{
    law::{ContactInput, ContactModel},
    state::ContactState,
};
use crate::{material::Materials, wall::Wall};

/// Chunks per thread, so that uneven chunks still balance.
const CHUNKS_PER_THREAD: usize = 4;

struct PairChunk<'a> {
    start: usize,
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
    shear: &'a mut [DVec3],
    rf: &'a mut [DVec3],
    rt: &'a mut [DVec3],
}

struct SlotChunk<'a> {
    start: usize,
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
    wall_shear: &'a mut [DVec3],
}

/// Everything the loops read.
struct Shared<'a> {
    x: &'a [DVec3],
    v: &'a [DVec3],
    w: &'a [DVec3],
    r: &'a [f64],
    m: &'a [f64],
    mat: &'a [u16],
    first: &'a [u32],
    nbr: &'a [u32],
    rev_first: &'a [u32],
    rev_pair: &'a [u32],
    domain: &'a Domain,
    materials: &'a Materials,
    walls: &'a [Wall],
    model: ContactModel,
    dt: f64,
}

/// Computes every contact force and torque into `state.f` and `state.t`.
pub(crate) fn compute_forces(
    state: &mut ContactState,
    domain: &Domain,
    materials: &Materials,
    walls: &[Wall],
    model: ContactModel,
    dt: f64,
    threads: Threads,
) {
    let n = state.len();
    if n == 0 {
        return;
    }
    let ranges = threads.balanced_ranges(&state.first, CHUNKS_PER_THREAD);
    let shared = Shared {
        x: &state.x,
        v: &state.v,
        w: &state.w,
        r: &state.r,
        m: &state.m,
        mat: &state.mat,
        first: &state.first,
        nbr: &state.nbr,
        rev_first: &state.rev_first,
        rev_pair: &state.rev_pair,
        domain,
        materials,
        walls,
        model,
        dt,
    };

    // Pass 1: pairs.
    let mut chunks = Vec::with_capacity(ranges.len());
    {
        let (mut f, mut t) = (&mut state.f[..], &mut state.t[..]);
        let (mut sh, mut rf, mut rt) = (
            &mut state.shear[..],
            &mut state.reaction_f[..],
            &mut state.reaction_t[..],
        );
        for &(a, b) in &ranges {
            let np = (shared.first[b] - shared.first[a]) as usize;
            let (f0, f1) = f.split_at_mut(b - a);
            let (t0, t1) = t.split_at_mut(b - a);
            let (s0, s1) = sh.split_at_mut(np);
            let (rf0, rf1) = rf.split_at_mut(np);
            let (rt0, rt1) = rt.split_at_mut(np);
            chunks.push(PairChunk {
                start: a,
                f: f0,
                t: t0,
                shear: s0,
                rf: rf0,
                rt: rt0,
            });
            (f, t, sh, rf, rt) = (f1, t1, s1, rf1, rt1);
        }
    }
    threads.run_chunks(chunks, |c| pair_pass(&shared, c));

    // Pass 2: reactions and walls.
    let nw = walls.len();
    let ranges = threads.balanced_ranges(shared.rev_first, CHUNKS_PER_THREAD);
    let mut chunks = Vec::with_capacity(ranges.len());
    {
        let (mut f, mut t, mut ws) = (
            &mut state.f[..],
            &mut state.t[..],
            &mut state.wall_shear[..],
        );
        for &(a, b) in &ranges {
            let (f0, f1) = f.split_at_mut(b - a);
            let (t0, t1) = t.split_at_mut(b - a);
            let (w0, w1) = ws.split_at_mut((b - a) * nw);
            chunks.push(SlotChunk {
                start: a,
                f: f0,
                t: t0,
                wall_shear: w0,
            });
            (f, t, ws) = (f1, t1, w1);
        }
    }
    let (rf, rt) = (&state.reaction_f[..], &state.reaction_t[..]);
    threads.run_chunks(chunks, |c| slot_pass(&shared, rf, rt, c));
}

fn pair_pass(s: &Shared, c: PairChunk) {
    let base = s.first[c.start] as usize;
    for (li, (fi_out, ti_out)) in c.f.iter_mut().zip(c.t.iter_mut()).enumerate() {
        let i = c.start + li;
        let (xi, vi, wi, ri, mi, mati) = (s.x[i], s.v[i], s.w[i], s.r[i], s.m[i], s.mat[i]);
        let mut fi = DVec3::ZERO;
        let mut ti = DVec3::ZERO;
        for k in s.first[i] as usize..s.first[i + 1] as usize {
            let j = s.nbr[k] as usize;
            let lk = k - base;
            let d = s.domain.minimum_image(xi - s.x[j]);
            let rsum = ri + s.r[j];
            let dsq = d.length_squared();
            if dsq >= rsum * rsum {
                c.shear[lk] = DVec3::ZERO;
                c.rf[lk] = DVec3::ZERO;
                c.rt[lk] = DVec3::ZERO;
                continue;
            }
            let dist = dsq.sqrt();
            let normal = d / dist;
            let (rj, mj) = (s.r[j], s.m[j]);
            let input = ContactInput {
                overlap: rsum - dist,
                normal,
                r_star: ri * rj / rsum,
                m_star: mi * mj / (mi + mj),
                v_rel: vi - s.v[j],
                spin: ri * wi + rj * s.w[j],
                omega_rel: wi - s.w[j],
            };
            let coeff = s.materials.pair(mati, s.mat[j]);
            let out = s.model.force(coeff, &input, &mut c.shear[lk], s.dt);
            let nxt = normal.cross(out.tangential);
            fi += out.force;
            ti += -ri * nxt + out.rolling_torque;
            c.rf[lk] = -out.force;
            c.rt[lk] = -rj * nxt - out.rolling_torque;
        }
        *fi_out = fi;
        *ti_out = ti;
    }
}

fn slot_pass(s: &Shared, rf: &[DVec3], rt: &[DVec3], c: SlotChunk) {
    let nw = s.walls.len();
    for (lj, (fj, tj)) in c.f.iter_mut().zip(c.t.iter_mut()).enumerate() {
        let j = c.start + lj;
        let mut f = *fj;
        let mut t = *tj;
        for &k in &s.rev_pair[s.rev_first[j] as usize..s.rev_first[j + 1] as usize] {
            f += rf[k as usize];
            t += rt[k as usize];
        }
        if nw > 0 {
            let (x, v, w, r, m) = (s.x[j], s.v[j], s.w[j], s.r[j], s.m[j]);
            for (iw, wall) in s.walls.iter().enumerate() {
                let shear = &mut c.wall_shear[lj * nw + iw];
                let Some(touch) = wall.touch(x, r) else {
                    *shear = DVec3::ZERO;
                    continue;
                };
                let input = ContactInput {
                    overlap: touch.overlap,
                    normal: touch.normal,
                    r_star: r,
                    m_star: m,
                    v_rel: v - touch.surface_velocity,
                    spin: r * w,
                    omega_rel: w,
                };
                let coeff = s.materials.pair(s.mat[j], wall.material.0);
                let out = s.model.force(coeff, &input, shear, s.dt);
                f += out.force;
                t += -r * touch.normal.cross(out.tangential) + out.rolling_torque;
            }
        }
        *fj = f;
        *tj = t;
    }
}
