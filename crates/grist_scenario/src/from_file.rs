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
    let (text, rows) = read_capped(file, at, cx)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        let message = "empty file: expected the header `x,y,z,vx,vy,vz,radius`";
        cx.problem_in(file, (1, 1), message.into());
        return None;
    };
    let fail = |cx: &mut Context, p: CsvProblem| cx.problem_in(file, (p.line, p.col), p.message);
    let columns = match Columns::of(header) {
        Ok(c) => c,
        Err(p) => {
            fail(cx, p);
            return None;
        }
    };
    let mut out = Vec::with_capacity(rows);
    let mut first_line_of_id = std::collections::HashMap::with_capacity(rows);
    for (k, line) in lines {
        let row = Row {
            line,
            number: k + 1,
        };
        let p = columns
            .particle(&row, material)
            .and_then(|(mut p, group_name)| {
                if let Some(i) = p.id
                    && let Some(first) = first_line_of_id.insert(i, row.number)
                {
                    let message = format!("duplicate id {i} (first on line {first})");
                    return Err(row.problem(columns.at[7], message));
                }
                if !on_closed_box(&cx.domain, p.position) {
                    return Err(row.problem(columns.at[0], outside(&cx.domain, p.position)));
                }
                // An empty `group` field (as `WriteParticles` writes for the group "all")
                // keeps the entry's group.
                p.group = match group_name {
                    Some(name) => cx.group(Some(name)),
                    None => group,
                };
                Ok(p)
            });
        match p {
            Ok(p) => out.push(p),
            Err(p) => {
                fail(cx, p);
                return None;
            }
        }
    }
    Some(out)
}

/// The text of `file` and its number of lines, refused (a problem at `at`) when it or the
/// particles it holds would exceed the memory cap.
fn read_capped(file: &Path, at: &str, cx: &mut Context) -> Option<(String, usize)> {
    // The text stays in memory while its rows are parsed: half the cap at most.
    let limit = grist_io::read::limit_for(2, MAX_BYTES);
    let text = match grist_io::read::read_text_bounded(file, limit) {
        Ok(t) => t,
        Err(e) => {
            cx.problem(at, e.to_string());
            return None;
        }
    };
    let lines = text.bytes().filter(|&b| b == b'\n').count() + 1;
    let rows = lines as f64;
    let per_row = std::mem::size_of::<ParticleSpec>() as f64
        + grist_dem::insert::memory::bytes_per_particle(0, false);
    let needed = text.len() as f64 + rows * per_row;
    let what = format!(
        "the text of `{}` and its {rows:.0} rows of particles",
        file.display()
    );
    cx.check(grist_core::memory::check(at, &what, needed))?;
    Some((text, lines))
}

/// One thing wrong in the CSV: 1-based line and character column, and what.
struct CsvProblem {
    line: usize,
    col: usize,
    message: String,
}

/// The header's columns: for each name of `REQUIRED` then `OPTIONAL`, its index in a row
/// (`usize::MAX` when absent), and the number of columns.
struct Columns {
    at: [usize; 12],
    len: usize,
}

/// One data line of the CSV and its 1-based number.
struct Row<'a> {
    line: &'a str,
    number: usize,
}

impl Row<'_> {
    /// A problem at the field in column `c`.
    fn problem(&self, c: usize, message: String) -> CsvProblem {
        CsvProblem {
            line: self.number,
            col: col_of(self.line, c),
            message,
        }
    }
}

impl Columns {
    /// The columns of the header line `header`: every name known, none twice, every
    /// required one there.
    fn of(header: &str) -> Result<Self, CsvProblem> {
        let mut at = [usize::MAX; 12];
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let head = Row {
            line: header,
            number: 1,
        };
        for (c, name) in names.iter().enumerate() {
            let Some(slot) = REQUIRED.iter().chain(&OPTIONAL).position(|n| n == name) else {
                let message = format!(
                    "unknown column `{name}`; the columns are {REQUIRED:?} and optionally {OPTIONAL:?}"
                );
                return Err(head.problem(c, message));
            };
            if at[slot] != usize::MAX {
                return Err(head.problem(c, format!("column `{name}` appears twice")));
            }
            at[slot] = c;
        }
        if let Some((name, _)) = REQUIRED.iter().zip(&at).find(|(_, c)| **c == usize::MAX) {
            return Err(CsvProblem {
                line: 1,
                col: 1,
                message: format!("missing column `{name}`; the header needs {REQUIRED:?}"),
            });
        }
        Ok(Self {
            at,
            len: names.len(),
        })
    }

    /// The particle of `row` (of `material`) and its `group` field when it is not empty.
    fn particle<'a>(
        &self,
        row: &Row<'a>,
        material: MaterialId,
    ) -> Result<(ParticleSpec, Option<&'a str>), CsvProblem> {
        // The header has at most 12 columns (each known, none twice): no allocation a row.
        let (mut fields, mut count) = ([""; 12], 0);
        for field in row.line.split(',') {
            if let Some(f) = fields.get_mut(count) {
                *f = field;
            }
            count += 1;
        }
        if count != self.len {
            let message = format!("{count} values, but the header has {} columns", self.len);
            return Err(CsvProblem {
                line: row.number,
                col: 1,
                message,
            });
        }
        let mut num = [0.0f64; 11];
        for (slot, &c) in self.at.iter().enumerate().take(11) {
            if c == usize::MAX || slot == 7 {
                continue;
            }
            let text = fields[c].trim();
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => num[slot] = v,
                _ => {
                    let name = REQUIRED.iter().chain(&OPTIONAL).nth(slot).unwrap_or(&"?");
                    let message = format!("column `{name}`: `{text}` is not a finite number");
                    return Err(row.problem(c, message));
                }
            }
        }
        let id = match self.at[7] {
            usize::MAX => None,
            c => match fields[c].trim().parse::<u64>() {
                Ok(i) => Some(i),
                Err(_) => {
                    let message = format!(
                        "column `id`: `{}` is not a non-negative integer",
                        fields[c].trim()
                    );
                    return Err(row.problem(c, message));
                }
            },
        };
        if num[6] <= 0.0 {
            let message = format!("column `radius`: must be > 0 m, got {}", num[6]);
            return Err(row.problem(self.at[6], message));
        }
        let group = match self.at[11] {
            usize::MAX => None,
            c => Some(fields[c].trim()).filter(|g| !g.is_empty()),
        };
        let mut p = ParticleSpec::new(DVec3::new(num[0], num[1], num[2]), num[6], material)
            .with_velocity(DVec3::new(num[3], num[4], num[5]))
            .with_omega(DVec3::new(num[8], num[9], num[10]));
        p.id = id;
        Ok((p, group))
    }
}

/// The message for a particle at `x` outside `d`.
fn outside(d: &grist_core::Domain, x: DVec3) -> String {
    format!(
        "particle at {:?} m is outside `domain` ({:?}..{:?} m)",
        x.to_array(),
        d.lo.to_array(),
        d.hi.to_array()
    )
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
