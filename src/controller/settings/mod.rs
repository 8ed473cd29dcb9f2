//! Controller settings: plain structs with defaults and validation. They can
//! be written in code or read from a TOML file ([`ControllerSettings::from_file`]);
//! a refused value names its file line, or its level and task.

mod error;
mod file;

use std::path::PathBuf;

use serde::Deserialize;

pub use error::{SettingsError, SettingsLocation, SettingsProblem, TaskLocation};

use crate::constraints::HardSettings;
use crate::hqp::HqpSettings;
use crate::robot::Robot;
use crate::stepping::SteppingSettings;
use crate::tasks::TaskSettings;

/// One priority level: its tasks share a level of the HQP.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelSettings {
    pub tasks: Vec<TaskSettings>,
}

impl LevelSettings {
    /// A level of one task.
    pub fn of(task: TaskSettings) -> LevelSettings {
        LevelSettings { tasks: vec![task] }
    }
}

/// How far the extended polygon reaches past the support polygon, m.
/// Unset values come from the robot description (its step reach).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtendedPolygonSettings {
    pub forward: Option<f64>,
    pub backward: Option<f64>,
    pub lateral: Option<f64>,
    /// The extended polygon is every place a step can land (with stepping
    /// on): the hull of the support polygon and of each sole's footprint
    /// over the region the stepping rules let it land in around the other
    /// sole. `forward`, `backward` and `lateral` are then unused. Default
    /// false: the support polygon grown by the reach.
    pub landing_reach: bool,
    /// After a touchdown the balance tasks use the support polygon until the
    /// CoM is slower than this, m/s (default 0.05).
    pub settle_speed: Option<f64>,
    /// ... and at least this long, s (default 0.3).
    pub settle_time: Option<f64>,
}

/// Everything the controller is built from.
#[derive(Clone, Debug)]
pub struct ControllerSettings {
    /// The hard level's tuning.
    pub hard: HardSettings,
    /// The HQP solver's tolerances.
    pub hqp: HqpSettings,
    /// Automatic stepping; `None`: never step.
    pub stepping: Option<SteppingSettings>,
    /// Reach of the extended polygon.
    pub extended_polygon: ExtendedPolygonSettings,
    /// Balance tasks on the support polygon use it shrunk by this much, m: a
    /// CoM or CP held exactly on the edge of the feet is only marginally
    /// stable, and the simulator's soft contacts are not the rigid model's.
    pub support_margin: f64,
    /// Task levels below the hard level, highest priority first.
    pub levels: Vec<LevelSettings>,
    /// Where the settings were read from, for messages (None when built in code).
    pub source: Option<SettingsSource>,
}

/// The file settings came from and the line of each task, by level.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SettingsSource {
    pub path: PathBuf,
    pub task_lines: Vec<Vec<usize>>,
}

/// Default [`ControllerSettings::support_margin`], m.
pub const DEFAULT_SUPPORT_MARGIN: f64 = 0.02;

impl Default for ControllerSettings {
    /// Default tuning and no task levels (which [`validate`](Self::validate)
    /// refuses: a stack needs at least one).
    fn default() -> Self {
        ControllerSettings {
            hard: HardSettings::default(),
            hqp: HqpSettings::default(),
            stepping: None,
            extended_polygon: ExtendedPolygonSettings::default(),
            support_margin: DEFAULT_SUPPORT_MARGIN,
            levels: Vec::new(),
            source: None,
        }
    }
}

impl ControllerSettings {
    /// Default tuning with these task levels.
    pub fn with_levels(levels: Vec<LevelSettings>) -> ControllerSettings {
        ControllerSettings { levels, ..ControllerSettings::default() }
    }

    fn invalid(&self, task: Option<(usize, usize)>, problem: impl Into<SettingsProblem>) -> SettingsError {
        let task = task.map(|(level, task)| TaskLocation {
            level,
            task,
            line: self.source.as_ref().and_then(|s| s.task_lines.get(level)?.get(task).copied()),
        });
        let location = SettingsLocation { path: self.source.as_ref().map(|s| s.path.clone()), task };
        SettingsError::Invalid { location, problem: Box::new(problem.into()) }
    }

    /// Checks every value, and every name against the robot.
    pub fn validate(&self, robot: &Robot) -> Result<(), SettingsError> {
        self.hard.validate().map_err(|e| self.invalid(None, e))?;
        self.hqp.validate().map_err(|e| self.invalid(None, e))?;
        if let Some(stepping) = &self.stepping {
            stepping.validate().map_err(|e| self.invalid(None, e))?;
        }
        let reach = &self.extended_polygon;
        for (name, value) in [
            ("extended_polygon.forward", reach.forward),
            ("extended_polygon.backward", reach.backward),
            ("extended_polygon.lateral", reach.lateral),
            ("extended_polygon.settle_speed", reach.settle_speed),
            ("extended_polygon.settle_time", reach.settle_time),
        ] {
            if let Some(value) = value.filter(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(self.invalid(None, SettingsProblem::OutOfRange { name, value, requirement: "≥ 0" }));
            }
        }
        if !(self.support_margin.is_finite() && (0.0..0.05).contains(&self.support_margin)) {
            let problem = SettingsProblem::OutOfRange { name: "support_margin", value: self.support_margin, requirement: "in [0, 0.05) m" };
            return Err(self.invalid(None, problem));
        }
        if self.levels.is_empty() {
            return Err(self.invalid(None, SettingsProblem::NoLevels));
        }
        for (l, level) in self.levels.iter().enumerate() {
            if level.tasks.is_empty() {
                return Err(self.invalid(None, SettingsProblem::EmptyLevel { level: l }));
            }
            for (t, task) in level.tasks.iter().enumerate() {
                task.validate(robot).map_err(|problem| self.invalid(Some((l, t)), problem))?;
            }
        }
        Ok(())
    }
}

