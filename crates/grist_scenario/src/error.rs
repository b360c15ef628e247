//! Scenario errors as the user sees them: `error: <file>:<line>:<col>: <what>`.

use std::{fmt, path::PathBuf};

use crate::{compile::Problem, locate::Locator};

/// One located message.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// The file the problem is in.
    pub file: PathBuf,
    /// Line and column, when known.
    pub position: Option<(usize, usize)>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((l, c)) => write!(
                f,
                "error: {}:{l}:{c}: {}",
                self.file.display(),
                self.message
            ),
            None => write!(f, "error: {}: {}", self.file.display(), self.message),
        }
    }
}

/// A scenario that cannot run: every problem found, located. Nothing was written.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// The problems, in the order found.
    pub diagnostics: Vec<Diagnostic>,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, d) in self.diagnostics.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ScenarioError {}

impl ScenarioError {
    /// One message about `file`.
    pub fn single(
        file: impl Into<PathBuf>,
        position: Option<(usize, usize)>,
        message: String,
    ) -> Self {
        Self {
            diagnostics: vec![Diagnostic {
                file: file.into(),
                position,
                message,
            }],
        }
    }

    /// Locates `problems` of the scenario `file` whose text is indexed by `locator`.
    pub fn located(file: &std::path::Path, locator: &Locator, problems: Vec<Problem>) -> Self {
        let diagnostics = problems
            .into_iter()
            .map(|p| match p.file {
                Some(other) => Diagnostic {
                    file: other,
                    position: p.position,
                    message: p.message,
                },
                None => Diagnostic {
                    file: file.to_path_buf(),
                    position: p.position.or_else(|| {
                        p.path
                            .as_deref()
                            .and_then(|path| locator.find(path))
                            .map(|pos| (pos.line, pos.col))
                    }),
                    message: p.message,
                },
            })
            .collect();
        Self { diagnostics }
    }
}
