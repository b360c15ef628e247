//! The sums of one slot: its force, torque and virial, kept in registers while its pairs
//! and walls are added, in the order that makes every path and thread count give the same
//! bits.

use glam::DVec3;

use super::{PairResult, Shared, SlotChunk, add6};
use crate::contact::virial::Sym6;

impl SlotChunk<'_> {
    /// The running sums of slot `li`: the reactions added to it so far, or, when nothing has
    /// been added yet, its start ([`Self::reactions`]) straight into registers.
    #[inline(always)]
    pub(super) fn slot_sum<const VIRIAL: bool>(&mut self, shared: &Shared, li: usize) -> SlotSum {
        let r = if VIRIAL {
            shared.b[self.start + li].r
        } else {
            0.0
        };
        if li >= self.ready {
            // Slots are summed in order, and a slot past `ready` has had nothing added: the
            // slots between were started when a reaction reached further.
            self.ready = li + 1;
            let (f, t, w) = self.reactions::<VIRIAL>(shared, li);
            return SlotSum { f, t, w, r };
        }
        SlotSum {
            f: self.f[li],
            t: self.t[li],
            w: if VIRIAL { self.w[li] } else { [0.0; 6] },
            r,
        }
    }

    /// The start of slot `li`'s force, torque and virial: the reactions of the crossing pairs
    /// of earlier chunks on it, lowest first slot first (as serially they would come first).
    #[inline(always)]
    fn reactions<const VIRIAL: bool>(&self, shared: &Shared, li: usize) -> (DVec3, DVec3, Sym6) {
        let (j, x) = (self.start + li, &self.crossed);
        let (mut f, mut t, mut w) = (DVec3::ZERO, DVec3::ZERO, [0.0; 6]);
        for &p in &x.rev[x.rev_first[j] as usize..x.rev_first[j + 1] as usize] {
            let o = &x.out[p as usize];
            f += o.fj;
            t += o.tj;
            if VIRIAL {
                let i = x.i[p as usize] as usize;
                add6(&mut w, o.virials(shared.b[i].r, shared.b[j].r).1);
            }
        }
        (f, t, w)
    }

    /// Starts the sums of every slot up to `lj` not started yet, before a reaction is added
    /// to `lj` (out of line: the sums of the slots between are stored, not held).
    #[inline(never)]
    fn start_up_to<const VIRIAL: bool>(&mut self, shared: &Shared, lj: usize) {
        while self.ready <= lj {
            let li = self.ready;
            let (f, t, w) = self.reactions::<VIRIAL>(shared, li);
            self.f[li] = f;
            self.t[li] = t;
            if VIRIAL {
                self.w[li] = w;
            }
            self.ready += 1;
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
        if lj >= self.ready {
            self.start_up_to::<VIRIAL>(shared, lj);
        }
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

    /// Adds the slot's walls to `sum` and stores it, unless it is +0 in every bit
    /// (`ContactState::pushed`).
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
        // A slot that touched nothing has +0 sums (they start at +0 and nothing was added):
        // they are not stored, so that its force's lines are neither read for ownership nor
        // written back, and the scatter skips it. Adding +0 changes no sum that starts at +0.
        let (f, t) = (sum.f, sum.t);
        let bits = f.x.to_bits() | f.y.to_bits() | f.z.to_bits();
        let pushed = (bits | t.x.to_bits() | t.y.to_bits() | t.z.to_bits()) != 0;
        self.pushed[li] = pushed;
        if pushed {
            self.f[li] = f;
            self.t[li] = t;
        }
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
