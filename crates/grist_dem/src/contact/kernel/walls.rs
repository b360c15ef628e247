//! The wall contacts of one slot, added to its sums after its pairs.

use glam::DVec3;

use super::Shared;
use super::add6;
use crate::contact::law::ContactInput;
use crate::contact::state::Body;
use crate::contact::virial::{Sym6, sym_outer};

impl Shared<'_> {
    /// Adds the wall contacts of slot `i` to `f`, `t` (and their virial to `vir` when
    /// `VIRIAL`); `shear` is its row of wall histories, `loads` its row of mesh loads.
    ///
    /// Inlined into the slot loop: most slots have no wall in reach, and for them this is one
    /// test of their reach bits. The slots that do go out of line to [`Self::walls_in_reach`]
    /// (a call for every slot, with the large frame the wall loop needs, cost ~2 ns per
    /// particle-step on the settled bed, BENCHMARKS.md).
    #[inline(always)]
    pub(super) fn walls<const VIRIAL: bool>(
        &self,
        i: usize,
        f: &mut DVec3,
        t: &mut DVec3,
        vir: &mut Sym6,
        shear: &mut [DVec3],
        loads: &mut [[DVec3; 2]],
    ) {
        let every = u64::MAX
            .checked_shr(64 - self.walls.len().min(64) as u32)
            .unwrap_or(0);
        let may = self.reach.of(i, self.reach_holds) & every;
        if may != 0 {
            // The sums go out of line as copies: handing over `f`, `t` and `vir` themselves
            // kept every slot's sums in memory, where their reload from stores of other
            // widths stalled (~16 % of the pair pass on a bed of 3·10⁴ falling beads).
            let (mut wf, mut wt, mut wv) = (*f, *t, *vir);
            self.walls_in_reach::<VIRIAL>(i, may, &mut wf, &mut wt, &mut wv, shear, loads);
            (*f, *t, *vir) = (wf, wt, wv);
        }
        // Else no wall in reach until the next build (so no mesh, whose bit is always set,
        // and no load to clear): nothing to add, and every history is already zero.
    }

    /// [`Self::walls`] for a slot with the walls `may` (bit `w` for wall `w`) in reach.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn walls_in_reach<const VIRIAL: bool>(
        &self,
        i: usize,
        may: u64,
        f: &mut DVec3,
        t: &mut DVec3,
        vir: &mut Sym6,
        shear: &mut [DVec3],
        loads: &mut [[DVec3; 2]],
    ) {
        let Body { x, v, w, r, m, mat } = self.b[i];
        let mut rest = shear;
        loads.fill([DVec3::ZERO; 2]);
        let mut mesh = 0;
        for (k, wall) in self.walls.iter().enumerate() {
            let (row, tail) = rest.split_at_mut(wall.history_width());
            rest = tail;
            if may >> k & 1 == 0 {
                // Out of reach until the next build: no contact, and its history is zero.
                continue;
            }
            let (load, near) = match wall.shape {
                crate::WallShape::Mesh { .. } => {
                    mesh += 1;
                    let near = (self.near).and_then(|n| n.list(i, mesh - 1, x, self.x_build[i]));
                    (Some((mesh - 1, wall.reference())), near)
                }
                _ => (None, None),
            };
            wall.touches_near(x, r, near, row, |touch, sh| {
                let input = ContactInput {
                    overlap: touch.overlap,
                    normal: touch.normal,
                    r_star: r,
                    m_star: m,
                    v_rel: v - touch.surface_velocity,
                    spin: r * w,
                    omega_rel: w,
                };
                let coeff = self.materials.pair(mat, wall.material.0);
                let out = self.model.force(coeff, &input, sh, self.dt);
                *f += out.force;
                *t += -r * touch.normal.cross(out.tangential) + out.rolling_torque;
                if let Some((k, reference)) = load {
                    let point = x - (r - touch.overlap) * touch.normal;
                    loads[k][0] -= out.force;
                    loads[k][1] += (point - reference).cross(-out.force);
                }
                if VIRIAL {
                    let b = -(r - 0.5 * touch.overlap) * touch.normal;
                    add6(vir, sym_outer(b, out.force));
                }
            });
        }
    }
}
