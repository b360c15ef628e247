//! Global scalars: named values systems publish each step (`<system id>.<name>`), written to
//! `thermo.csv` and `summary.json`.

use bevy_ecs::resource::Resource;

/// The global scalars, in registration order.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct GlobalScalars {
    names: Vec<String>,
    values: Vec<f64>,
}

impl GlobalScalars {
    /// Registers `name` (initial value NaN, "not yet computed") and returns its index; a name
    /// registered twice keeps its first index.
    pub fn register(&mut self, name: impl Into<String>) -> usize {
        let name = name.into();
        if let Some(k) = self.names.iter().position(|n| *n == name) {
            return k;
        }
        self.names.push(name);
        self.values.push(f64::NAN);
        self.names.len() - 1
    }

    /// Sets scalar `index`.
    pub fn set(&mut self, index: usize, value: f64) {
        self.values[index] = value;
    }

    /// The value of `name`, if registered.
    pub fn get(&self, name: &str) -> Option<f64> {
        let k = self.names.iter().position(|n| n == name)?;
        Some(self.values[k])
    }

    /// `(name, value)` pairs in registration order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.names
            .iter()
            .map(String::as_str)
            .zip(self.values.iter().copied())
    }

    /// Number of scalars.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether none is registered.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}
