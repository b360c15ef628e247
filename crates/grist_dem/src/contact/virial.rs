//! The contact virial of each particle, `W_i = Σ_k b_ik ⊗ f_ik` (`b_ik` from the centre of `i`
//! to its contact point `k`, `f_ik` the contact force on `i` there, walls included), for the
//! cell stress of SPEC section 2.
//!
//! Computed after the force phase from what the force phase saw: the dense copies of positions
//! and (half-step) velocities, and the tangential histories it left. The Mindlin force is a
//! function of the updated history (`F_t = -k_t·ξ - γ_t·v_t`, or `-k_t·ξ` when sliding, where
//! the history was rescaled to the Coulomb limit), so it is recomputed without touching any
//! state: the contact loop itself is unchanged and pays nothing when no stress is asked for.
//! The contact point sits in the middle of the overlap, so for a pair the two terms add up to
//! `r_ij ⊗ f_ij`.

use glam::DVec3;
use grist_core::Domain;

use super::{
    law::{ContactInput, ContactModel},
    state::ContactState,
};
use crate::{material::Materials, wall::Walls};

/// A symmetric tensor as its six components `xx, yy, zz, xy, xz, yz`.
pub type Sym6 = [f64; 6];

/// The symmetric part of `a ⊗ b`.
#[inline]
pub fn sym_outer(a: DVec3, b: DVec3) -> Sym6 {
    [
        a.x * b.x,
        a.y * b.y,
        a.z * b.z,
        0.5 * (a.x * b.y + a.y * b.x),
        0.5 * (a.x * b.z + a.z * b.x),
        0.5 * (a.y * b.z + a.z * b.y),
    ]
}

fn add(acc: &mut Sym6, t: Sym6) {
    for (a, b) in acc.iter_mut().zip(t) {
        *a += b;
    }
}

/// Per slot of `state` (the contact order): the contact virial `Σ_k b_ik ⊗ f_ik`, N·m, as of
/// the last force phase; written into `out`.
pub fn contact_virials(
    state: &ContactState,
    domain: &Domain,
    materials: &Materials,
    walls: &Walls,
    model: ContactModel,
    out: &mut Vec<Sym6>,
) {
    out.clear();
    out.resize(state.len(), [0.0; 6]);
    let image = domain.image();
    for (i, j, k) in state.pairs() {
        let (bi, bj) = (&state.bodies[i], &state.bodies[j]);
        let d = image.apply(bi.x - bj.x);
        let rsum = bi.r + bj.r;
        let dsq = d.length_squared();
        if dsq >= rsum * rsum {
            continue;
        }
        let dist = dsq.sqrt();
        let normal = d / dist;
        let overlap = rsum - dist;
        let input = ContactInput {
            overlap,
            normal,
            r_star: bi.r * bj.r / rsum,
            m_star: bi.m * bj.m / (bi.m + bj.m),
            v_rel: bi.v - bj.v,
            spin: bi.r * bi.w + bj.r * bj.w,
            omega_rel: bi.w - bj.w,
        };
        let c = materials.pair(bi.mat, bj.mat);
        let f = model.force_from_history(c, &input, state.shear[k]);
        let bi_vec = -(bi.r - 0.5 * overlap) * normal;
        let bj_vec = (bj.r - 0.5 * overlap) * normal;
        add(&mut out[i], sym_outer(bi_vec, f));
        add(&mut out[j], sym_outer(bj_vec, -f));
    }
    super::loads::each_wall_force(state, walls, materials, model, |i, _, b, touch, f| {
        let bvec = -(b.r - 0.5 * touch.overlap) * touch.normal;
        add(&mut out[i], sym_outer(bvec, f));
    });
}
