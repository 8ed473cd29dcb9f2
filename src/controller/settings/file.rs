//! The TOML form of [`ControllerSettings`]: the same tables, with each task's
//! place in the file kept so that a refused value names its line.

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::{
    ControllerSettings, ExtendedPolygonSettings, LevelSettings, SettingsError, SettingsSource, TaskSettings,
    DEFAULT_SUPPORT_MARGIN,
};
use crate::constraints::HardSettings;
use crate::hqp::HqpSettings;
use crate::stepping::SteppingSettings;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SettingsFile {
    #[serde(default)]
    hard: HardSettings,
    #[serde(default)]
    hqp: HqpTable,
    #[serde(default)]
    stepping: Option<SteppingSettings>,
    #[serde(default)]
    extended_polygon: ExtendedPolygonSettings,
    #[serde(default = "default_support_margin")]
    support_margin: f64,
    #[serde(default)]
    levels: Vec<LevelTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LevelTable {
    tasks: Vec<Spanned<TaskSettings>>,
}

/// The `[hqp]` table: the solver's tolerances.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct HqpTable {
    rank_tolerance: f64,
    feasibility_tolerance: f64,
    regularization: f64,
    max_iterations: u32,
    solver_tolerance: f64,
}

impl Default for HqpTable {
    fn default() -> Self {
        let d = HqpSettings::default();
        HqpTable {
            rank_tolerance: d.rank_tolerance,
            feasibility_tolerance: d.feasibility_tolerance,
            regularization: d.regularization,
            max_iterations: d.max_iterations,
            solver_tolerance: d.solver_tolerance,
        }
    }
}

impl HqpTable {
    fn settings(&self) -> HqpSettings {
        HqpSettings {
            rank_tolerance: self.rank_tolerance,
            feasibility_tolerance: self.feasibility_tolerance,
            regularization: self.regularization,
            max_iterations: self.max_iterations,
            solver_tolerance: self.solver_tolerance,
        }
    }
}

fn default_support_margin() -> f64 {
    DEFAULT_SUPPORT_MARGIN
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

impl ControllerSettings {
    /// Reads settings from a TOML file (see `examples/stacks/`).
    pub fn from_file(path: impl AsRef<Path>) -> Result<ControllerSettings, SettingsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SettingsError::Io { path: path.to_path_buf(), source })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses settings; `path` only names them in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<ControllerSettings, SettingsError> {
        let file: SettingsFile = toml::from_str(text).map_err(|e| SettingsError::Parse {
            path: path.to_path_buf(),
            line: e.span().map(|s| line_of(text, s.start)),
            message: e.message().to_string(),
        })?;
        let task_lines = file.levels.iter().map(|l| l.tasks.iter().map(|t| line_of(text, t.span().start)).collect()).collect();
        let levels = file.levels.into_iter().map(|l| LevelSettings { tasks: l.tasks.into_iter().map(Spanned::into_inner).collect() }).collect();
        Ok(ControllerSettings {
            hard: file.hard,
            hqp: file.hqp.settings(),
            stepping: file.stepping,
            extended_polygon: file.extended_polygon,
            support_margin: file.support_margin,
            levels,
            source: Some(SettingsSource { path: path.to_path_buf(), task_lines }),
        })
    }
}
