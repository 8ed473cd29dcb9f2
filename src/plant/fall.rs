//! The fall detector: the judge of a run, which reads the simulator's
//! contact list (a controller must not).

use std::sync::Arc;

use crate::robot::Robot;
use crate::sim::{Data, GeomId};

/// Thresholds of the fall detector.
#[derive(Clone, Debug)]
pub struct FallSettings {
    /// The root body below this height is a fall, m.
    pub min_root_height: f64,
    /// The trunk's z axis tilted past this from vertical is a fall, rad.
    pub max_trunk_tilt: f64,
}

impl Default for FallSettings {
    fn default() -> Self {
        FallSettings { min_root_height: 0.4, max_trunk_tilt: 45f64.to_radians() }
    }
}

/// How the robot fell.
#[derive(Clone, Debug, PartialEq)]
pub enum FallCause {
    /// A robot geom other than a sole touched the environment.
    Contact { geom: String, other: String },
    /// The root dropped below the threshold (height in m).
    RootTooLow { height: f64 },
    /// The trunk tilted past the threshold (angle in rad).
    TrunkTilted { angle: f64 },
}

/// A detected fall.
#[derive(Clone, Debug, PartialEq)]
pub struct Fall {
    /// Time of detection, s.
    pub time: f64,
    pub cause: FallCause,
}

impl std::fmt::Display for Fall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.cause {
            FallCause::Contact { geom, other } => write!(f, "fell at t = {:.3} s: {geom} touched {other}", self.time),
            FallCause::RootTooLow { height } => write!(f, "fell at t = {:.3} s: root at {height:.3} m", self.time),
            FallCause::TrunkTilted { angle } => {
                write!(f, "fell at t = {:.3} s: trunk tilted {:.1}°", self.time, angle.to_degrees())
            }
        }
    }
}

/// Watches the plant for a fall. Reads the contact list, which a controller must not.
pub struct FallDetector {
    robot: Arc<Robot>,
    settings: FallSettings,
    sole_geoms: [GeomId; 2],
}

impl FallDetector {
    pub fn new(robot: &Arc<Robot>, settings: FallSettings) -> FallDetector {
        FallDetector { robot: Arc::clone(robot), settings, sole_geoms: [robot.soles[0].geom, robot.soles[1].geom] }
    }

    /// Checks the plant's data after its positions and contacts were computed.
    pub fn check(&self, data: &Data) -> Option<Fall> {
        let time = data.time();
        let model = &self.robot.model;
        for i in 0..data.contact_count() {
            let Some(c) = data.contact(i) else { break };
            let (own1, own2) = (self.robot.owns_geom(c.geom1), self.robot.owns_geom(c.geom2));
            if own1 == own2 {
                continue;
            }
            let (mine, other) = if own1 { (c.geom1, c.geom2) } else { (c.geom2, c.geom1) };
            if self.sole_geoms.contains(&mine) {
                continue;
            }
            let name = |g: GeomId| {
                let n = model.geom_name(g);
                if n.is_empty() { format!("geom {} of body {}", g.index(), model.body_name(model.geom_body(g))) } else { n }
            };
            return Some(Fall { time, cause: FallCause::Contact { geom: name(mine), other: name(other) } });
        }
        let root = data.body_position(self.robot.root);
        if root[2] < self.settings.min_root_height {
            return Some(Fall { time, cause: FallCause::RootTooLow { height: root[2] } });
        }
        let trunk = data.body_rotation(self.robot.trunk);
        // The trunk's z axis in the world is the third column of world_from_trunk.
        let angle = trunk[8].clamp(-1.0, 1.0).acos();
        if angle > self.settings.max_trunk_tilt {
            return Some(Fall { time, cause: FallCause::TrunkTilted { angle } });
        }
        None
    }
}
