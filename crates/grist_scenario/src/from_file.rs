//! `FromFile`: particles from a CSV file with header `x,y,z,vx,vy,vz,radius` and optional
//! columns `id,omega_x,omega_y,omega_z,group` (in any order), so that a bed exported from
//! another DEM code (or a `WriteParticles` stage) can be loaded. Units: m, m/s, rad/s. An
//! empty `group` field means the entry's `group`.

use std::path::Path;

use glam::DVec3;
use grist_core::Group;
use grist_dem::{MaterialId, ParticleSpec};

use crate::compile::Context;

const REQUIRED: [&str; 7] = ["x", "y", "z", "vx", "vy", "vz", "radius"];
const OPTIONAL: [&str; 5] = ["id", "omega_x", "omega_y", "omega_z", "group"];

/// Largest file read, bytes (a bed of tens of millions of particles).
const MAX_BYTES: u64 = 4 << 30;

/// Reads the particles of `file`; problems go to `cx` with the CSV's line and column (`at`
/// names the scenario keyword when the file itself cannot be read).
pub fn read_particles(
    file: &Path,
    at: &str,
    material: MaterialId,
    group: Group,
    cx: &mut Context,
) -> Option<Vec<ParticleSpec>> {
    // The text stays in memory while its rows are parsed: half the cap at most.
    let text =
        match grist_io::read::read_text_bounded(file, grist_io::read::limit_for(2, MAX_BYTES)) {
            Ok(t) => t,
            Err(e) => {
                cx.problem(at, e);
                return None;
            }
        };
    let rows = text.bytes().filter(|&b| b == b'\n').count() as f64 + 1.0;
    let per_row = std::mem::size_of::<ParticleSpec>() as f64
        + grist_dem::insert::memory::bytes_per_particle(0);
    let needed = text.len() as f64 + rows * per_row;
    cx.check(grist_core::memory::check(
        at,
        &format!(
            "the text of `{}` and its {rows:.0} rows of particles",
            file.display()
        ),
        needed,
    ))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        cx.problem_in(
            file,
            (1, 1),
            "empty file: expected the header `x,y,z,vx,vy,vz,radius`".into(),
        );
        return None;
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut column = [usize::MAX; 12];
    for (c, name) in names.iter().enumerate() {
        let Some(slot) = REQUIRED.iter().chain(&OPTIONAL).position(|n| n == name) else {
            cx.problem_in(
                file,
                (1, col_of(header, c)),
                format!(
                    "unknown column `{name}`; the columns are {REQUIRED:?} and optionally {OPTIONAL:?}"
                ),
            );
            return None;
        };
        if column[slot] != usize::MAX {
            cx.problem_in(
                file,
                (1, col_of(header, c)),
                format!("column `{name}` appears twice"),
            );
            return None;
        }
        column[slot] = c;
    }
    if let Some(missing) = REQUIRED
        .iter()
        .zip(&column)
        .find(|(_, c)| **c == usize::MAX)
    {
        cx.problem_in(
            file,
            (1, 1),
            format!(
                "missing column `{}`; the header needs {REQUIRED:?}",
                missing.0
            ),
        );
        return None;
    }
    let mut out = Vec::new();
    let mut seen_ids: Vec<(u64, usize)> = Vec::new();
    for (k, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        let lineno = k + 1;
        if fields.len() != names.len() {
            cx.problem_in(
                file,
                (lineno, 1),
                format!(
                    "{} values, but the header has {} columns",
                    fields.len(),
                    names.len()
                ),
            );
            return None;
        }
        let mut num = [0.0f64; 11];
        for (slot, &c) in column.iter().enumerate().take(11) {
            if c == usize::MAX || slot == 7 {
                continue;
            }
            let text = fields[c].trim();
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => num[slot] = v,
                _ => {
                    let name = REQUIRED.iter().chain(&OPTIONAL).nth(slot).unwrap_or(&"?");
                    cx.problem_in(
                        file,
                        (lineno, col_of(line, c)),
                        format!("column `{name}`: `{text}` is not a finite number"),
                    );
                    return None;
                }
            }
        }
        let id = if column[7] != usize::MAX {
            let text = fields[column[7]].trim();
            match text.parse::<u64>() {
                Ok(i) => Some(i),
                Err(_) => {
                    cx.problem_in(
                        file,
                        (lineno, col_of(line, column[7])),
                        format!("column `id`: `{text}` is not a non-negative integer"),
                    );
                    return None;
                }
            }
        } else {
            None
        };
        if let Some(i) = id {
            if let Some((_, first)) = seen_ids.iter().find(|(j, _)| *j == i) {
                cx.problem_in(
                    file,
                    (lineno, col_of(line, column[7])),
                    format!("duplicate id {i} (first on line {first})"),
                );
                return None;
            }
            seen_ids.push((i, lineno));
        }
        if num[6] <= 0.0 {
            cx.problem_in(
                file,
                (lineno, col_of(line, column[6])),
                format!("column `radius`: must be > 0 m, got {}", num[6]),
            );
            return None;
        }
        // An empty `group` field (as `WriteParticles` writes for the group "all") keeps the
        // entry's group.
        let group = match column[11] {
            usize::MAX => group,
            c if fields[c].trim().is_empty() => group,
            c => cx.group(Some(fields[c].trim())),
        };
        let mut p = ParticleSpec::new(DVec3::new(num[0], num[1], num[2]), num[6], material)
            .with_velocity(DVec3::new(num[3], num[4], num[5]))
            .with_omega(DVec3::new(num[8], num[9], num[10]));
        p.id = id;
        p.group = group;
        if !on_closed_box(&cx.domain, p.position) {
            cx.problem_in(
                file,
                (lineno, col_of(line, column[0])),
                format!(
                    "particle at {:?} m is outside `domain` ({:?}..{:?} m)",
                    p.position.to_array(),
                    cx.domain.lo.to_array(),
                    cx.domain.hi.to_array()
                ),
            );
            return None;
        }
        out.push(p);
    }
    Some(out)
}

fn on_closed_box(d: &grist_core::Domain, x: DVec3) -> bool {
    (0..3).all(|a| x[a] >= d.lo[a] && x[a] <= d.hi[a])
}

/// The 1-based character column where field `c` of a comma-separated `line` starts.
fn col_of(line: &str, c: usize) -> usize {
    let mut col = 1;
    for (k, field) in line.split(',').enumerate() {
        if k == c {
            return col + (field.len() - field.trim_start().len());
        }
        col += field.chars().count() + 1;
    }
    col
}
