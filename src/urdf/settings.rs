//! The robot file of an import: the robot description schema
//! (`mjcf/hrp2_like.toml`) without the parts the importer writes, plus an
//! `[import]` table that says how to turn the URDF into a MuJoCo scene.
//!
//! ```toml
//! name = "my robot"                 # description fields, as in mjcf/hrp2_like.toml
//! root_body = "pelvis"              # a URDF link (a body after fixed joints are merged)
//! trunk_body = "torso"
//! nominal_keyframe = "nominal"      # name of the keyframe the importer writes
//! mjcf = "my_robot.xml"             # optional: name of the generated MJCF (default: the URDF's stem)
//! [stepping]                        # as in the description
//! [velocity_limits]                 # optional; the URDF's <limit velocity> fill the rest
//!
//! [import]
//! package_dirs = ["../.."]          # where package://NAME/... is looked up (relative to this file)
//! collision_meshes = true           # false: drop mesh collision geometry
//! visual = true                     # false: no visual geoms at all
//! visual_meshes = true              # false: drop mesh visual geometry (keep primitives)
//! default_armature = 0.0            # kg m^2 (or kg), for joints not in [import.armature]
//! lock_joints = ["finger_joint"]    # moving joints welded at their posture angle
//! timestep = 0.001
//! balance_inertia = false           # true: moments breaking A + B >= C become their mean (warned)
//! [import.armature]                 # per joint
//! [import.effort]                   # per joint: overrides/supplies <limit effort>, N m
//! [import.damping]                  # per joint: overrides <dynamics damping>
//! [import.posture]                  # nominal joint angles, rad (others: 0)
//! [import.inertial.LINK]            # replaces a link's <inertial>: mass, com, inertia
//! [[import.soles]]                  # exactly two, each:
//! name = "right"
//! link = "r_foot"
//! prefix = "r_sole"                 # names the site, geom, sensors (default NAME_sole)
//! height = -0.105                   # z of the sole surface in the link frame, m
//! x_min = -0.1                      # x_min, x_max, y_min, y_max: rectangle in the sole frame
//!                                   # (height and rectangle left out: proposed from the link's
//!                                   # collision geometry, and printed)
//! [[import.hands]]
//! name = "right"
//! link = "r_hand"
//! offset = [0, 0, -0.17]            # reaching point in the link frame
//! [import.scene]                    # floor, light, camera, target ball, off-screen size
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

fn yes() -> bool {
    true
}

fn default_timestep() -> f64 {
    0.001
}

fn default_thickness() -> f64 {
    0.02
}

fn default_friction() -> [f64; 3] {
    [1.0, 0.005, 0.0001]
}

fn default_solref() -> [f64; 2] {
    [0.004, 1.0]
}

fn default_solimp() -> [f64; 3] {
    [0.99, 0.999, 0.001]
}

/// A sole the importer adds: a box under a link, with its sites and sensors.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportSole {
    /// Role name, e.g. "right".
    pub name: String,
    /// URDF link carrying the sole. A link welded by a fixed joint stays a
    /// body of its own (so the force/torque sensor measures across that
    /// joint, as a foot F/T sensor does); any other link carries the sole directly.
    pub link: String,
    /// Prefix of the generated names: site and geom `PREFIX`, sites
    /// `PREFIX_corner_fr|fl|bl|br`, `PREFIX_touch`, `PREFIX_ft`, sensors
    /// `PREFIX_force`, `PREFIX_torque`, `PREFIX_touch`. Default `NAME_sole`.
    pub prefix: Option<String>,
    /// Height of the sole surface (the sole frame's z) in the link frame, m.
    /// Left out: proposed from the link's collision geometry (see
    /// [`super::soles`]), as are any of `x_min`, `x_max`, `y_min`, `y_max`.
    pub height: Option<f64>,
    /// Sole frame origin in the link's x, y, m (default 0, 0).
    #[serde(default)]
    pub origin_xy: [f64; 2],
    /// Sole rectangle in the sole frame, m.
    pub x_min: Option<f64>,
    pub x_max: Option<f64>,
    pub y_min: Option<f64>,
    pub y_max: Option<f64>,
    /// Thickness of the sole box, m (it lies above the sole surface).
    #[serde(default = "default_thickness")]
    pub thickness: f64,
    #[serde(default = "default_friction")]
    pub friction: [f64; 3],
    #[serde(default = "default_solref")]
    pub solref: [f64; 2],
    #[serde(default = "default_solimp")]
    pub solimp: [f64; 3],
    /// Keep the link's own URDF collision geometry (default false: the sole box replaces it).
    #[serde(default)]
    pub keep_link_collision: bool,
}

impl ImportSole {
    pub fn prefix(&self) -> String {
        self.prefix.clone().unwrap_or_else(|| format!("{}_sole", self.name))
    }

    /// Whether the robot file leaves part of the sole's geometry out.
    pub fn needs_proposal(&self) -> bool {
        [self.height, self.x_min, self.x_max, self.y_min, self.y_max].iter().any(Option::is_none)
    }
}

/// A hand the importer adds: a site at the reaching point.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportHand {
    /// Role name, e.g. "right".
    pub name: String,
    /// URDF link carrying the reaching point.
    pub link: String,
    /// Site name (default `NAME_hand`).
    pub site: Option<String>,
    /// Reaching point in the link frame, m.
    #[serde(default)]
    pub offset: [f64; 3],
}

impl ImportHand {
    pub fn site(&self) -> String {
        self.site.clone().unwrap_or_else(|| format!("{}_hand", self.name))
    }
}

/// Replacement of a link's `<inertial>`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertialOverride {
    /// kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// ixx, iyy, izz, ixy, ixz, iyz about the CoM in the link axes, kg m^2.
    pub inertia: [f64; 6],
}

fn default_camera_pos() -> [f64; 3] {
    [1.8, -2.6, 1.2]
}

fn default_camera_xyaxes() -> [f64; 6] {
    [0.8222, 0.5692, 0.0, -0.1778, 0.2569, 0.9499]
}

fn default_target_pos() -> [f64; 3] {
    [0.58, -0.36, 1.18]
}

fn default_offwidth() -> u32 {
    1280
}

fn default_offheight() -> u32 {
    720
}

/// What surrounds the robot in the generated scene (defaults: as mjcf/hrp2_like.xml).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSettings {
    /// A checkered floor plane at z = 0 (contype 1, conaffinity 1).
    #[serde(default = "yes")]
    pub floor: bool,
    /// A directional light.
    #[serde(default = "yes")]
    pub light: bool,
    /// A camera `track` on the root body following the CoM.
    #[serde(default = "yes")]
    pub tracking_camera: bool,
    #[serde(default = "default_camera_pos")]
    pub camera_pos: [f64; 3],
    #[serde(default = "default_camera_xyaxes")]
    pub camera_xyaxes: [f64; 6],
    /// The mocap ball `target` the reaching scenario moves.
    #[serde(default = "yes")]
    pub target_ball: bool,
    #[serde(default = "default_target_pos")]
    pub target_pos: [f64; 3],
    /// Off-screen buffer size (`<visual><global offwidth offheight>`).
    #[serde(default = "default_offwidth")]
    pub offwidth: u32,
    #[serde(default = "default_offheight")]
    pub offheight: u32,
}

impl Default for SceneSettings {
    fn default() -> Self {
        SceneSettings {
            floor: true,
            light: true,
            tracking_camera: true,
            camera_pos: default_camera_pos(),
            camera_xyaxes: default_camera_xyaxes(),
            target_ball: true,
            target_pos: default_target_pos(),
            offwidth: default_offwidth(),
            offheight: default_offheight(),
        }
    }
}

/// The `[import]` table.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportSettings {
    /// Folders `package://NAME/rest` is looked up in (as `DIR/NAME/rest`,
    /// then `DIR/rest`), relative to the robot file. Always tried after
    /// them: the URDF's folder and every folder above it (`DIR/NAME/rest`,
    /// or `DIR/rest` for a folder named NAME), as ROS finds a package the
    /// URDF lies in.
    #[serde(default)]
    pub package_dirs: Vec<PathBuf>,
    /// Keep mesh collision geometry (false: drop it, keep primitives).
    #[serde(default = "yes")]
    pub collision_meshes: bool,
    /// Add the URDF's visual geometry (contype/conaffinity 0).
    #[serde(default = "yes")]
    pub visual: bool,
    /// Keep mesh visual geometry.
    #[serde(default = "yes")]
    pub visual_meshes: bool,
    /// Armature of joints not named in `armature`.
    #[serde(default)]
    pub default_armature: f64,
    #[serde(default)]
    pub armature: BTreeMap<String, f64>,
    /// Torque (force) limits by joint, replacing the URDF's `<limit effort>`.
    #[serde(default)]
    pub effort: BTreeMap<String, f64>,
    /// Damping by joint, replacing the URDF's `<dynamics damping>`.
    #[serde(default)]
    pub damping: BTreeMap<String, f64>,
    /// Moving joints to weld (merged like fixed joints) at their posture value.
    #[serde(default)]
    pub lock_joints: Vec<String>,
    /// Nominal posture by joint (rad or m); joints not named are at 0.
    #[serde(default)]
    pub posture: BTreeMap<String, f64>,
    /// Link inertials replacing the URDF's.
    #[serde(default)]
    pub inertial: BTreeMap<String, InertialOverride>,
    /// Accept link inertias whose principal moments break A + B >= C by
    /// setting the three to their mean (MuJoCo's `balanceinertia`), with a
    /// warning naming the link and the change. Default false: refused.
    #[serde(default)]
    pub balance_inertia: bool,
    /// Exactly two soles.
    pub soles: Vec<ImportSole>,
    #[serde(default)]
    pub hands: Vec<ImportHand>,
    #[serde(default = "default_timestep")]
    pub timestep: f64,
    #[serde(default)]
    pub scene: SceneSettings,
}

/// A parsed robot file.
#[derive(Clone, Debug)]
pub struct RobotFile {
    pub path: PathBuf,
    /// The description fields, as written (without `[import]`).
    pub description: toml::Table,
    pub import: ImportSettings,
    /// Generated MJCF file name.
    pub mjcf_name: String,
    pub name: String,
    pub root_body: String,
    pub trunk_body: String,
    pub nominal_keyframe: String,
}

/// Fields the importer writes into the description; the robot file must not.
const GENERATED: [&str; 2] = ["soles", "hands"];

impl RobotFile {
    /// Reads a robot file; `urdf` gives the default MJCF name.
    pub fn from_file(path: &Path, urdf: &Path) -> Result<RobotFile, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read it: {e}"))?;
        Self::from_toml_str(&text, path, urdf)
    }

    pub fn from_toml_str(text: &str, path: &Path, urdf: &Path) -> Result<RobotFile, String> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        let import = table
            .remove("import")
            .ok_or_else(|| "it has no [import] table (soles, hands, posture, ...)".to_string())?;
        let import: ImportSettings = import.try_into().map_err(|e: toml::de::Error| format!("[import]: {}", e.message()))?;
        for key in GENERATED {
            if table.contains_key(key) {
                return Err(format!(
                    "`{key}` is written by the importer: describe them in [[import.{key}]] (link and geometry) instead"
                ));
            }
        }
        let text_field = |key: &str| -> Result<String, String> {
            match table.get(key) {
                Some(toml::Value::String(s)) => Ok(s.clone()),
                Some(_) => Err(format!("`{key}` must be a string")),
                None => Err(format!("`{key}` is missing (it is a field of the robot description)")),
            }
        };
        let name = text_field("name")?;
        let root_body = text_field("root_body")?;
        let trunk_body = text_field("trunk_body")?;
        let nominal_keyframe = text_field("nominal_keyframe")?;
        let mjcf_name = match table.get("mjcf") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(_) => return Err("`mjcf` must be a file name".into()),
            None => format!("{}.xml", urdf.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "robot".into())),
        };
        if Path::new(&mjcf_name).components().count() != 1 || !mjcf_name.ends_with(".xml") {
            return Err(format!("`mjcf` must be a plain file name ending in .xml (it is written in the output folder), got {mjcf_name:?}"));
        }
        let import_ok = validate(&import);
        import_ok?;
        Ok(RobotFile {
            path: path.to_path_buf(),
            description: table,
            import,
            mjcf_name,
            name,
            root_body,
            trunk_body,
            nominal_keyframe,
        })
    }

    /// The folder relative paths resolve against.
    pub fn folder(&self) -> PathBuf {
        self.path.parent().map(Path::to_path_buf).unwrap_or_default()
    }

    /// Name of the generated description file.
    pub fn description_name(&self) -> String {
        format!("{}.toml", self.mjcf_name.trim_end_matches(".xml"))
    }
}

fn finite(what: &str, values: &[f64]) -> Result<(), String> {
    if values.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(format!("{what} must be finite numbers")) }
}

fn validate(import: &ImportSettings) -> Result<(), String> {
    if import.soles.len() != 2 {
        return Err(format!("[[import.soles]] must list exactly 2 soles, found {}", import.soles.len()));
    }
    if import.soles[0].name == import.soles[1].name || import.soles[0].prefix() == import.soles[1].prefix() {
        return Err("the two soles need different names and prefixes".into());
    }
    for sole in &import.soles {
        let what = format!("sole {:?}", sole.name);
        let given: Vec<f64> = [sole.height, sole.x_min, sole.x_max, sole.y_min, sole.y_max].iter().flatten().copied().collect();
        finite(&what, &given)?;
        finite(&what, &[sole.origin_xy[0], sole.origin_xy[1], sole.thickness])?;
        let ordered = |lo: Option<f64>, hi: Option<f64>| !matches!((lo, hi), (Some(lo), Some(hi)) if lo >= hi);
        if !(ordered(sole.x_min, sole.x_max) && ordered(sole.y_min, sole.y_max)) {
            return Err(format!("{what}: the rectangle needs x_min < x_max and y_min < y_max"));
        }
        if sole.thickness <= 0.0 {
            return Err(format!("{what}: thickness must be positive"));
        }
    }
    for hand in &import.hands {
        finite(&format!("hand {:?}: offset", hand.name), &hand.offset)?;
    }
    if !(import.timestep.is_finite() && import.timestep > 0.0) {
        return Err(format!("timestep must be positive, got {}", import.timestep));
    }
    if !(import.default_armature.is_finite() && import.default_armature >= 0.0) {
        return Err("default_armature must be >= 0".into());
    }
    for (table, map, positive) in
        [("armature", &import.armature, false), ("effort", &import.effort, true), ("damping", &import.damping, false)]
    {
        for (joint, value) in map {
            let ok = value.is_finite() && if positive { *value > 0.0 } else { *value >= 0.0 };
            if !ok {
                return Err(format!("[import.{table}] {joint} = {value}: must be {}", if positive { "positive" } else { ">= 0" }));
            }
        }
    }
    for (joint, value) in &import.posture {
        finite(&format!("[import.posture] {joint}"), &[*value])?;
    }
    for (link, inertial) in &import.inertial {
        finite(&format!("[import.inertial.{link}]"), &[inertial.mass])?;
        finite(&format!("[import.inertial.{link}]"), &inertial.com)?;
        finite(&format!("[import.inertial.{link}]"), &inertial.inertia)?;
    }
    let s = &import.scene;
    if s.offwidth == 0 || s.offheight == 0 {
        return Err("[import.scene] offwidth and offheight must be positive".into());
    }
    Ok(())
}
