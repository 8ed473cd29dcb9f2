//! The stepping scheme of the paper's Section IV-C as an explicit state
//! machine with its timing kept in its state.
//!
//! Exactly two soles, indices 0 and 1; which one is right or left is the
//! robot description's business: the machine decides the swing foot's side
//! from the geometry at lift-off (see [`SteppingMachine::update`]).
//!
//! ```text
//!  DoubleSupport ──ξ outside support polygon (by > exit_margin)
//!       ▲            and ≥ min_double_support_time since last touchdown──► Lifting
//!       │                                                                    │ sole height ≥ step_height − tol
//!       └──── touchdown: ≥ min_lift_time since lift-off and ◄──── Landing ◄──┘
//!             (normal force ≥ touchdown_force or height ≤ touchdown_height)
//! ```
//!
//! Units: metres, seconds, newtons, radians. Positions are world frame;
//! "height" is the sole's z minus the stance sole's z ("ground z", a flat
//! horizontal ground as in the paper).

mod settings;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

pub use settings::{SteppingError, SteppingSettings};

use self::settings::lift_tolerance;
use crate::balance::{ConvexPolygon, LinearInvertedPendulum};

/// Number of events kept by [`SteppingMachine::events`] (the most recent ones).
pub const EVENT_LOG_CAPACITY: usize = 32;

/// The Lifting → Landing switch happens when the swing sole is within this
/// many metres below `step_height` (capped at a quarter of `step_height` for
/// tiny steps): the swing task converges asymptotically and would never reach
/// the exact height.
pub const LIFT_HEIGHT_TOLERANCE: f64 = 0.005;

/// Durations are compared with this slack, s: controller times are sums of
/// periods, so "0.2 s after 0.5 s" can come out as 0.19999999999999996 s and
/// would otherwise miss its tick.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// Phase of the stepping machine, with the time (s) it was entered.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum StepPhase {
    /// Both soles in contact.
    DoubleSupport,
    /// Sole `swing` left the ground at time `since` and rises toward ξ at
    /// step height.
    Lifting {
        /// Index of the swing sole (0 or 1).
        swing: usize,
        /// Time of lift-off, s.
        since: f64,
    },
    /// Sole `swing` reached step height at time `since` and descends toward
    /// ξ on the ground.
    Landing {
        /// Index of the swing sole (0 or 1).
        swing: usize,
        /// Time the step height was reached, s.
        since: f64,
    },
}

/// Measurements the machine needs each tick.
#[derive(Debug, Clone, Copy)]
pub struct StepInputs<'a> {
    /// Controller time, s (non-decreasing).
    pub time: f64,
    /// Horizontal capture point ξ, world, m.
    pub capture_point: Vector2<f64>,
    /// Sole frame origins, world, m, indexed by sole.
    pub sole_positions: [Vector3<f64>; 2],
    /// Sole frame yaw about world z, rad, indexed by sole.
    pub sole_yaw: [f64; 2],
    /// Normal force measured by each sole's force sensor, N (≥ 0 when
    /// pushing on the ground).
    pub sole_normal_forces: [f64; 2],
    /// Convex hull of the soles currently in contact (both in double support,
    /// the stance sole while swinging), world, m. Only read in double support.
    pub support_polygon: &'a ConvexPolygon,
    /// Each sole's own footprint, world, m, indexed by sole. Only read in
    /// double support, to choose the swing foot.
    pub sole_polygons: [&'a ConvexPolygon; 2],
    /// LIP eigenfrequency ω = √(g / z_c), 1/s, for the prediction (12).
    pub omega: f64,
}

/// Target for the swing sole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTarget {
    /// Index of the swing sole.
    pub sole: usize,
    /// World target for the sole frame origin, m. Horizontal part: ξ after
    /// the foot-collision and step-length rules; z: stance z + step height
    /// while lifting, stance z while landing.
    pub position: Vector3<f64>,
    /// Heading (yaw about world z) the sole is held at, flat, rad: the
    /// stance sole's heading plus [`landing_turn`], fixed at lift-off.
    pub yaw: f64,
    /// Phase that produced this target (Lifting or Landing).
    pub phase: StepPhase,
}

/// The machine's decision for this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCommand {
    /// Which soles the contact constraints should hold, indexed by sole.
    pub in_contact: [bool; 2],
    /// Swing target, `None` in double support.
    pub swing: Option<SwingTarget>,
}

/// Why a touchdown was accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TouchdownCause {
    /// The sole's normal force reached `touchdown_force` (checked first).
    Force,
    /// The sole came down to `touchdown_height` above the ground.
    Height,
}

/// Something the machine did, with its time (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepEvent {
    /// A step was triggered: ξ (m, world) was `signed_distance` m outside the
    /// support polygon at `time`.
    CapturePointLeftSupport {
        /// Time, s.
        time: f64,
        /// ξ at that time, m.
        capture_point: Vector2<f64>,
        /// Its signed distance to the support polygon, m (> exit_margin).
        signed_distance: f64,
    },
    /// Sole `sole` released its contact.
    LiftOff {
        /// Time, s.
        time: f64,
        /// Swing sole index.
        sole: usize,
    },
    /// Sole `sole` reached step height (`height` m above the ground): the
    /// target moves down.
    StepHeightReached {
        /// Time, s.
        time: f64,
        /// Swing sole index.
        sole: usize,
        /// Measured height above the stance sole, m.
        height: f64,
    },
    /// Sole `sole` landed at `position` (world, m); contact restored.
    Touchdown {
        /// Time, s.
        time: f64,
        /// Swing sole index.
        sole: usize,
        /// Sole frame origin at touchdown, m.
        position: Vector3<f64>,
        /// Which criterion accepted it.
        cause: TouchdownCause,
    },
}

impl StepEvent {
    /// Time of the event, s.
    pub fn time(&self) -> f64 {
        match *self {
            StepEvent::CapturePointLeftSupport { time, .. }
            | StepEvent::LiftOff { time, .. }
            | StepEvent::StepHeightReached { time, .. }
            | StepEvent::Touchdown { time, .. } => time,
        }
    }
}

/// The Section IV-C stepping state machine. Holds no heap data; `update`
/// allocates nothing.
#[derive(Debug, Clone)]
pub struct SteppingMachine {
    settings: SteppingSettings,
    phase: StepPhase,
    /// Start of the current double support (last touchdown, or first update
    /// after construction/reset), s. `None` until the first update.
    double_support_since: Option<f64>,
    /// Lift-off time of the current step, s (meaningful while swinging).
    lift_off_time: f64,
    /// Lateral side of the swing sole relative to the stance sole, +1 (left
    /// of it) or −1 (right of it), fixed at lift-off.
    swing_side: f64,
    /// Heading of the swing sole for the current step, rad, fixed at lift-off.
    swing_yaw: f64,
    events: [StepEvent; EVENT_LOG_CAPACITY],
    event_len: usize,
    events_dropped: u64,
}

impl SteppingMachine {
    /// A machine in double support.
    ///
    /// # Errors
    /// Whatever [`SteppingSettings::validate`] reports.
    pub fn new(settings: SteppingSettings) -> Result<Self, SteppingError> {
        settings.validate()?;
        Ok(Self {
            settings,
            phase: StepPhase::DoubleSupport,
            double_support_since: None,
            lift_off_time: 0.0,
            swing_side: 1.0,
            swing_yaw: 0.0,
            events: [StepEvent::LiftOff { time: 0.0, sole: 0 }; EVENT_LOG_CAPACITY],
            event_len: 0,
            events_dropped: 0,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &SteppingSettings {
        &self.settings
    }

    /// Current phase.
    pub fn phase(&self) -> StepPhase {
        self.phase
    }

    /// Index of the swinging sole, `None` in double support.
    pub fn swing_sole(&self) -> Option<usize> {
        match self.phase {
            StepPhase::DoubleSupport => None,
            StepPhase::Lifting { swing, .. } | StepPhase::Landing { swing, .. } => Some(swing),
        }
    }

    /// The last (at most [`EVENT_LOG_CAPACITY`]) events, oldest first.
    pub fn events(&self) -> &[StepEvent] {
        &self.events[..self.event_len]
    }

    /// Number of events pushed out of the log because it was full.
    pub fn events_dropped(&self) -> u64 {
        self.events_dropped
    }

    /// Back to double support with an empty log; the minimum double-support
    /// time restarts at the next update.
    pub fn reset(&mut self) {
        self.phase = StepPhase::DoubleSupport;
        self.double_support_since = None;
        self.lift_off_time = 0.0;
        self.swing_side = 1.0;
        self.swing_yaw = 0.0;
        self.event_len = 0;
        self.events_dropped = 0;
    }

    fn record(&mut self, event: StepEvent) {
        if self.event_len == EVENT_LOG_CAPACITY {
            // Keep the log contiguous and chronological (so `events` is a
            // plain slice): shift by one, 32 small copies, no allocation.
            self.events.copy_within(1.., 0);
            self.event_len -= 1;
            self.events_dropped += 1;
        }
        self.events[self.event_len] = event;
        self.event_len += 1;
    }

    /// Advances the machine by one control tick and returns the contact set
    /// and the swing target.
    ///
    /// - DoubleSupport: when ξ is more than `exit_margin` outside
    ///   `support_polygon` and `min_double_support_time` has elapsed, the sole
    ///   horizontally closest to ξ (sole 0 on a tie) lifts off, unless the
    ///   other sole's step would end at least [`SWING_CHOICE_TOLERANCE`]
    ///   nearer to ξ(T), ξ predicted `capture_horizon` ahead by eq. (12)
    ///   with the ZMP at the point of the stance sole nearest to ξ. Its side
    ///   relative to the stance sole (sign of its lateral coordinate in the
    ///   stance sole's yawed frame) is frozen for the step; exactly coincident
    ///   frames fall back to sole 1 being on the left.
    /// - Lifting: target (ξ adjusted, ground z + step_height) every tick;
    ///   Landing once the sole is within the lift tolerance of step height.
    /// - Landing: target (ξ adjusted, ground z) every tick; touchdown once
    ///   `min_lift_time` has passed since lift-off and the sole's force
    ///   reaches `touchdown_force` or its height drops to `touchdown_height`.
    ///
    /// "ξ adjusted" is ξ projected, in the stance sole's frame (using its
    /// yaw), onto the set {lateral offset on the swing foot's side ≥
    /// `min_foot_separation`} ∩ {distance ≤ `max_step_length`}: the nearest
    /// target that keeps the feet apart and the step reachable.
    ///
    /// While swinging, `support_polygon` is ignored: no new step starts
    /// before touchdown. Inputs are expected finite; a NaN ξ never triggers
    /// a step.
    pub fn update(&mut self, inputs: &StepInputs) -> StepCommand {
        let now = inputs.time;
        let settings = self.settings;
        match self.phase {
            StepPhase::DoubleSupport => {
                let since = *self.double_support_since.get_or_insert(now);
                let distance = inputs.support_polygon.signed_distance(inputs.capture_point);
                let rested = now - since >= settings.min_double_support_time - TIME_TOLERANCE;
                if distance > settings.exit_margin && rested {
                    let swing = self.choose_swing(inputs);
                    let stance = 1 - swing;
                    self.swing_side = lateral_side(inputs, swing, stance);
                    let middle = 0.5 * (inputs.sole_positions[0].xy() + inputs.sole_positions[1].xy());
                    let stance_yaw = inputs.sole_yaw[stance];
                    self.swing_yaw = stance_yaw
                        + landing_turn(inputs.capture_point - middle, stance_yaw, settings.max_step_turn, settings.turn_dead_band);
                    self.lift_off_time = now;
                    self.record(StepEvent::CapturePointLeftSupport {
                        time: now,
                        capture_point: inputs.capture_point,
                        signed_distance: distance,
                    });
                    self.record(StepEvent::LiftOff {
                        time: now,
                        sole: swing,
                    });
                    self.phase = StepPhase::Lifting { swing, since: now };
                    return self.swing_command(swing, inputs, settings.step_height);
                }
                StepCommand {
                    in_contact: [true, true],
                    swing: None,
                }
            }
            StepPhase::Lifting { swing, .. } => {
                let height = sole_height(inputs, swing);
                if height >= settings.step_height - lift_tolerance(settings.step_height) {
                    self.record(StepEvent::StepHeightReached {
                        time: now,
                        sole: swing,
                        height,
                    });
                    self.phase = StepPhase::Landing { swing, since: now };
                    return self.swing_command(swing, inputs, 0.0);
                }
                self.swing_command(swing, inputs, settings.step_height)
            }
            StepPhase::Landing { swing, .. } => {
                let lifted_long_enough =
                    now - self.lift_off_time >= settings.min_lift_time - TIME_TOLERANCE;
                let cause = if inputs.sole_normal_forces[swing] >= settings.touchdown_force {
                    Some(TouchdownCause::Force)
                } else if sole_height(inputs, swing) <= settings.touchdown_height {
                    Some(TouchdownCause::Height)
                } else {
                    None
                };
                match cause {
                    Some(cause) if lifted_long_enough => {
                        self.record(StepEvent::Touchdown {
                            time: now,
                            sole: swing,
                            position: inputs.sole_positions[swing],
                            cause,
                        });
                        self.phase = StepPhase::DoubleSupport;
                        self.double_support_since = Some(now);
                        StepCommand {
                            in_contact: [true, true],
                            swing: None,
                        }
                    }
                    _ => self.swing_command(swing, inputs, 0.0),
                }
            }
        }
    }

    /// Command for a swinging sole with the target `height` m above ground.
    fn swing_command(&self, swing: usize, inputs: &StepInputs, height: f64) -> StepCommand {
        let stance = 1 - swing;
        let ground = inputs.sole_positions[stance].z;
        let xy = self.adjusted_target(inputs, stance);
        let mut in_contact = [true, true];
        in_contact[swing] = false;
        StepCommand {
            in_contact,
            swing: Some(SwingTarget {
                sole: swing,
                position: Vector3::new(xy.x, xy.y, ground + height),
                yaw: self.swing_yaw,
                phase: self.phase,
            }),
        }
    }

    /// Vertices (world, m, counter-clockwise) of the region the swing sole's
    /// frame origin may land in while swinging: the set the swing target is
    /// clamped to (see [`SteppingMachine::update`]), {lateral offset on the
    /// swing foot's side ≥ `min_foot_separation`} ∩ {distance ≤
    /// `max_step_length`} around the stance sole, with its arc replaced by
    /// inscribed chords (so every vertex, and so the whole polygon, is
    /// reachable). Meaningful while swinging; in double support it returns
    /// the region for the last swing side. Returns the number of vertices
    /// written ([`LANDING_REGION_VERTICES`]).
    pub fn landing_region(
        &self,
        stance_origin: Vector2<f64>,
        stance_yaw: f64,
        out: &mut [Vector2<f64>; LANDING_REGION_VERTICES],
    ) -> usize {
        let (s, c) = stance_yaw.sin_cos();
        let length = self.settings.max_step_length;
        let first = (self.settings.min_foot_separation / length).asin();
        let span = std::f64::consts::PI - 2.0 * first;
        for (i, vertex) in out.iter_mut().enumerate() {
            // Angles from the stance sole's forward axis toward the swing
            // side; listed so that the loop runs counter-clockwise in world.
            let k = if self.swing_side > 0.0 { i } else { LANDING_REGION_VERTICES - 1 - i };
            let angle = first + span * k as f64 / (LANDING_REGION_VERTICES - 1) as f64;
            let local = Vector2::new(length * angle.cos(), self.swing_side * length * angle.sin());
            *vertex = stance_origin + Vector2::new(c * local.x - s * local.y, s * local.x + c * local.y);
        }
        LANDING_REGION_VERTICES
    }

    /// The sole to lift: the one closest to ξ (the paper's rule), unless
    /// the other sole's step would end at least [`SWING_CHOICE_TOLERANCE`]
    /// nearer to where ξ will be.
    ///
    /// "Where ξ will be" is eq. (12) over `capture_horizon` with the ZMP at
    /// the point of the stance sole nearest to ξ (the best the stance foot
    /// can do): ξ(T) = r_z + (ξ₀ − r_z) e^{ωT}. A step's miss is the distance
    /// from ξ(T) to the target the foot rules let that foot reach. From side
    /// by side this picks the paper's foot. After a step forward, with ξ at
    /// the front foot's toe, lifting that front foot would leave ξ far ahead
    /// of the rear stance foot, and ξ runs away faster than the step can
    /// follow. Lifting the rear foot keeps ξ over the stance toe; the rear
    /// foot then steps past it, as in walking.
    fn choose_swing(&self, inputs: &StepInputs) -> usize {
        let closest = closest_sole(inputs);
        let pendulum = LinearInvertedPendulum { omega: inputs.omega };
        let miss = |swing: usize| {
            let stance = 1 - swing;
            let zmp = inputs.sole_polygons[stance].nearest_point(inputs.capture_point);
            let predicted = pendulum.predict_capture_point(inputs.capture_point, zmp, self.settings.capture_horizon);
            let side = lateral_side(inputs, swing, stance);
            (self.target_toward(inputs, predicted, stance, side) - predicted).norm()
        };
        let other = 1 - closest;
        let (miss_other, miss_closest) = (miss(other), miss(closest));
        // A NaN ω or ξ makes both misses NaN and keeps the paper's foot.
        if miss_other + SWING_CHOICE_TOLERANCE < miss_closest {
            other
        } else {
            closest
        }
    }

    /// ξ moved to the nearest point that satisfies the foot-separation and
    /// step-length rules, world, m.
    fn adjusted_target(&self, inputs: &StepInputs, stance: usize) -> Vector2<f64> {
        self.target_toward(inputs, inputs.capture_point, stance, self.swing_side)
    }

    /// `goal` (world, m) moved to the nearest point a swing foot on `side`
    /// of the stance sole may land on, world, m.
    fn target_toward(&self, inputs: &StepInputs, goal: Vector2<f64>, stance: usize, side: f64) -> Vector2<f64> {
        let origin = inputs.sole_positions[stance].xy();
        let (s, c) = inputs.sole_yaw[stance].sin_cos();
        let w = goal - origin;
        // World → stance frame (rotation by −yaw): x forward, y left of the
        // stance sole.
        let local = Vector2::new(c * w.x + s * w.y, -s * w.x + c * w.y);
        let clamped = clamp_step(
            local,
            side,
            self.settings.min_foot_separation,
            self.settings.max_step_length,
        );
        origin + Vector2::new(c * clamped.x - s * clamped.y, s * clamped.x + c * clamped.y)
    }
}

/// Vertices of [`SteppingMachine::landing_region`].
pub const LANDING_REGION_VERTICES: usize = 5;

/// How much nearer to ξ the far sole must be able to land before it is
/// chosen over the closest one, m.
pub const SWING_CHOICE_TOLERANCE: f64 = 0.02;

/// ξ headings further than this from the stance sole's forward axis (60°)
/// do not turn the step: a step sideways or backward keeps its heading.
pub const TURN_CONE: f64 = 1.05;

/// How much a step turns the swing sole's heading, rad (counter-clockwise
/// positive), from `direction` (world, m: ξ relative to the feet's
/// midpoint at lift-off) and the stance sole's heading `stance_yaw` (rad).
///
/// Feet that keep their heading can face a ball across the body only with
/// the chest's yaw, and each step past the other foot twists the body
/// further. Turning the landing sole toward where ξ goes lets the body turn
/// over the steps. The turn is the angle between ξ's
/// heading and the stance sole's, less `dead_band`, at most `max_turn`;
/// zero when ξ is within `dead_band` of straight ahead, beyond
/// [`TURN_CONE`], or at the midpoint.
pub fn landing_turn(direction: Vector2<f64>, stance_yaw: f64, max_turn: f64, dead_band: f64) -> f64 {
    if direction.norm_squared() < 1e-12 {
        return 0.0;
    }
    let relative = direction.y.atan2(direction.x) - stance_yaw;
    let relative = relative.sin().atan2(relative.cos());
    if relative.abs() >= TURN_CONE {
        return 0.0;
    }
    (relative.abs() - dead_band).clamp(0.0, max_turn).copysign(relative)
}

/// Swing sole height above the stance sole ("ground z"), m.
fn sole_height(inputs: &StepInputs, swing: usize) -> f64 {
    inputs.sole_positions[swing].z - inputs.sole_positions[1 - swing].z
}

/// Sole whose frame origin is horizontally closest to ξ (0 on a tie).
fn closest_sole(inputs: &StepInputs) -> usize {
    let d0 = (inputs.sole_positions[0].xy() - inputs.capture_point).norm_squared();
    let d1 = (inputs.sole_positions[1].xy() - inputs.capture_point).norm_squared();
    if d1 < d0 {
        1
    } else {
        0
    }
}

/// +1 if the swing sole is left of the stance sole (in the stance frame),
/// −1 if right. Coincident frames cannot happen with two feet on the ground;
/// fall back to "sole 1 is the left one".
fn lateral_side(inputs: &StepInputs, swing: usize, stance: usize) -> f64 {
    let w = inputs.sole_positions[swing].xy() - inputs.sole_positions[stance].xy();
    let (s, c) = inputs.sole_yaw[stance].sin_cos();
    let lateral = -s * w.x + c * w.y;
    if lateral > 1e-6 {
        1.0
    } else if lateral < -1e-6 {
        -1.0
    } else if swing == 1 {
        1.0
    } else {
        -1.0
    }
}

/// Projection of `p` (stance frame, m) onto {side·y ≥ min_sep} ∩ {|p| ≤ max_len}
/// (a convex set, non-empty because max_len > min_sep ≥ 0).
///
/// The projection onto an intersection of two convex sets is the projection
/// onto one of them if that lands in the other, and otherwise lies on both
/// boundaries (here: one of the two corner points).
fn clamp_step(p: Vector2<f64>, side: f64, min_sep: f64, max_len: f64) -> Vector2<f64> {
    // Work with u = lateral distance toward the swing foot's own side.
    let x = p.x;
    let u = side * p.y;
    let in_half = |u: f64| u >= min_sep;
    let in_disk = |x: f64, u: f64| x * x + u * u <= max_len * max_len;
    let norm = (x * x + u * u).sqrt();
    let (x, u) = if in_half(u) && norm <= max_len {
        (x, u)
    } else if norm > max_len && in_half(u * max_len / norm) {
        // Radial projection onto the disk already satisfies the separation.
        (x * max_len / norm, u * max_len / norm)
    } else if in_disk(x, u.max(min_sep)) {
        // Projection onto the half-plane lies within reach.
        (x, u.max(min_sep))
    } else {
        // Nearest of the two points where both boundaries meet.
        let corner = (max_len * max_len - min_sep * min_sep).max(0.0).sqrt();
        (corner.copysign(x), min_sep)
    };
    Vector2::new(x, side * u)
}
