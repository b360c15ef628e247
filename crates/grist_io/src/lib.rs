//! Grist output: particle dumps as VTK XML (`.vtu`), mesh walls with their loads (`.vtp`) indexed by ParaView collections (`.pvd`),
//! the `thermo.csv` time series and the `summary.json` of a run. Files are written to a
//! temporary name and renamed (`thermo.csv` grows by whole rows, one `write` each), so a killed
//! run never leaves a half-written file.

pub mod atomic;
pub mod dump;
pub mod particles_csv;
pub mod problem;
pub mod pvd;
pub mod pvtu;
pub mod read;
pub mod residence;
pub mod saved;
pub mod state;
pub mod stl;
pub mod summary;
pub mod thermo;
pub mod vti;
pub mod vtp;
pub mod vtu;

pub use atomic::write_atomic;
pub use dump::{DumpParticlesPlugin, InitialOutput, OutputFiles};
pub use pvd::{Collection, Collections};
pub use residence::{ResidenceConfig, ResidencePlugin, ResidenceRecorder};
pub use summary::Summary;
pub use thermo::{ThermoPlugin, ThermoTable};
pub use vti::DumpEulerPlugin;
pub use vtp::{DumpMeshPlugin, MeshSnapshot};
pub use vtu::ParticleSnapshot;
