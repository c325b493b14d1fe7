//! The one error type of the binary, with its exit code.

use densify_fem::runs::RunsError;
use std::fmt;

/// An error to print on one line before exiting.
#[derive(Debug)]
pub enum CliError {
    /// Bad input (file, field, value): exit code 2.
    Input(String),
    /// A computation that failed or a check that found drift: exit code 1.
    Failed(String),
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }

    /// Wrap any displayable error as bad input.
    pub fn input(e: impl fmt::Display) -> Self {
        CliError::Input(one_line(e))
    }

    /// Wrap any displayable error as a failed computation.
    pub fn failed(e: impl fmt::Display) -> Self {
        CliError::Failed(one_line(e))
    }
}

/// A run's error: bad input (exit 2) or a failed computation (exit 1), as
/// the library tells; the Newton trace's and the resume's errors name the
/// option.
impl From<RunsError> for CliError {
    fn from(e: RunsError) -> Self {
        let message = match &e {
            RunsError::Trace { .. } => format!("--newton-trace {e}"),
            RunsError::Resume { .. } => format!("--resume: {e}"),
            _ => e.to_string(),
        };
        if e.is_input() {
            CliError::Input(one_line(message))
        } else {
            CliError::Failed(message)
        }
    }
}

fn one_line(e: impl fmt::Display) -> String {
    e.to_string()
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" ")
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Failed(m) => f.write_str(m),
        }
    }
}
