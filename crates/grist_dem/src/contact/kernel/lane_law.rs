//! The contact law of `ContactModel::force` on `N` touching pairs at once: the same
//! operations in the same order on every lane, so each lane has the bits the scalar law gives
//! its pair. The scalar law in `law.rs` is the specification; every line here names the line
//! of it that it mirrors. Branches become selects: both outcomes of the Coulomb test are
//! computed (the sliding one only when some lane slides) and one is kept per lane.

use crate::contact::{ContactModel, lanes::Lanes};
use crate::material::PairCoefficients;

/// A vector of three lane vectors (`x`, `y`, `z`).
pub(crate) type V3<L> = [L; 3];

/// `a + b`, componentwise.
#[inline(always)]
fn add<L: Lanes>(a: V3<L>, b: V3<L>) -> V3<L> {
    [a[0].add(b[0]), a[1].add(b[1]), a[2].add(b[2])]
}

/// `a − b`, componentwise.
#[inline(always)]
fn sub<L: Lanes>(a: V3<L>, b: V3<L>) -> V3<L> {
    [a[0].sub(b[0]), a[1].sub(b[1]), a[2].sub(b[2])]
}

/// `s·a`.
#[inline(always)]
fn scale<L: Lanes>(s: L, a: V3<L>) -> V3<L> {
    [s.mul(a[0]), s.mul(a[1]), s.mul(a[2])]
}

/// `a·b` in glam's order, `(x·x' + y·y') + z·z'`.
#[inline(always)]
pub(crate) fn dot<L: Lanes>(a: V3<L>, b: V3<L>) -> L {
    a[0].mul(b[0]).add(a[1].mul(b[1])).add(a[2].mul(b[2]))
}

/// `a × b` in glam's order.
#[inline(always)]
fn cross<L: Lanes>(a: V3<L>, b: V3<L>) -> V3<L> {
    [
        a[1].mul(b[2]).sub(b[1].mul(a[2])),
        a[2].mul(b[0]).sub(b[2].mul(a[0])),
        a[0].mul(b[1]).sub(b[0].mul(a[1])),
    ]
}

/// Per lane, `a` where `m`, else `b`.
#[inline(always)]
fn select3<L: Lanes>(m: L::Mask, a: V3<L>, b: V3<L>) -> V3<L> {
    [
        L::select(m, a[0], b[0]),
        L::select(m, a[1], b[1]),
        L::select(m, a[2], b[2]),
    ]
}

/// The two particles of each lane's pair, as the kernel's `contact` reads them.
pub(crate) struct PairLanes<L: Lanes> {
    /// Minimum-image separation `x_i − x_j`, m.
    pub d: V3<L>,
    /// Radii, m.
    pub ri: L,
    pub rj: L,
    /// Masses, kg.
    pub mi: L,
    pub mj: L,
    /// Velocities, m/s.
    pub vi: V3<L>,
    pub vj: V3<L>,
    /// Angular velocities, rad/s.
    pub wi: V3<L>,
    pub wj: V3<L>,
}

/// The pair coefficients of each lane's two materials.
#[derive(Clone, Copy)]
pub(crate) struct CoeffLanes<L: Lanes> {
    y_star: L,
    g_star: L,
    beta: L,
    sqrt_2y_star: L,
    sqrt_8g_star: L,
    friction: L,
    rolling_friction: L,
    /// Whether some lane has rolling friction.
    rolling: bool,
}

impl<L: Lanes> CoeffLanes<L> {
    /// The coefficients of lane `l` from `c[l]` (`c.len() == L::N`).
    #[inline(always)]
    pub fn of(c: &[&PairCoefficients]) -> Self {
        let mut v = [[0.0; 8]; 7];
        for (l, c) in c.iter().enumerate() {
            let fields = [
                c.y_star,
                c.g_star,
                c.beta,
                c.sqrt_2y_star,
                c.sqrt_8g_star,
                c.friction,
                c.rolling_friction,
            ];
            for (column, x) in v.iter_mut().zip(fields) {
                column[l] = x;
            }
        }
        Self {
            y_star: L::load(&v[0]),
            g_star: L::load(&v[1]),
            beta: L::load(&v[2]),
            sqrt_2y_star: L::load(&v[3]),
            sqrt_8g_star: L::load(&v[4]),
            friction: L::load(&v[5]),
            rolling_friction: L::load(&v[6]),
            rolling: c.iter().any(|c| c.rolling_friction > 0.0),
        }
    }
}

/// The results of each lane's pair, as the kernel's `PairResult` holds them.
pub(crate) struct OutLanes<L: Lanes> {
    /// Force on `i` (the partner gets `−fi`), N.
    pub fi: V3<L>,
    /// Torques on `i` and on `j`, N·m.
    pub ti: V3<L>,
    pub tj: V3<L>,
    /// Unit normal from `j` to `i`.
    pub normal: V3<L>,
    /// Overlap, m.
    pub overlap: L,
}

/// The contact of every lane's (touching) pair, updating its tangential history `shear` (m):
/// `Shared::contact` followed by `ContactModel::force`, lane by lane.
#[inline(always)]
pub(crate) fn contact<L: Lanes>(
    model: ContactModel,
    p: &PairLanes<L>,
    c: &CoeffLanes<L>,
    shear: &mut V3<L>,
    dt: f64,
) -> OutLanes<L> {
    // Shared::contact: geometry and the effective radius and mass.
    let rsum = p.ri.add(p.rj);
    let dist = dot(p.d, p.d).sqrt();
    let overlap = rsum.sub(dist);
    let n = scale(L::splat(1.0).div(dist), p.d);
    let r_star = p.ri.mul(p.rj).div(rsum);
    let m_star = p.mi.mul(p.mj).div(p.mi.add(p.mj));
    let v_rel = sub(p.vi, p.vj);
    let spin = add(scale(p.ri, p.wi), scale(p.rj, p.wj));
    let omega_rel = sub(p.wi, p.wj);

    // ContactModel::force.
    let (kn, kt, gn, gt) = coefficients(model, c, overlap, r_star, m_star);
    let vn = dot(v_rel, n);
    let fn_mag = kn.mul(overlap).sub(gn.mul(vn));
    let vt = sub(sub(v_rel, scale(vn, n)), cross(spin, n));

    *shear = add(*shear, scale(L::splat(dt), vt));
    *shear = sub(*shear, scale(dot(*shear, n), n));
    let ft = scale(kt.neg(), *shear);
    let ft_limit = c.friction.mul(fn_mag.abs());
    let ft_shear_sq = kt.mul(kt).mul(dot(*shear, *shear));
    // ANCHOR: coulomb
    let slides = ft_shear_sq.gt(ft_limit.mul(ft_limit));
    let sticking = sub(ft, scale(gt, vt));
    let ft = if L::any(slides) {
        let sliding = scale(ft_limit.div(ft_shear_sq.sqrt()), ft);
        let held = [
            sliding[0].neg().div(kt),
            sliding[1].neg().div(kt),
            sliding[2].neg().div(kt),
        ];
        *shear = select3(slides, held, *shear);
        select3(slides, sliding, sticking)
    } else {
        sticking
    };
    // ANCHOR_END: coulomb

    let rolling_torque = if c.rolling {
        let w = dot(omega_rel, omega_rel).sqrt();
        let zero = L::splat(0.0);
        let on = L::and(c.rolling_friction.gt(zero), w.gt(zero));
        let s = (c.rolling_friction.mul(fn_mag.abs()).mul(r_star).div(w)).neg();
        select3(on, scale(s, omega_rel), [zero; 3])
    } else {
        [L::splat(0.0); 3]
    };

    // Back in Shared::contact: the torques.
    let nxt = cross(n, ft);
    OutLanes {
        fi: add(scale(fn_mag, n), ft),
        ti: add(scale(p.ri.neg(), nxt), rolling_torque),
        tj: sub(scale(p.rj.neg(), nxt), rolling_torque),
        normal: n,
        overlap,
    }
}

/// `ContactModel::coefficients` on lanes: `(k_n, k_t, γ_n, γ_t)`.
#[inline(always)]
fn coefficients<L: Lanes>(
    model: ContactModel,
    c: &CoeffLanes<L>,
    overlap: L,
    r_star: L,
    m_star: L,
) -> (L, L, L, L) {
    match model {
        ContactModel::HertzMindlin => {
            let s = r_star.mul(overlap).sqrt();
            let root = s.mul(m_star).sqrt();
            let damp = L::splat(-super::super::law::TWO_SQRT_5_6)
                .mul(c.beta)
                .mul(root);
            let kn = L::splat(4.0 / 3.0).mul(c.y_star).mul(s);
            let kt = L::splat(8.0).mul(c.g_star).mul(s);
            (kn, kt, damp.mul(c.sqrt_2y_star), damp.mul(c.sqrt_8g_star))
        }
        ContactModel::Hooke {
            characteristic_velocity: v,
        } => {
            // The fifth root has no vector instruction: lane by lane, as the scalar law.
            let (mut r, mut m, mut y) = ([0.0; 8], [0.0; 8], [0.0; 8]);
            r_star.store(&mut r);
            m_star.store(&mut m);
            c.y_star.store(&mut y);
            let mut k = [0.0; 8];
            for l in 0..L::N {
                k[l] = super::super::law::hooke_stiffness_of(y[l], r[l], m[l], v);
            }
            let kn = L::load(&k);
            let g = L::splat(-2.0).mul(c.beta).mul(m_star.mul(kn).sqrt());
            (kn, kn, g, g)
        }
    }
}
