//! Grist scenarios: the RON schema of SCENARIO.md, its validation with `line:column` positions,
//! building a [`Simulation`] from it, and running its stages.
//!
//! ```no_run
//! let scenario = grist_scenario::load("assets/scenarios/settle.ron".as_ref(), None)?;
//! let mut run = grist_scenario::Runner::new(scenario, 1)?;
//! run.run(&mut grist_scenario::Silent)?;
//! # Ok::<(), grist_scenario::RunError>(())
//! ```

pub mod compile;
mod entries;
pub mod error;
pub mod from_file;
pub mod kinds;
pub mod locate;
mod mesh_wall;
pub mod restart;
pub mod run;
pub mod schema;
pub mod stage;
pub mod systems;

use std::path::{Path, PathBuf};

use grist_core::{SimError, Simulation};

pub use compile::{Plan, Problem};
pub use error::{Diagnostic, ScenarioError};
pub use kinds::{KindError, Kinds};
pub use locate::Locator;
pub use run::{LAST_GOOD_RESTART, Progress, RunError, RunReport, Runner, Silent};
pub use schema::Scenario;
pub use systems::{SystemDef, SystemKind};

/// Largest scenario file read, bytes.
const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// A parsed and checked scenario, with what is needed to point at its lines.
pub struct Loaded {
    /// The scenario file.
    pub file: PathBuf,
    /// The checked plan.
    pub plan: Plan,
    /// Positions of the file's values.
    pub locator: Locator,
    /// The scenario's text, as read (a restart file keeps it).
    pub text: String,
    /// The system kinds it was read with (a resumed or replayed run reads it again with them).
    pub kinds: Kinds,
}

/// The RON options scenarios are read with: `Some(..)` may be omitted around optional values,
/// and a variant wrapping a keyword struct is written `Kind(key: value, ...)`.
pub fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES)
}

/// Parses the scenario text `text` of `file` with the bundled system kinds.
pub fn parse(file: &Path, text: &str) -> Result<Scenario, ScenarioError> {
    parse_with(file, text, &Kinds::bundled())
}

/// Parses the scenario text `text` of `file`, its `systems` of the kinds `kinds`: first the
/// whole text with each entry's kind name only, then each entry as its kind's keywords.
pub fn parse_with(file: &Path, text: &str, kinds: &Kinds) -> Result<Scenario, ScenarioError> {
    parse_located(file, text, kinds, &Locator::new(text))
}

/// [`parse_with`], the text already indexed by `locator` (the loader keeps the same index
/// to locate its later checks).
fn parse_located(
    file: &Path,
    text: &str,
    kinds: &Kinds,
    locator: &Locator,
) -> Result<Scenario, ScenarioError> {
    let located = |e: ron::error::SpannedError| {
        let p = e.span.start;
        let pos = locate::Position {
            line: p.line,
            col: p.col,
        };
        let (at, message) = parse_message(text, pos, &e.code);
        ScenarioError::single(file, Some((at.line, at.col)), message)
    };
    let mut scenario = ron_options().from_str::<Scenario>(text).map_err(located)?;
    for (k, name) in std::mem::take(&mut scenario.kind_names)
        .into_iter()
        .enumerate()
    {
        let path = format!("systems[{k}]");
        let at = locator.find(&path).map(|p| (p.line, p.col));
        let bytes = locator.bytes(&path).unwrap_or(0..text.len());
        let entry = kinds.parse(&name.0, &kinds::blank_outside(text, bytes));
        match entry {
            Ok(def) => scenario.systems.push(def),
            Err(kinds::EntryError::Ron(e)) => return Err(located(e)),
            Err(kinds::EntryError::Unknown(m)) => {
                return Err(ScenarioError::single(
                    file,
                    at,
                    format!("invalid `{path}`: {m}"),
                ));
            }
        }
    }
    Ok(scenario)
}

/// The message of the parser error `code` at `pos`, naming the keyword it is about: the value
/// the position falls in (or, between values, the next one), and for a number where an
/// integer belongs, what was expected and what was given; with the position of that value.
fn parse_message(
    text: &str,
    pos: locate::Position,
    code: &ron::Error,
) -> (locate::Position, String) {
    let message = code.to_string();
    let locator = Locator::new(text);
    // A position on blanks before a value is about that value.
    let within = locate::skip_blanks(text, pos);
    let inside = locator.path_within(within);
    let integer_expected = match code {
        ron::Error::IntegerOutOfBounds | ron::Error::ExpectedInteger => true,
        // The parser read the digits of `2000.5` or `1e3` as an integer and stopped inside.
        ron::Error::ExpectedComma | ron::Error::InvalidIntegerDigit { .. } => {
            inside.is_some_and(|(_, v)| looks_numeric(v))
        }
        _ => false,
    };
    match inside {
        Some((path, value)) if integer_expected && !path.is_empty() => {
            let range = if value.chars().all(|c| c.is_ascii_digit()) {
                " (too large)"
            } else {
                ""
            };
            let value = if value.is_empty() {
                "a non-number"
            } else {
                value
            };
            let at = locator.find(path).unwrap_or(pos);
            (
                at,
                format!("invalid `{path}`: must be a non-negative integer, got {value}{range}"),
            )
        }
        _ if message.starts_with("Expected")
            || message.starts_with("Invalid")
            || message.starts_with("Found invalid std identifier") =>
        {
            // Inside a scalar, that scalar; otherwise the next value.
            let path = inside
                .filter(|(p, v)| !p.is_empty() && !v.is_empty())
                .map(|(p, _)| p)
                .or_else(|| locator.path_at(pos));
            match path {
                Some(path) => (
                    locator.find(path).unwrap_or(pos),
                    format!("invalid `{path}`: {message}"),
                ),
                None => (pos, message),
            }
        }
        _ => (pos, message),
    }
}

/// Whether the scalar text `v` is a number as RON writes one (`-10`, `2000.5`, `1e3`, `NaN`,
/// `inf`).
fn looks_numeric(v: &str) -> bool {
    let v = v.trim_start_matches(['-', '+']);
    v.starts_with(|c: char| c.is_ascii_digit() || c == '.') || v == "NaN" || v == "inf"
}

/// Reads, parses and checks the scenario `file` with the bundled system kinds. The output
/// folder is `out_dir`, or `out/<name>` when `None`. Nothing is written.
pub fn load(file: &Path, out_dir: Option<&Path>) -> Result<Loaded, ScenarioError> {
    load_with(file, out_dir, &Kinds::bundled())
}

/// As [`load`], its `systems` of the kinds `kinds` (the bundled ones and a library user's).
pub fn load_with(
    file: &Path,
    out_dir: Option<&Path>,
    kinds: &Kinds,
) -> Result<Loaded, ScenarioError> {
    let text = grist_io::read::read_text_bounded(file, MAX_SCENARIO_BYTES)
        .map_err(|e| ScenarioError::single(file, None, e.to_string()))?;
    load_str_with(file, &text, out_dir, kinds)
}

/// As [`load`], for a scenario text already read (`file` names it in messages and sets the
/// folder relative reads start from).
pub fn load_str(file: &Path, text: &str, out_dir: Option<&Path>) -> Result<Loaded, ScenarioError> {
    load_str_with(file, text, out_dir, &Kinds::bundled())
}

/// As [`load_str`], its `systems` of the kinds `kinds`.
pub fn load_str_with(
    file: &Path,
    text: &str,
    out_dir: Option<&Path>,
    kinds: &Kinds,
) -> Result<Loaded, ScenarioError> {
    let locator = Locator::new(text);
    let scenario = parse_located(file, text, kinds, &locator)?;
    let base = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let out = out_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new("out").join(&scenario.name));
    let plan = compile::compile(scenario, &base, &out)
        .map_err(|p| ScenarioError::located(file, &locator, p))?;
    Ok(Loaded {
        file: file.to_path_buf(),
        plan,
        locator,
        text: text.to_owned(),
        kinds: kinds.clone(),
    })
}

impl Loaded {
    /// Builds the simulation (inserting the initial particles) on `threads` threads. A failure
    /// (a packing that does not fit, a timestep above the Rayleigh time) is located in the
    /// scenario. Nothing is written.
    pub fn build(&self, threads: usize) -> Result<Simulation, ScenarioError> {
        self.builder(threads).build().map_err(|e| self.locate(e))
    }

    /// The builder of this scenario's simulation: its timestep, seed, domain and plugins in
    /// order (build it with `build_on` on a host application's world).
    pub fn builder(&self, threads: usize) -> grist_core::SimulationBuilder {
        let s = &self.plan.scenario;
        let mut b = Simulation::builder()
            .dt(s.dt)
            .seed(s.seed)
            .threads(threads)
            .domain(self.plan.domain);
        for p in &self.plan.plugins {
            b = b.plugin(p.clone());
        }
        b
    }

    /// The scenario error for a library error `e` (a configuration error names a scenario
    /// path).
    pub fn locate(&self, e: SimError) -> ScenarioError {
        let e = match e {
            SimError::TimestepTooLarge { .. } => SimError::config("dt", e.to_string()),
            // A plugin names its fields under its label's path, `systems[k]` (`Simulation::at`).
            e => e,
        };
        ScenarioError::located(&self.file, &self.locator, vec![compile::problem_of(e)])
    }
}
