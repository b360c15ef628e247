//! `summary.json`: what a run did, for scripts.

use std::{collections::BTreeMap, path::Path};

use grist_core::SimError;
use serde::Serialize;

use crate::atomic::{output_error, write_atomic};

/// The summary of a run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub name: String,
    /// Scenario seed.
    pub seed: u64,
    /// `completed`, or `failed: <reason>`.
    pub status: String,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_time: f64,
    /// Wall-clock duration of the run, s.
    pub wall_seconds: f64,
    /// Particles at the end.
    pub particles: usize,
    /// Particle-steps per wall second.
    pub particle_steps_per_second: f64,
    /// Hash of every particle's id, position, velocity and angular velocity (hex): equal
    /// hashes mean bit-identical final states.
    pub state_hash: String,
    /// Final value of every global scalar (`null` when never computed).
    pub global_scalars: BTreeMap<String, Option<f64>>,
    /// Every file written, relative to the output folder.
    pub files: Vec<String>,
    /// Warnings of the build and the run.
    pub warnings: Vec<String>,
    /// Of a decomposed run, each process's load and traffic, in rank order (absent for one
    /// process).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub processes: Vec<ProcessLoad>,
}

/// One process of a decomposed run, at its end.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ProcessLoad {
    /// Particles it owns.
    pub particles: u64,
    /// Ghost copies it holds.
    pub ghosts: u64,
    /// Bytes it sent to the other processes over the run.
    pub bytes_sent: u64,
    /// Messages it sent to the other processes over the run.
    pub messages_sent: u64,
    /// Wall time it spent in each phase of the step (`Force`, ...), in timestep order, s.
    pub phase_seconds: PhaseSeconds,
    /// Wall time it spent in the collectives (sending, receiving and waiting for the other
    /// processes), of any phase or between the steps, s.
    pub communication_seconds: f64,
}

/// Seconds per phase, serialised as a JSON object in timestep order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhaseSeconds(pub Vec<(String, f64)>);

impl Serialize for PhaseSeconds {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (phase, seconds) in &self.0 {
            map.serialize_entry(phase, seconds)?;
        }
        map.end()
    }
}

impl Summary {
    /// Writes the summary as pretty-printed JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<(), SimError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| output_error(path, e))?;
        write_atomic(path, text.as_bytes())
    }
}
