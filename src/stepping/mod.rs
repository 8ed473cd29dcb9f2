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

mod capture_bound;
mod geometry;
mod recenter;
mod settings;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

pub use capture_bound::CaptureModel;
pub use geometry::{landing_region, landing_turn, side_of, LANDING_REGION_VERTICES, SWING_CHOICE_TOLERANCE, TURN_CONE};
pub use recenter::{CapturePointHold, RecenterSettings};
pub use settings::{SteppingError, SteppingSettings};

use self::recenter::{Nominal, Placement, Stage};

use self::geometry::{centre_of, clamp_step, closest_sole, lateral_side, sole_height};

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
    /// Each sole's own footprint, world, m, indexed by sole: to choose the
    /// swing foot, and for the return to the nominal stance.
    pub sole_polygons: [&'a ConvexPolygon; 2],
    /// LIP eigenfrequency ω = √(g / z_c), 1/s, for the prediction (12).
    pub omega: f64,
    /// Horizontal CoM, world, m (read by the return to the nominal stance).
    pub com: Vector2<f64>,
    /// Horizontal CoM velocity, world, m/s (the same).
    pub com_velocity: Vector2<f64>,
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
    /// While the robot returns to its nominal stance, where ξ is to be held
    /// instead of the extended polygon; `None` otherwise.
    pub hold: Option<CapturePointHold>,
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
    /// Sole `sole` was still below step height (`height` m above the
    /// ground) `max_lift_time` after lift-off: the target moves down anyway.
    LiftTimedOut {
        /// Time, s.
        time: f64,
        /// Swing sole index.
        sole: usize,
        /// Measured height above the stance sole, m.
        height: f64,
    },
    /// At rest off the nominal stance, a recentering step of sole `sole` to
    /// `target` (world, m) starts with a weight shift over the other sole.
    RecenterStarted {
        /// Time, s.
        time: f64,
        /// Sole that will step.
        sole: usize,
        /// Where its frame origin goes, m.
        target: Vector2<f64>,
    },
    /// The robot is back in its nominal stance with ξ between the feet, at rest.
    Recentered {
        /// Time, s.
        time: f64,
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
            | StepEvent::LiftTimedOut { time, .. }
            | StepEvent::RecenterStarted { time, .. }
            | StepEvent::Recentered { time }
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
    /// The return to the nominal stance: its stage, since when the CoM has
    /// been at rest, the nominal stance (taken at the first update) and the
    /// target of a recentering step.
    stage: Stage,
    rest_since: Option<f64>,
    nominal: Option<Nominal>,
    placement: Option<Placement>,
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
            stage: Stage::Idle,
            rest_since: None,
            nominal: None,
            placement: None,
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
        self.stage = Stage::Idle;
        self.rest_since = None;
        self.nominal = None;
        self.placement = None;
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
        if self.nominal.is_none() {
            self.nominal = Some(Nominal::of(inputs));
        }
        match self.phase {
            StepPhase::DoubleSupport => self.double_support(inputs),
            StepPhase::Lifting { swing, since } => self.lifting(inputs, swing, since),
            StepPhase::Landing { swing, .. } => self.landing(inputs, swing),
        }
    }

    fn double_support(&mut self, inputs: &StepInputs) -> StepCommand {
        let now = inputs.time;
        let settings = self.settings;
        let since = *self.double_support_since.get_or_insert(now);
        let distance = inputs.support_polygon.signed_distance(inputs.capture_point);
        let rested = now - since >= settings.min_double_support_time - TIME_TOLERANCE;
        if distance > settings.exit_margin && rested {
            let swing = self.choose_swing(inputs);
            let stance = 1 - swing;
            self.swing_side = lateral_side(inputs, swing, stance);
            let middle = 0.5 * (inputs.sole_positions[0].xy() + inputs.sole_positions[1].xy());
            let stance_yaw = inputs.sole_yaw[stance];
            self.swing_yaw =
                stance_yaw + landing_turn(inputs.capture_point - middle, stance_yaw, settings.max_step_turn, settings.turn_dead_band);
            self.stage = Stage::Idle;
            self.placement = None;
            self.record(StepEvent::CapturePointLeftSupport { time: now, capture_point: inputs.capture_point, signed_distance: distance });
            return self.lift_off(inputs, swing);
        }
        let hold = match settings.recenter {
            Some(recenter) => self.recenter(inputs, &recenter, distance, rested),
            None => None,
        };
        if let Stage::Stepping { swing } = self.stage {
            return self.lift_off(inputs, swing);
        }
        StepCommand { in_contact: [true, true], swing: None, hold }
    }

    /// Sole `swing` leaves the ground now.
    fn lift_off(&mut self, inputs: &StepInputs, swing: usize) -> StepCommand {
        if let (Stage::Stepping { .. }, Some(placement)) = (self.stage, self.placement) {
            self.swing_side = lateral_side(inputs, swing, 1 - swing);
            self.swing_yaw = placement.yaw;
        }
        self.lift_off_time = inputs.time;
        self.rest_since = None;
        self.record(StepEvent::LiftOff { time: inputs.time, sole: swing });
        self.phase = StepPhase::Lifting { swing, since: inputs.time };
        self.swing_command(swing, inputs, self.settings.step_height)
    }

    /// The return to the nominal stance, in double support: returns where ξ
    /// is to be held; a recentering step that may lift off now leaves the
    /// stage at `Stepping`.
    fn recenter(&mut self, inputs: &StepInputs, recenter: &RecenterSettings, support_distance: f64, rested: bool) -> Option<CapturePointHold> {
        let now = inputs.time;
        let at_rest = inputs.com_velocity.norm() < recenter.rest_speed && support_distance < 0.0;
        self.rest_since = if at_rest { Some(self.rest_since.unwrap_or(now)) } else { None };
        let off_centre = |inputs: &StepInputs| (inputs.capture_point - centre_of(inputs)).amax() - recenter.centre_tolerance;
        match self.stage {
            Stage::Idle => {
                let settled = self.rest_since.is_some_and(|t| now - t >= recenter.rest_time - TIME_TOLERANCE);
                let nominal = self.nominal?;
                if !settled {
                    return None;
                }
                if nominal.is_off(inputs, recenter) {
                    let swing = nominal.best_swing(inputs, inputs.com);
                    let placement = nominal.placement(inputs, swing);
                    self.placement = Some(placement);
                    let start = inputs.sole_polygons[1 - swing].signed_distance(inputs.capture_point);
                    self.stage = Stage::Shifting { swing, since: now, start };
                    self.record(StepEvent::RecenterStarted { time: now, sole: swing, target: placement.position });
                    Some(CapturePointHold::Sole(1 - swing))
                } else if off_centre(inputs) > 0.0 {
                    self.stage = Stage::Centering { since: now, start: off_centre(inputs) };
                    Some(CapturePointHold::Centre)
                } else {
                    None
                }
            }
            Stage::Shifting { swing, since, start } => {
                let stance = 1 - swing;
                let distance = inputs.sole_polygons[stance].signed_distance(inputs.capture_point);
                if distance <= -recenter.shift_margin && rested {
                    self.stage = Stage::Stepping { swing };
                } else if now - since > recenter.max_shift_time || distance > start + recenter.abort_distance {
                    self.give_up();
                    return None;
                }
                Some(CapturePointHold::Sole(stance))
            }
            Stage::Centering { since, start } => {
                let off = off_centre(inputs);
                // Done within half the tolerance, nearly still: a centring
                // that stopped at the tolerance would start again at once.
                if off <= -0.5 * recenter.centre_tolerance && inputs.com_velocity.norm() < 0.5 * recenter.rest_speed {
                    self.give_up();
                    self.record(StepEvent::Recentered { time: now });
                    return None;
                }
                if now - since > recenter.max_shift_time || off > start.max(0.0) + recenter.abort_distance {
                    self.give_up();
                    return None;
                }
                Some(CapturePointHold::Centre)
            }
            Stage::Stepping { swing } => Some(CapturePointHold::Sole(1 - swing)),
        }
    }

    /// A recentering step in the air whose stance sole ξ has left (a push
    /// came) becomes a step toward ξ.
    fn recenter_interrupted(&mut self, inputs: &StepInputs, swing: usize) {
        let (Stage::Stepping { .. }, Some(recenter)) = (self.stage, self.settings.recenter) else { return };
        if inputs.sole_polygons[1 - swing].signed_distance(inputs.capture_point) > recenter.abort_distance {
            self.give_up();
        }
    }

    /// Back to waiting for the next rest.
    fn give_up(&mut self) {
        self.stage = Stage::Idle;
        self.rest_since = None;
        self.placement = None;
    }

    fn lifting(&mut self, inputs: &StepInputs, swing: usize, since: f64) -> StepCommand {
        self.recenter_interrupted(inputs, swing);
        let now = inputs.time;
        let settings = self.settings;
        let height = sole_height(inputs, swing);
        let reached = height >= settings.step_height - lift_tolerance(settings.step_height);
        // A leg that cannot lift in time (torque-limited, or at full
        // stretch) must not hold the machine in the air: past
        // `max_lift_time` the foot comes down where it can.
        let timed_out = now - since >= settings.max_lift_time - TIME_TOLERANCE;
        if reached || timed_out {
            self.record(if reached {
                StepEvent::StepHeightReached { time: now, sole: swing, height }
            } else {
                StepEvent::LiftTimedOut { time: now, sole: swing, height }
            });
            self.phase = StepPhase::Landing { swing, since: now };
            return self.swing_command(swing, inputs, 0.0);
        }
        self.swing_command(swing, inputs, settings.step_height)
    }

    fn landing(&mut self, inputs: &StepInputs, swing: usize) -> StepCommand {
        self.recenter_interrupted(inputs, swing);
        let now = inputs.time;
        let settings = self.settings;
        let lifted_long_enough = now - self.lift_off_time >= settings.min_lift_time - TIME_TOLERANCE;
        let cause = if inputs.sole_normal_forces[swing] >= settings.touchdown_force {
            Some(TouchdownCause::Force)
        } else if sole_height(inputs, swing) <= settings.touchdown_height {
            Some(TouchdownCause::Height)
        } else {
            None
        };
        match cause {
            Some(cause) if lifted_long_enough => {
                self.record(StepEvent::Touchdown { time: now, sole: swing, position: inputs.sole_positions[swing], cause });
                self.phase = StepPhase::DoubleSupport;
                self.double_support_since = Some(now);
                self.rest_since = None;
                if matches!(self.stage, Stage::Stepping { .. }) {
                    let start = (inputs.capture_point - centre_of(inputs)).amax();
                    self.stage = Stage::Centering { since: now, start };
                    self.placement = None;
                    return StepCommand { in_contact: [true, true], swing: None, hold: Some(CapturePointHold::Centre) };
                }
                StepCommand { in_contact: [true, true], swing: None, hold: None }
            }
            _ => self.swing_command(swing, inputs, 0.0),
        }
    }

    /// Command for a swinging sole with the target `height` m above ground:
    /// ξ (adjusted) for a step that catches ξ, the nominal placement for a
    /// recentering step (ξ then held over the stance sole).
    fn swing_command(&self, swing: usize, inputs: &StepInputs, height: f64) -> StepCommand {
        let stance = 1 - swing;
        let ground = inputs.sole_positions[stance].z;
        let (xy, yaw, hold) = match (self.stage, self.placement) {
            (Stage::Stepping { .. }, Some(placement)) => (placement.position, placement.yaw, Some(CapturePointHold::Sole(stance))),
            _ => (self.adjusted_target(inputs, stance), self.swing_yaw, None),
        };
        let mut in_contact = [true, true];
        in_contact[swing] = false;
        StepCommand {
            in_contact,
            swing: Some(SwingTarget { sole: swing, position: Vector3::new(xy.x, xy.y, ground + height), yaw, phase: self.phase }),
            hold,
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
        landing_region(&self.settings, stance_origin, stance_yaw, self.swing_side, out)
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

