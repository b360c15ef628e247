//! Temporal averaging of cell fields (SPEC section 3): an exponential moving average with a
//! bias-free start, Favre (mass-weighted) for mass-weighted properties. A windowed property
//! (`Diffusivity`) is weighted by the mass of the particle windows that ended in the cell,
//! averaged alongside the cell mass.

use crate::property::Layout;

/// The running time averages of one grid's fields.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Temporal {
    /// Weight `w` of a new sample once more than `1/w` samples were taken, in (0, 1].
    pub weighting_factor: f64,
    /// Per component of a row: whether it is Favre averaged.
    pub favre: Vec<bool>,
    /// Samples taken.
    pub samples: u64,
    /// Per cell and component: the time average of `q`, or of `m·q` when Favre.
    pub acc: Vec<f64>,
    /// The same for `q²` (or `m·q²`).
    pub acc_sq: Vec<f64>,
    /// Per cell: the time average of the cell mass, kg.
    pub mass: Vec<f64>,
    /// Values per cell (the layout's width).
    pub width: usize,
    /// Per component of a row: whether it is a windowed property, weighted by the window
    /// mass instead of the cell mass (empty when the layout has none).
    #[serde(default)]
    pub windowed: Vec<bool>,
    /// Per cell: the time average of the mass of the windows that ended in it, kg (empty
    /// when the layout has no windowed property).
    #[serde(default)]
    pub window_mass: Vec<f64>,
}

impl Temporal {
    /// The running time averages `t` of `properties` (Favre where `t.favre` says, or where
    /// the property is mass-weighted) on `cells` cells.
    pub fn for_config(
        t: &crate::TemporalConfig,
        properties: &[crate::Property],
        layout: &Layout,
        cells: usize,
    ) -> Self {
        let favre: Vec<bool> = properties
            .iter()
            .map(|p| match &t.favre {
                Some(list) => list.contains(p),
                None => p.mass_weighted(),
            })
            .collect();
        Self::new(cells, layout, &favre, t.weighting_factor)
    }

    /// Averages for `cells` cells of `layout`; `favre[k]` for property `k` of the layout (a
    /// windowed property is always weighted, by its window mass).
    pub fn new(cells: usize, layout: &Layout, favre: &[bool], weighting_factor: f64) -> Self {
        let mut per_component = Vec::with_capacity(layout.width);
        let mut windowed = Vec::new();
        let any_windowed = layout.properties.iter().any(|p| p.windowed());
        for (p, f) in layout.properties.iter().zip(favre) {
            per_component.extend(std::iter::repeat_n(*f || p.windowed(), p.components()));
            if any_windowed {
                windowed.extend(std::iter::repeat_n(p.windowed(), p.components()));
            }
        }
        Self {
            weighting_factor,
            favre: per_component,
            samples: 0,
            acc: vec![0.0; cells * layout.width],
            acc_sq: vec![0.0; cells * layout.width],
            mass: vec![0.0; cells],
            width: layout.width,
            windowed,
            window_mass: if any_windowed {
                vec![0.0; cells]
            } else {
                Vec::new()
            },
        }
    }

    /// Whether component `k` is weighted by the window mass.
    #[inline]
    fn is_windowed(&self, k: usize) -> bool {
        self.windowed.get(k).copied().unwrap_or(false)
    }

    /// The time-averaged weight of component `k` of cell `c`: the window mass for a
    /// windowed component, the cell mass otherwise, kg.
    #[inline]
    pub fn weight(&self, c: usize, k: usize) -> f64 {
        if self.is_windowed(k) {
            self.window_mass[c]
        } else {
            self.mass[c]
        }
    }

    /// The weight of the next sample: `max(w, 1/k)` for the k-th (the running mean until
    /// `1/w` samples, so that the start is not biased toward zero).
    pub fn next_weight(&self) -> f64 {
        self.weighting_factor.max(1.0 / (self.samples + 1) as f64)
    }

    /// Adds one sample: `current` rows, the current cell masses and the masses of the
    /// windows that ended in each cell (ignored, and may be empty, without a windowed
    /// property).
    pub fn add(&mut self, current: &[f64], mass: &[f64], window_mass: &[f64]) {
        let wk = self.next_weight();
        let w = self.width;
        for (c, &cell_mass) in mass.iter().enumerate() {
            self.mass[c] += wk * (cell_mass - self.mass[c]);
            let windows = window_mass.get(c).copied().unwrap_or(0.0);
            if let Some(a) = self.window_mass.get_mut(c) {
                *a += wk * (windows - *a);
            }
            for k in 0..w {
                let i = c * w + k;
                let q = current[i];
                let m = if self.is_windowed(k) {
                    windows
                } else {
                    cell_mass
                };
                let (x, x2) = if self.favre[k] {
                    (m * q, m * q * q)
                } else {
                    (q, q * q)
                };
                self.acc[i] += wk * (x - self.acc[i]);
                self.acc_sq[i] += wk * (x2 - self.acc_sq[i]);
            }
        }
        self.samples += 1;
    }

    /// [`Self::mean`] of every component of cell `c`, into `out` (one row).
    pub fn mean_row(&self, c: usize, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.mean(c, k);
        }
    }

    /// Mean of component `k` of cell `c` (a Favre mean is 0 where no mass was ever seen).
    pub fn mean(&self, c: usize, k: usize) -> f64 {
        let i = c * self.width + k;
        if self.favre[k] {
            let m = self.weight(c, k);
            if m > 0.0 { self.acc[i] / m } else { 0.0 }
        } else {
            self.acc[i]
        }
    }

    /// Mean of squares of component `k` of cell `c`.
    pub fn mean_square(&self, c: usize, k: usize) -> f64 {
        let i = c * self.width + k;
        if self.favre[k] {
            let m = self.weight(c, k);
            if m > 0.0 { self.acc_sq[i] / m } else { 0.0 }
        } else {
            self.acc_sq[i]
        }
    }

    /// Variance `max(0, mean_square − mean²)` of component `k` of cell `c`.
    pub fn variance(&self, c: usize, k: usize) -> f64 {
        let m = self.mean(c, k);
        (self.mean_square(c, k) - m * m).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::property::Property;

    fn one(favre: bool) -> Temporal {
        let layout = Layout::new(&[Property::Vf]).unwrap();
        Temporal::new(1, &layout, &[favre], 0.01)
    }

    #[test]
    fn a_constant_signal_has_no_start_up_bias() {
        let mut t = one(false);
        for _ in 0..5 {
            t.add(&[0.3], &[1.0], &[]);
            assert_eq!(t.mean(0, 0), 0.3);
        }
    }

    #[test]
    fn an_alternating_signal_has_variance_a_squared() {
        let mut t = one(false);
        let a = 0.2;
        for k in 0..2000 {
            let s = if k % 2 == 0 { a } else { -a };
            t.add(&[0.5 + s], &[1.0], &[]);
        }
        let rel = (t.variance(0, 0) - a * a).abs() / (a * a);
        assert!(rel < 0.01, "variance {} vs {}", t.variance(0, 0), a * a);
    }

    #[test]
    fn favre_mean_ignores_the_samples_of_an_empty_cell() {
        let mut t = one(true);
        for k in 0..1000 {
            if k % 2 == 0 {
                t.add(&[1.5], &[2e-6], &[]);
            } else {
                t.add(&[0.0], &[0.0], &[]);
            }
        }
        assert!((t.mean(0, 0) - 1.5).abs() < 1e-12, "{}", t.mean(0, 0));
        assert!(t.variance(0, 0) < 1e-12);
    }
}
