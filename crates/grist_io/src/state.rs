//! Steady-state files: the time averages of one averaging system (grid, properties, mean and
//! mean square of every property, sample count, convergence status), in a versioned,
//! checksummed binary layout, written atomically; `addforce/steadystate` reads them as
//! `state_0: File(path)`.
//!
//! Layout (little endian): magic `GRISTSS\0`, version `u32`, payload length `u64`, payload,
//! FNV-1a 64 checksum of the payload. Payload: grid `lo` (3 f64), `h` (3 f64), `n` (3 u32);
//! property count `u32`, then per property its code (`u8`) and Favre flag (`u8`);
//! `weighting_factor` f64, samples `u64`, converged `u8`; then per cell the time-averaged
//! mass, and per cell and component the averages of `q` and `q²` (of `m·q`, `m·q²` when
//! Favre), f64. Version 2 adds the `Diffusivity` property (code 10) and, when a layout has
//! it, per cell the time-averaged mass of the particle windows it is weighted by, f64, at the
//! end; version-1 files (which cannot hold it) still load.

use std::path::Path;

use bevy_ecs::{
    component::Component,
    entity::Entity,
    system::{Query, SystemState},
    world::World,
};
use glam::{DVec3, UVec3};
use grist_core::SimError;
use grist_euler::{
    EulerField, EulerGrid, Layout, Property, Temporal,
    cells::{CellValues, spawn_cells, write_values},
};

use crate::{
    atomic::{output_error, write_atomic},
    problem::{FileProblem, ReadError},
};

/// The file magic.
pub const MAGIC: &[u8; 8] = b"GRISTSS\0";
/// The layout version this build writes.
pub const VERSION: u32 = 2;

/// The oldest layout version this build reads.
pub const OLDEST_VERSION: u32 = 1;

/// A steady state as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct SteadyStateFile {
    /// The grid.
    pub grid: EulerGrid,
    /// The properties, in row order.
    pub layout: Layout,
    /// The time averages.
    pub temporal: Temporal,
    /// Whether the sampling system had converged.
    pub converged: bool,
}

/// The owner entity of cells spawned from a state file ([`SteadyStateFile::spawn_cells`]).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct StoredState {
    /// The grid.
    pub grid: EulerGrid,
    /// The properties, in row order.
    pub layout: Layout,
    /// Samples in the time averages.
    pub samples: u64,
    /// Whether the sampling system had converged.
    pub converged: bool,
}

/// Why a state file cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The file cannot be opened or read.
    #[error("cannot read state file: {0}")]
    Io(#[from] ReadError),
    /// The file is not a Grist state file, is of another version, truncated or corrupt.
    #[error("state file `{path}` is {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        problem: FileProblem,
    },
}

impl SteadyStateFile {
    /// The state of `field` (a temporal or steady-state system).
    pub fn of(field: &EulerField) -> Option<Self> {
        Some(Self {
            grid: field.grid,
            layout: field.layout.clone(),
            temporal: field.temporal.clone()?,
            converged: field
                .steady
                .as_ref()
                .is_some_and(|s| s.convergence.converged),
        })
    }

    /// The bytes of the file.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::new();
        let f64s = |p: &mut Vec<u8>, v: &[f64]| v.iter().for_each(|x| p.extend(x.to_le_bytes()));
        f64s(&mut p, &self.grid.lo.to_array());
        f64s(&mut p, &self.grid.h.to_array());
        for n in self.grid.n.to_array() {
            p.extend(n.to_le_bytes());
        }
        p.extend((self.layout.properties.len() as u32).to_le_bytes());
        for (prop, &o) in self.layout.properties.iter().zip(&self.layout.offsets) {
            p.push(prop.code());
            p.push(self.temporal.favre[o] as u8);
        }
        p.extend(self.temporal.weighting_factor.to_le_bytes());
        p.extend(self.temporal.samples.to_le_bytes());
        p.push(self.converged as u8);
        f64s(&mut p, &self.temporal.mass);
        f64s(&mut p, &self.temporal.acc);
        f64s(&mut p, &self.temporal.acc_sq);
        f64s(&mut p, &self.temporal.window_mass);
        seal_envelope(MAGIC, VERSION, &p)
    }

    /// Spawns the stored state as entities of `world`, as an averaging system's cells are: an
    /// owner entity holding [`StoredState`], and one entity per cell with its index, centre,
    /// the time mean of every property (`CellVf`, `CellVel`, ...) and `CellVariances`. A tool
    /// then queries the cells like any other entities. Returns the owner.
    pub fn spawn_cells(&self, world: &mut World) -> Entity {
        let owner = world
            .spawn(StoredState {
                grid: self.grid,
                layout: self.layout.clone(),
                samples: self.temporal.samples,
                converged: self.converged,
            })
            .id();
        spawn_cells(world, owner, &self.grid, &self.layout.properties, true);
        let mut state = SystemState::<Query<CellValues>>::new(world);
        let Ok(mut cells) = state.get_mut(world) else {
            return owner;
        };
        let t = &self.temporal;
        write_values(
            owner,
            &self.grid,
            &self.layout,
            |c, row| t.mean_row(c, row),
            Some(|c, k| t.variance(c, k)),
            &mut cells,
        );
        owner
    }

    /// Writes the file atomically.
    pub fn write(&self, path: &Path) -> Result<(), SimError> {
        write_atomic(path, &self.to_bytes())
    }

    /// Reads and checks a state file.
    pub fn read(path: &Path) -> Result<Self, StateError> {
        // A state file is read into arrays of about its own size.
        let limit = crate::read::limit_for(2, u64::MAX);
        let bytes = crate::read::read_bounded(path, limit)?;
        Self::from_bytes(&bytes).map_err(|problem| StateError::Invalid {
            path: path.display().to_string(),
            problem,
        })
    }

    /// Parses the bytes of a state file; the error says what is wrong. Never allocates more
    /// than the input's size.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FileProblem> {
        let (payload, version) =
            open_envelope_versions(bytes, MAGIC, OLDEST_VERSION..=VERSION, "state")?;
        let len = payload.len() as u64;
        let mut r = Reader { b: payload, at: 0 };
        let lo = DVec3::new(r.f64()?, r.f64()?, r.f64()?);
        let h = DVec3::new(r.f64()?, r.f64()?, r.f64()?);
        let n = UVec3::new(r.u32()?, r.u32()?, r.u32()?);
        let grid = EulerGrid { lo, h, n };
        let cells = (n.x as u64)
            .checked_mul(n.y as u64)
            .and_then(|c| c.checked_mul(n.z as u64))
            .filter(|c| *c >= 1 && *c <= len / 8)
            .ok_or(FileProblem::corrupt("impossible grid dimensions"))?
            as usize;
        if !(lo.is_finite() && h.is_finite() && h.min_element() > 0.0) {
            return Err(FileProblem::corrupt("invalid grid origin or spacing"));
        }
        let nprops = r.u32()? as usize;
        if nprops == 0 || nprops > Property::ALL.len() {
            return Err(FileProblem::corrupt(format!("{nprops} properties")));
        }
        let mut props = Vec::new();
        let mut favre_flags = Vec::new();
        for _ in 0..nprops {
            let code = r.u8()?;
            let p = Property::from_code(code)
                .filter(|p| version >= 2 || !p.windowed())
                .ok_or_else(|| FileProblem::corrupt(format!("property code {code}")))?;
            props.push(p);
            favre_flags.push(r.u8()? != 0);
        }
        let layout = Layout::new(&props).map_err(|m| FileProblem::corrupt(m.to_string()))?;
        let weighting_factor = r.f64()?;
        let samples = r.u64()?;
        let converged = r.u8()? != 0;
        let mut temporal = Temporal::new(0, &layout, &favre_flags, weighting_factor);
        let w = layout.width;
        let windows = if layout.properties.iter().any(|p| p.windowed()) {
            cells
        } else {
            0
        };
        let needed = (cells + 2 * cells * w + windows) * 8;
        if r.b.len() - r.at != needed {
            return Err(FileProblem::corrupt("array lengths do not match the grid"));
        }
        temporal.mass = r.f64s(cells)?;
        temporal.acc = r.f64s(cells * w)?;
        temporal.acc_sq = r.f64s(cells * w)?;
        temporal.window_mass = r.f64s(windows)?;
        temporal.samples = samples;
        Ok(Self {
            grid,
            layout,
            temporal,
            converged,
        })
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], FileProblem> {
        let s = self
            .b
            .get(self.at..self.at + n)
            .ok_or(FileProblem::Truncated)?;
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, FileProblem> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, FileProblem> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or_default(),
        ))
    }
    fn u64(&mut self) -> Result<u64, FileProblem> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn f64(&mut self) -> Result<f64, FileProblem> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn f64s(&mut self, n: usize) -> Result<Vec<f64>, FileProblem> {
        let raw = self.take(n * 8)?;
        Ok(raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()))
            .collect())
    }
}

/// FNV-1a, 64 bits.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Writes the state of the system `field` to `path`; the error names the path.
pub fn save_state(field: &EulerField, path: &Path) -> Result<(), SimError> {
    let state = SteadyStateFile::of(field).ok_or_else(|| {
        output_error(
            path,
            format!("`{}` has no time averages to save", field.config.id),
        )
    })?;
    state.write(path)
}

/// The envelope of Grist's binary files: `magic`, the layout `version` (u32), the payload
/// length (u64), the payload and its FNV-1a checksum (u64), little-endian.
pub fn seal_envelope(magic: &[u8; 8], version: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 28);
    out.extend(magic);
    out.extend(version.to_le_bytes());
    out.extend((payload.len() as u64).to_le_bytes());
    out.extend(payload);
    out.extend(fnv1a(payload).to_le_bytes());
    out
}

/// The payload of an envelope written by [`seal_envelope`], or what is wrong with it: another
/// magic (not a Grist `what` file), another version, a length that does not match the file
/// (truncated or padded), a checksum that does not match (corrupt).
pub fn open_envelope<'a>(
    bytes: &'a [u8],
    magic: &[u8; 8],
    version: u32,
    what: &'static str,
) -> Result<&'a [u8], FileProblem> {
    open_envelope_versions(bytes, magic, version..=version, what).map(|(p, _)| p)
}

/// [`open_envelope`] for a reader of the layout versions `versions`: the payload and the
/// file's version.
pub fn open_envelope_versions<'a>(
    bytes: &'a [u8],
    magic: &[u8; 8],
    versions: std::ops::RangeInclusive<u32>,
    what: &'static str,
) -> Result<(&'a [u8], u32), FileProblem> {
    if bytes.len() < 20 || &bytes[..8] != magic {
        return Err(FileProblem::NotGrist { what });
    }
    let found = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or_default());
    if !versions.contains(&found) {
        return Err(FileProblem::Version {
            found,
            oldest: *versions.start(),
            newest: *versions.end(),
        });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap_or_default());
    let rest = bytes.len() as u64 - 20;
    if len.checked_add(8) != Some(rest) {
        return Err(FileProblem::Length {
            announced: len,
            found: rest.saturating_sub(8),
        });
    }
    let payload = &bytes[20..20 + len as usize];
    let sum = u64::from_le_bytes(bytes[20 + len as usize..].try_into().unwrap_or_default());
    if fnv1a(payload) != sum {
        return Err(FileProblem::Checksum);
    }
    Ok((payload, found))
}
