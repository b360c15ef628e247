//! The sums of one slot: its force, torque and virial, kept in registers while its pairs
//! and walls are added, in the order that makes every path and thread count give the same
//! bits.

use glam::DVec3;

use super::{PairResult, Shared, SlotChunk, add6};
use crate::contact::virial::Sym6;

impl SlotChunk<'_> {
    /// The running sums of slot `li` (from the reactions folded in so far).
    #[inline(always)]
    pub(super) fn slot_sum<const VIRIAL: bool>(&self, shared: &Shared, li: usize) -> SlotSum {
        SlotSum {
            f: self.f[li],
            t: self.t[li],
            w: if VIRIAL { self.w[li] } else { [0.0; 6] },
            r: if VIRIAL {
                shared.b[self.start + li].r
            } else {
                0.0
            },
        }
    }

    /// Adds pair result `o` of the slot summed in `sum` and slot `j` of this chunk: its
    /// reaction to `j` now, its force to the sum.
    #[inline(always)]
    pub(super) fn add_pair<const VIRIAL: bool>(
        &mut self,
        sum: &mut SlotSum,
        shared: &Shared,
        j: usize,
        o: &PairResult,
    ) {
        let lj = j - self.start;
        self.f[lj] += o.fj;
        self.t[lj] += o.tj;
        let mut w_i = [0.0; 6];
        if VIRIAL {
            let w_j;
            (w_i, w_j) = o.virials(sum.r, shared.b[j].r);
            add6(&mut self.w[lj], w_j);
        }
        sum.add::<VIRIAL>(o, w_i);
    }

    /// Adds the slot's walls to `sum` and stores it.
    #[inline(always)]
    pub(super) fn finish_slot<const VIRIAL: bool>(
        &mut self,
        shared: &Shared,
        li: usize,
        mut sum: SlotSum,
    ) {
        let (nw, nm) = (shared.wall_columns, shared.meshes);
        if nw > 0 {
            shared.walls::<VIRIAL>(
                self.start + li,
                &mut sum.f,
                &mut sum.t,
                &mut sum.w,
                &mut self.wall_shear[li * nw..(li + 1) * nw],
                &mut self.mesh_loads[li * nm..(li + 1) * nm],
            );
        }
        self.f[li] = sum.f;
        self.t[li] = sum.t;
        if VIRIAL {
            self.w[li] = sum.w;
        }
    }
}

/// The force, torque and virial of one slot, summed in a register.
pub(super) struct SlotSum {
    f: DVec3,
    t: DVec3,
    w: Sym6,
    /// The slot's radius (for the virial), m.
    pub(super) r: f64,
}

impl SlotSum {
    /// Adds pair result `o` of this slot, whose virial for this slot is `w`.
    #[inline(always)]
    pub(super) fn add<const VIRIAL: bool>(&mut self, o: &PairResult, w: Sym6) {
        self.f += o.fi;
        self.t += o.ti;
        if VIRIAL {
            add6(&mut self.w, w);
        }
    }
}
