//! Controller settings: plain structs with defaults and validation, readable
//! from a TOML file. Semantic errors name the file line they come from.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::hard::HardSettings;
use crate::hqp::HqpSettings;
use crate::robot::Robot;
use crate::stepping::SteppingSettings;

/// Why settings were refused.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}, line {line}: {message}")]
    Invalid { path: PathBuf, line: usize, message: String },
    #[error("invalid controller settings: {0}")]
    Check(String),
}

/// Which polygon a balance task is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PolygonName {
    /// Convex hull of the soles in contact.
    Support,
    /// The region a step can reach (see [`ExtendedPolygonSettings`]).
    Extended,
}

/// One task of a level, by kind.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TaskSettings {
    /// The capture point inside a polygon (inequality, one row per edge).
    /// `approach_gain` (dimensionless, default
    /// [`crate::tasks::DEFAULT_APPROACH_GAIN`]) bounds how fast ξ may close
    /// on an edge, in units of ω; `inf` gives the paper's row exactly.
    CapturePoint { polygon: PolygonName, approach_gain: Option<f64> },
    /// The CoM inside a polygon (inequality with a braking wall).
    ComPolygon { polygon: PolygonName, kp: f64, kv: Option<f64> },
    /// The CoM held at its initial position (plus `offset`, m) on `axes` ("xy", "xyz", ...).
    Com { axes: String, kp: f64, kv: Option<f64>, offset: Option<[f64; 3]> },
    /// A hand's reaching point driven to `target` (world, m) or by `offset`
    /// (m) from where it starts: along a minimum-jerk line over `duration` s
    /// from `start` s, or, without `duration`, by the PD law straight to the
    /// target (with `max_error` bounding the pull of a far target).
    Hand {
        hand: String,
        kp: f64,
        kv: Option<f64>,
        target: Option<[f64; 3]>,
        offset: Option<[f64; 3]>,
        #[serde(default)]
        start: f64,
        duration: Option<f64>,
        /// Position errors longer than this are shortened to it, m.
        max_error: Option<f64>,
    },
    /// The CoM brought to rest on `axes` (default "xy"): r̈* = −k_v ṙ, no
    /// position goal, so balance tasks decide where it may be.
    ComDamping { kv: f64, axes: Option<String> },
    /// The trunk kept at its initial orientation about the world `axes`
    /// (default "xyz"; "xy" leaves the yaw free).
    Trunk { kp: f64, kv: Option<f64>, axes: Option<String> },
    /// The swing sole driven to the stepping target, kept flat. Position
    /// errors longer than `max_error` (m, default unbounded) are shortened
    /// to it, so a far target asks for at most kp·max_error.
    SwingFoot { kp: f64, kv: Option<f64>, max_error: Option<f64> },
    /// Joints toward the nominal posture (all, or the named `joints`).
    Posture { kp: f64, kv: Option<f64>, joints: Option<Vec<String>> },
}

/// One priority level: its tasks share a level of the HQP.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelSettings {
    /// Each task with where it is written in the file (for messages).
    pub tasks: Vec<Spanned<TaskSettings>>,
}

/// How far the extended polygon reaches past the support polygon, m.
/// Unset values come from the robot description (its step reach).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtendedPolygonSettings {
    pub forward: Option<f64>,
    pub backward: Option<f64>,
    pub lateral: Option<f64>,
    /// After a touchdown the balance tasks use the support polygon until the
    /// CoM is slower than this, m/s (default 0.05).
    pub settle_speed: Option<f64>,
    /// ... and at least this long, s (default 0.3).
    pub settle_time: Option<f64>,
}

/// The solver's settings as read from a file.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HqpFileSettings {
    pub rank_tolerance: f64,
    pub feasibility_tolerance: f64,
    pub regularization: f64,
    pub max_iterations: u32,
    pub solver_tolerance: f64,
}

impl Default for HqpFileSettings {
    fn default() -> Self {
        let d = HqpSettings::default();
        HqpFileSettings {
            rank_tolerance: d.rank_tolerance,
            feasibility_tolerance: d.feasibility_tolerance,
            regularization: d.regularization,
            max_iterations: d.max_iterations,
            solver_tolerance: d.solver_tolerance,
        }
    }
}

impl HqpFileSettings {
    pub fn to_settings(&self) -> HqpSettings {
        HqpSettings {
            rank_tolerance: self.rank_tolerance,
            feasibility_tolerance: self.feasibility_tolerance,
            regularization: self.regularization,
            max_iterations: self.max_iterations,
            solver_tolerance: self.solver_tolerance,
        }
    }
}

/// Everything the controller is built from.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// The hard level's tuning.
    #[serde(default)]
    pub hard: HardSettings,
    /// The HQP solver's tolerances.
    #[serde(default)]
    pub hqp: HqpFileSettings,
    /// Automatic stepping; absent: never step.
    #[serde(default)]
    pub stepping: Option<SteppingSettings>,
    /// Reach of the extended polygon.
    #[serde(default)]
    pub extended_polygon: ExtendedPolygonSettings,
    /// Balance tasks on the support polygon use it shrunk by this much, m: a
    /// CoM or CP held exactly on the edge of the feet is only marginally
    /// stable, and the simulator's soft contacts are not the rigid model's.
    #[serde(default = "default_support_margin")]
    pub support_margin: f64,
    /// Task levels below the hard level, highest priority first (a scenario
    /// may supply its own when a file leaves this out).
    #[serde(default)]
    pub levels: Vec<LevelSettings>,
    /// File the settings came from, for messages.
    #[serde(skip)]
    pub source: Option<(PathBuf, String)>,
}

fn default_support_margin() -> f64 {
    0.02
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

impl ControllerSettings {
    /// Reads settings from a TOML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<ControllerSettings, SettingsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SettingsError::Io { path: path.to_path_buf(), source })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses settings; `path` only names them in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<ControllerSettings, SettingsError> {
        let mut settings: ControllerSettings = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| format!("line {}: ", line_of(text, s.start))).unwrap_or_default();
            SettingsError::Parse { path: path.to_path_buf(), message: format!("{line}{}", e.message()) }
        })?;
        settings.source = Some((path.to_path_buf(), text.to_string()));
        Ok(settings)
    }

    fn error_at(&self, span: std::ops::Range<usize>, message: String) -> SettingsError {
        match &self.source {
            Some((path, text)) if span.end > 0 => SettingsError::Invalid { path: path.clone(), line: line_of(text, span.start), message },
            _ => SettingsError::Check(message),
        }
    }

    fn check_gain(&self, span: &std::ops::Range<usize>, name: &str, value: f64, positive: bool) -> Result<(), SettingsError> {
        let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
        if ok {
            Ok(())
        } else {
            let want = if positive { "positive" } else { "non-negative" };
            Err(self.error_at(span.clone(), format!("{name} must be {want}, got {value}")))
        }
    }

    /// Checks every value, and every name against the robot.
    pub fn validate(&self, robot: &Robot) -> Result<(), SettingsError> {
        self.hard.validate().map_err(SettingsError::Check)?;
        self.hqp.to_settings().validate().map_err(|e| SettingsError::Check(e.to_string()))?;
        if let Some(stepping) = &self.stepping {
            stepping.validate().map_err(|e| SettingsError::Check(format!("stepping: {e}")))?;
        }
        for (name, value) in [
            ("extended_polygon.forward", self.extended_polygon.forward),
            ("extended_polygon.backward", self.extended_polygon.backward),
            ("extended_polygon.lateral", self.extended_polygon.lateral),
            ("extended_polygon.settle_speed", self.extended_polygon.settle_speed),
            ("extended_polygon.settle_time", self.extended_polygon.settle_time),
        ] {
            if let Some(v) = value {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(SettingsError::Check(format!("{name} must be ≥ 0, got {v}")));
                }
            }
        }
        if !(self.support_margin.is_finite() && (0.0..0.05).contains(&self.support_margin)) {
            return Err(SettingsError::Check(format!("support_margin must be in [0, 0.05) m, got {}", self.support_margin)));
        }
        if self.levels.is_empty() {
            return Err(SettingsError::Check("the stack needs at least one task level".into()));
        }
        for level in &self.levels {
            if level.tasks.is_empty() {
                return Err(SettingsError::Check("a level without tasks".into()));
            }
            for task in &level.tasks {
                self.validate_task(task.get_ref(), task.span(), robot)?;
            }
        }
        Ok(())
    }

    fn validate_task(&self, task: &TaskSettings, span: std::ops::Range<usize>, robot: &Robot) -> Result<(), SettingsError> {
        let at = |message: String| self.error_at(span.clone(), message);
        let kv_check = |kv: &Option<f64>| kv.map(|kv| self.check_gain(&span, "kv", kv, false)).transpose();
        match task {
            TaskSettings::CapturePoint { approach_gain, .. } => {
                if let Some(gain) = approach_gain {
                    if gain.is_nan() || *gain <= 0.0 {
                        return Err(at(format!("approach_gain must be > 0 (inf for the paper's row), got {gain}")));
                    }
                }
            }
            TaskSettings::ComPolygon { kp, kv, .. } => {
                self.check_gain(&span, "kp", *kp, true)?;
                kv_check(kv)?;
            }
            TaskSettings::SwingFoot { kp, kv, max_error } => {
                self.check_gain(&span, "kp", *kp, true)?;
                if let Some(limit) = max_error {
                    self.check_gain(&span, "max_error", *limit, true)?;
                }
                kv_check(kv)?;
            }
            TaskSettings::ComDamping { kv, axes } => {
                self.check_gain(&span, "kv", *kv, true)?;
                if let Some(axes) = axes {
                    parse_axes(axes).map_err(at)?;
                }
            }
            TaskSettings::Trunk { kp, kv, axes } => {
                self.check_gain(&span, "kp", *kp, true)?;
                kv_check(kv)?;
                if let Some(axes) = axes {
                    parse_axes(axes).map_err(at)?;
                }
            }
            TaskSettings::Com { axes, kp, kv, .. } => {
                self.check_gain(&span, "kp", *kp, true)?;
                kv_check(kv)?;
                parse_axes(axes).map_err(at)?;
            }
            TaskSettings::Hand { hand, kp, kv, target, offset, duration, max_error, .. } => {
                self.check_gain(&span, "kp", *kp, true)?;
                if let Some(limit) = max_error {
                    self.check_gain(&span, "max_error", *limit, true)?;
                }
                kv_check(kv)?;
                if let Some(duration) = duration {
                    self.check_gain(&span, "duration", *duration, true)?;
                }
                if robot.hand(hand).is_none() {
                    let known: Vec<&str> = robot.hands.iter().map(|h| h.name.as_str()).collect();
                    return Err(at(format!("the robot has no hand {hand:?} (it has: {})", known.join(", "))));
                }
                if target.is_some() && offset.is_some() {
                    return Err(at("a hand task takes `target` or `offset`, not both".into()));
                }
                if target.iter().chain(offset.iter()).flatten().any(|v| !v.is_finite()) {
                    return Err(at("hand target/offset must be finite".into()));
                }
            }
            TaskSettings::Posture { kp, kv, joints } => {
                self.check_gain(&span, "kp", *kp, true)?;
                kv_check(kv)?;
                for joint in joints.iter().flatten() {
                    if !robot.joints.iter().any(|j| j.name == *joint) {
                        return Err(at(format!("the robot has no actuated joint {joint:?}")));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Parses an axis selection such as "xy" or "xyz".
pub fn parse_axes(text: &str) -> Result<[bool; 3], String> {
    let mut mask = [false; 3];
    for c in text.chars() {
        let axis = match c {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => return Err(format!("axes must be letters from \"xyz\", got {text:?}")),
        };
        mask[axis] = true;
    }
    if mask == [false; 3] {
        return Err("axes must name at least one of x, y, z".into());
    }
    Ok(mask)
}

/// Gains from settings: k_v defaults to 2√k_p.
pub(crate) fn gains(kp: f64, kv: Option<f64>) -> crate::tasks::Gains {
    match kv {
        Some(kv) => crate::tasks::Gains { kp, kv },
        None => crate::tasks::Gains::critical(kp),
    }
}

/// A spanned value for settings built in code.
pub fn value<T>(v: T) -> Spanned<T> {
    Spanned::new(0..0, v)
}
