//! The contact laws: Hertz-Mindlin with tangential history (LIGGGHTS `model hertz tangential
//! history`) and the linear spring-dashpot (LIGGGHTS `model hooke tangential history`).

use glam::DVec3;

use crate::material::PairCoefficients;

/// `2·sqrt(5/6)`, the damping prefactor of the Hertz model.
pub(crate) const TWO_SQRT_5_6: f64 = 1.825_741_858_350_553_8;

/// Which normal/tangential law the contacts use (`HertzMindlin` or
/// `Hooke(characteristic_velocity: v)` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub enum ContactModel {
    /// Hertz normal force `4/3·Y*·sqrt(R*)·δ^{3/2}` with viscous damping from the restitution,
    /// Mindlin tangential spring `k_t = 8·G*·sqrt(R*·δ)` with history and Coulomb limit.
    HertzMindlin,
    /// Linear springs `k_n = k_t` chosen so that an impact at `characteristic_velocity` (m/s)
    /// reaches the same maximum overlap as Hertz (LIGGGHTS `hooke`), with restitution damping.
    Hooke {
        /// Characteristic impact velocity, m/s.
        characteristic_velocity: f64,
    },
}

/// The geometry and kinematics of one contact, as seen from particle `i`.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Overlap `δ = r_i + r_j - |x_i - x_j|` (> 0), m.
    pub overlap: f64,
    /// Unit normal from `j` (or the wall) to `i`.
    pub normal: DVec3,
    /// Effective radius `R* = r_i·r_j/(r_i+r_j)` (wall: `r_i`), m.
    pub r_star: f64,
    /// Effective mass `m* = m_i·m_j/(m_i+m_j)` (wall: `m_i`), kg.
    pub m_star: f64,
    /// Relative velocity of the centres `v_i - v_j` (wall: `v_i -` surface velocity), m/s.
    pub v_rel: DVec3,
    /// `r_i·ω_i + r_j·ω_j` (wall: `r_i·ω_i`): the rotational part of the sliding velocity is
    /// `-(this × n)`, m/s.
    pub spin: DVec3,
    /// Relative angular velocity `ω_i - ω_j` for rolling resistance, rad/s.
    pub omega_rel: DVec3,
}

/// Forces of one contact on particle `i` (the partner receives the opposite force).
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutput {
    /// Total contact force on `i`, N.
    pub force: DVec3,
    /// Tangential force on `i` (for the torques `-r·n × F_t`), N.
    pub tangential: DVec3,
    /// Rolling-resistance torque on `i` (the partner gets the opposite), N·m.
    pub rolling_torque: DVec3,
}

impl ContactModel {
    /// Normal and tangential stiffness (N/m) at overlap `δ`.
    #[inline]
    pub fn stiffness(
        &self,
        c: &PairCoefficients,
        overlap: f64,
        r_star: f64,
        m_star: f64,
    ) -> (f64, f64) {
        match *self {
            ContactModel::HertzMindlin => {
                let s = (r_star * overlap).sqrt();
                (4.0 / 3.0 * c.y_star * s, 8.0 * c.g_star * s)
            }
            ContactModel::Hooke {
                characteristic_velocity: v,
            } => {
                let kn = hooke_stiffness(c, r_star, m_star, v);
                (kn, kn)
            }
        }
    }

    /// Computes the contact force and updates the tangential history `shear` (m), integrating
    /// the sliding velocity over `dt` (s), as LIGGGHTS `tangential history` does: project the
    /// history onto the tangent plane, `F_t = -k_t·ξ - γ_t·v_t` limited to `μ·|F_n|` (at the
    /// limit the history is rescaled and damping is dropped).
    #[inline(always)]
    pub fn force(
        &self,
        c: &PairCoefficients,
        k: &ContactInput,
        shear: &mut DVec3,
        dt: f64,
    ) -> ContactOutput {
        let n = k.normal;
        let (kn, kt, gn, gt) = self.coefficients(c, k);
        let vn = k.v_rel.dot(n);
        let fn_mag = kn * k.overlap - gn * vn;
        let vt = k.v_rel - vn * n - k.spin.cross(n);

        *shear += vt * dt;
        *shear -= shear.dot(n) * n;
        let mut ft = -kt * *shear;
        let ft_limit = c.friction * fn_mag.abs();
        // Compare squares: the square root is only needed when sliding.
        // ANCHOR: coulomb
        let ft_shear_sq = kt * kt * shear.length_squared();
        if ft_shear_sq > ft_limit * ft_limit {
            let ft_shear = ft_shear_sq.sqrt();
            ft *= ft_limit / ft_shear;
            *shear = -ft / kt;
        } else {
            ft -= gt * vt;
        }
        // ANCHOR_END: coulomb

        let mut rolling_torque = DVec3::ZERO;
        if c.rolling_friction > 0.0 {
            let w = k.omega_rel.length();
            if w > 0.0 {
                rolling_torque = -(c.rolling_friction * fn_mag.abs() * k.r_star / w) * k.omega_rel;
            }
        }
        ContactOutput {
            force: fn_mag * n + ft,
            tangential: ft,
            rolling_torque,
        }
    }

    /// Stiffnesses and damping coefficients `(k_n, k_t, γ_n, γ_t)` of one contact.
    #[inline(always)]
    fn coefficients(&self, c: &PairCoefficients, k: &ContactInput) -> (f64, f64, f64, f64) {
        match *self {
            ContactModel::HertzMindlin => {
                // S_n = 2·Y*·s, S_t = 8·G*·s with s = sqrt(R*·δ);
                // γ = -2·sqrt(5/6)·β·sqrt(S·m*) = -2·sqrt(5/6)·β·sqrt(2Y* or 8G*)·sqrt(s·m*).
                let s = (k.r_star * k.overlap).sqrt();
                let root = (s * k.m_star).sqrt();
                let damp = -TWO_SQRT_5_6 * c.beta * root;
                let gn = damp * c.sqrt_2y_star;
                let gt = damp * c.sqrt_8g_star;
                (4.0 / 3.0 * c.y_star * s, 8.0 * c.g_star * s, gn, gt)
            }
            ContactModel::Hooke {
                characteristic_velocity: v,
            } => {
                let kn = hooke_stiffness(c, k.r_star, k.m_star, v);
                let g = -2.0 * c.beta * (k.m_star * kn).sqrt();
                (kn, kn, g, g)
            }
        }
    }

    /// The contact force on `i` given the tangential history `shear` (m) that
    /// [`Self::force`] left after this step's update, without updating anything: the same
    /// force up to rounding (`-k_t·ξ` when the history sits at the Coulomb limit, else
    /// `-k_t·ξ - γ_t·v_t`). For measurements after the force phase (the contact virial).
    pub fn force_from_history(
        &self,
        c: &PairCoefficients,
        k: &ContactInput,
        shear: DVec3,
    ) -> DVec3 {
        let n = k.normal;
        let (kn, kt, gn, gt) = self.coefficients(c, k);
        let vn = k.v_rel.dot(n);
        let fn_mag = kn * k.overlap - gn * vn;
        let vt = k.v_rel - vn * n - k.spin.cross(n);
        let mut ft = -kt * shear;
        let limit = c.friction * fn_mag.abs();
        if kt * kt * shear.length_squared() < limit * limit * (1.0 - 1e-12) {
            ft -= gt * vt;
        }
        fn_mag * n + ft
    }

    /// Elastic energy held in a contact at overlap `δ` with tangential history `shear`, J:
    /// Hertz `8/15·Y*·sqrt(R*)·δ^{5/2}` (Hooke `½·k_n·δ²`) plus `½·k_t·|ξ|²`.
    pub fn elastic_energy(
        &self,
        c: &PairCoefficients,
        overlap: f64,
        r_star: f64,
        m_star: f64,
        shear: DVec3,
    ) -> f64 {
        let (kn, kt) = self.stiffness(c, overlap, r_star, m_star);
        let normal = match self {
            ContactModel::HertzMindlin => 0.4 * kn * overlap * overlap,
            ContactModel::Hooke { .. } => 0.5 * kn * overlap * overlap,
        };
        normal + 0.5 * kt * shear.length_squared()
    }
}

/// LIGGGHTS `hooke` stiffness `16/15·sqrt(R*)·Y*·(15·m*·V²/(16·sqrt(R*)·Y*))^{1/5}`, N/m.
#[inline]
fn hooke_stiffness(c: &PairCoefficients, r_star: f64, m_star: f64, v: f64) -> f64 {
    hooke_stiffness_of(c.y_star, r_star, m_star, v)
}

/// [`hooke_stiffness`] from the effective Young's modulus `y_star` (Pa).
#[inline]
pub(crate) fn hooke_stiffness_of(y_star: f64, r_star: f64, m_star: f64, v: f64) -> f64 {
    let sr = r_star.sqrt();
    16.0 / 15.0 * sr * y_star * (15.0 * m_star * v * v / (16.0 * sr * y_star)).powf(0.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_from_the_updated_history_is_the_force() {
        let m = crate::material::test_glass();
        let c = PairCoefficients::mix(&m, &m);
        for model in [
            ContactModel::HertzMindlin,
            ContactModel::Hooke {
                characteristic_velocity: 0.5,
            },
        ] {
            // Sticking (small tangential velocity) and sliding (large), from a loaded history.
            for (vt, start) in [(1e-4, 1e-7), (0.5, 1e-6)] {
                let k = ContactInput {
                    overlap: 2e-6,
                    normal: DVec3::new(0.0, 0.6, 0.8),
                    r_star: 2.5e-4,
                    m_star: 6.5e-7,
                    v_rel: DVec3::new(vt, -0.01, 0.02),
                    spin: DVec3::new(0.0, 1e-4, 0.0),
                    omega_rel: DVec3::ZERO,
                };
                let mut shear = DVec3::new(start, 0.0, 0.0);
                let out = model.force(&c, &k, &mut shear, 5e-6);
                let again = model.force_from_history(&c, &k, shear);
                let err = (again - out.force).length() / out.force.length();
                assert!(err < 1e-12, "{model:?} vt {vt}: {again} vs {}", out.force);
            }
        }
    }
}
