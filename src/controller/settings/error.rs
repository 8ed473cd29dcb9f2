//! Why controller settings were refused: where (file and line, or level and
//! task for settings built in code) and what, as types.

use std::fmt;
use std::path::PathBuf;

use crate::constraints::HardSettingsError;
use crate::hqp::HqpError;
use crate::stepping::SteppingError;
use crate::tasks::TaskSettingsError;

/// Why settings were refused.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// The settings file could not be read.
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// The file is not valid TOML or does not match the settings' shape
    /// (an unknown key or task kind, a value of the wrong type).
    #[error("{path}: {}{message}", line.map(|l| format!("line {l}: ")).unwrap_or_default())]
    Parse { path: PathBuf, line: Option<usize>, message: String },
    /// A value is out of range or names something the robot does not have.
    #[error("{location}{problem}")]
    Invalid { location: SettingsLocation, problem: Box<SettingsProblem> },
}

/// Where a refused value is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SettingsLocation {
    /// The settings file, when they came from one.
    pub path: Option<PathBuf>,
    /// The task, when the value belongs to one.
    pub task: Option<TaskLocation>,
}

/// A task of the stack: its level (0 = first task level, below the hard
/// level), its position in the level, and its line in the file (1-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TaskLocation {
    pub level: usize,
    pub task: usize,
    pub line: Option<usize>,
}

impl fmt::Display for SettingsLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.path, self.task) {
            (Some(path), Some(TaskLocation { line: Some(line), .. })) => write!(f, "{}, line {line}: ", path.display()),
            (Some(path), Some(TaskLocation { level, task, line: None })) => {
                write!(f, "{}, task level {level}, task {task}: ", path.display())
            }
            (Some(path), None) => write!(f, "{}: ", path.display()),
            (None, Some(TaskLocation { level, task, .. })) => write!(f, "task level {level}, task {task}: "),
            (None, None) => write!(f, "invalid controller settings: "),
        }
    }
}

/// What is wrong with a value.
#[derive(Debug, thiserror::Error)]
pub enum SettingsProblem {
    /// A number outside its range.
    #[error("{name} must be {requirement}, got {value}")]
    OutOfRange { name: &'static str, value: f64, requirement: &'static str },
    /// A task's own settings.
    #[error(transparent)]
    Task(#[from] TaskSettingsError),
    #[error("the stack needs at least one task level")]
    NoLevels,
    #[error("task level {level} has no tasks")]
    EmptyLevel { level: usize },
    /// A value of the `[hard]` table.
    #[error("[hard] {0}")]
    Hard(#[from] HardSettingsError),
    /// A value of the `[hqp]` table.
    #[error("[hqp] {0}")]
    Hqp(#[from] HqpError),
    /// A value of the `[stepping]` table.
    #[error("[stepping] {0}")]
    Stepping(#[from] SteppingError),
}
