//! The steady state a forcing system drives particles towards: per cell the volume fraction,
//! the Favre mean velocity and its variance, from a sampling system's time averages, and the
//! time averages themselves, against which the forcing's own averages are compared.

use glam::DVec3;
use grist_euler::{EulerGrid, Layout, Property, Temporal};

use crate::walk::RandomWalk;

/// What `addforce/steadystate` reads of `state_0`, per cell.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TargetField {
    /// The grid.
    pub grid: EulerGrid,
    /// Whether the sampling ever saw the cell filled (time-averaged mass > 0).
    pub filled: Vec<bool>,
    /// Mean volume fraction, -.
    pub vf: Vec<f64>,
    /// Mean (Favre) velocity, m/s.
    pub vel: Vec<DVec3>,
    /// Per-component velocity variance `max(0, vel_msq − vel²)`, m²/s² (zero without
    /// `VelMsq`).
    pub vel_var: Vec<DVec3>,
    /// Per-component correlation time of the velocity fluctuation `τ = D / σ²` from the
    /// sampled `Diffusivity`, s: 0 where `D` or `σ` is zero or `D` was not sampled (empty
    /// when the steady state has no `Diffusivity`).
    #[serde(default)]
    pub tau: Vec<DVec3>,
    /// The time averages the field was taken from (`None` for a field built by hand).
    pub reference: Option<Reference>,
}

/// The time averages of every property of a steady state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reference {
    /// The properties and their row layout.
    pub layout: Layout,
    /// Means and mean squares per cell.
    pub temporal: Temporal,
}

impl TargetField {
    /// The field of a temporal average with properties `layout`; `None` (with the missing
    /// property's name) unless it averages `Vf` and `Vel`, `VelMsq` for a random walk, and
    /// `Diffusivity` for the correlated one.
    pub fn from_temporal(
        grid: &EulerGrid,
        layout: &Layout,
        t: &Temporal,
        walk: RandomWalk,
    ) -> Result<Self, &'static str> {
        let ovf = layout.offset(Property::Vf).ok_or("Vf")?;
        let ovel = layout.offset(Property::Vel).ok_or("Vel")?;
        let omsq = layout.offset(Property::VelMsq);
        if walk.needs_variance() && omsq.is_none() {
            return Err("VelMsq");
        }
        let od = layout.offset(Property::Diffusivity);
        if walk.needs_diffusivity() && od.is_none() {
            return Err("Diffusivity");
        }
        let n = grid.len();
        let v3 = |c: usize, o: usize| DVec3::new(t.mean(c, o), t.mean(c, o + 1), t.mean(c, o + 2));
        let var = |c: usize| match omsq {
            // Favre: the mean of m·v⊙v over the mean mass, minus the mean velocity squared;
            // clamped at zero against round-off.
            Some(o) => (v3(c, o) - v3(c, ovel) * v3(c, ovel)).max(DVec3::ZERO),
            None => DVec3::ZERO,
        };
        let tau = |c: usize, o: usize| {
            let (d, s2) = (v3(c, o), var(c));
            let ok = d.cmpgt(DVec3::ZERO) & s2.cmpgt(DVec3::ZERO);
            DVec3::select(ok, d / s2, DVec3::ZERO)
        };
        Ok(Self {
            grid: *grid,
            filled: (0..n).map(|c| t.mass[c] > 0.0).collect(),
            vf: (0..n).map(|c| t.mean(c, ovf)).collect(),
            vel: (0..n).map(|c| v3(c, ovel)).collect(),
            vel_var: (0..n).map(var).collect(),
            tau: match od {
                Some(o) => (0..n).map(|c| tau(c, o)).collect(),
                None => Vec::new(),
            },
            reference: Some(Reference {
                layout: layout.clone(),
                temporal: t.clone(),
            }),
        })
    }
}
