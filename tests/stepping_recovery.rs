//! The stepping machine's push-recovery parts with scripted inputs: a lift
//! that cannot reach its height, and the return to the nominal stance.
//!
//! Sole 0 is the right foot, sole 1 the left, flat ground at z = 0, yaw 0.

use nalgebra::{Vector2, Vector3};
use stepstack::balance::ConvexPolygon;
use stepstack::stepping::{CapturePointHold, RecenterSettings, StepCommand, StepEvent, StepInputs, StepPhase, SteppingMachine, SteppingSettings};

const OMEGA: f64 = 3.48;

fn footprint(origin: Vector3<f64>, sole: usize) -> ConvexPolygon {
    let (lo, hi) = if sole == 0 { (-0.075, 0.056) } else { (-0.056, 0.075) };
    ConvexPolygon::from_box(origin.x - 0.1, origin.x + 0.13, origin.y + lo, origin.y + hi).unwrap()
}

/// A scripted robot: soles, ξ, the CoM's speed; the support polygon follows
/// the last command's contacts.
struct Script {
    machine: SteppingMachine,
    soles: [Vector3<f64>; 2],
    forces: [f64; 2],
    in_contact: [bool; 2],
    time: f64,
}

impl Script {
    fn new(settings: SteppingSettings) -> Script {
        Script {
            machine: SteppingMachine::new(settings).unwrap(),
            soles: [Vector3::new(0.0, -0.095, 0.0), Vector3::new(0.0, 0.095, 0.0)],
            forces: [290.0; 2],
            in_contact: [true; 2],
            time: 0.0,
        }
    }

    /// One tick at `time` with ξ at `xi` and the CoM at `com` moving at `speed` (m/s, along x).
    fn tick(&mut self, time: f64, xi: Vector2<f64>, com: Vector2<f64>, speed: f64) -> StepCommand {
        self.time = time;
        let feet = [footprint(self.soles[0], 0), footprint(self.soles[1], 1)];
        let corners: Vec<Vector2<f64>> = (0..2).filter(|&s| self.in_contact[s]).flat_map(|s| feet[s].vertices().to_vec()).collect();
        let support = ConvexPolygon::convex_hull(&corners).unwrap();
        let command = self.machine.update(&StepInputs {
            time,
            capture_point: xi,
            sole_positions: self.soles,
            sole_yaw: [0.0; 2],
            sole_normal_forces: self.forces,
            support_polygon: &support,
            sole_polygons: [&feet[0], &feet[1]],
            omega: OMEGA,
            com,
            com_velocity: Vector2::new(speed, 0.0),
        });
        self.in_contact = command.in_contact;
        command
    }

    fn events(&self) -> Vec<StepEvent> {
        self.machine.events().to_vec()
    }
}

#[test]
fn a_swing_that_cannot_reach_its_height_still_lands_and_leaves_the_lift_phase() {
    let settings = SteppingSettings { min_double_support_time: 0.0, ..SteppingSettings::default() };
    let mut s = Script::new(settings);
    let xi = Vector2::new(0.25, -0.12);
    s.tick(0.0, xi, Vector2::zeros(), 0.0);
    assert!(matches!(s.machine.phase(), StepPhase::Lifting { swing: 0, .. }));
    // The foot rises to 1 cm and no higher (step height 5 cm): still lifting
    // just before the limit, landing from it on.
    s.soles[0].z = 0.01;
    s.forces[0] = 0.0;
    s.tick(settings.max_lift_time - 0.001, xi, Vector2::zeros(), 0.0);
    assert!(matches!(s.machine.phase(), StepPhase::Lifting { .. }));
    let command = s.tick(settings.max_lift_time, xi, Vector2::zeros(), 0.0);
    assert!(matches!(s.machine.phase(), StepPhase::Landing { swing: 0, .. }), "{:?}", s.machine.phase());
    assert_eq!(command.swing.expect("still swinging").position.z, 0.0, "the target is on the ground");
    assert!(matches!(s.events().last(), Some(StepEvent::LiftTimedOut { sole: 0, height, .. }) if (*height - 0.01).abs() < 1e-12));
    // It comes down where it can and the machine goes on.
    s.soles[0] = Vector3::new(0.12, -0.1, 0.002);
    s.tick(settings.max_lift_time + 0.05, xi, Vector2::zeros(), 0.0);
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
}

#[test]
fn max_lift_time_must_be_positive() {
    let bad = SteppingSettings { max_lift_time: 0.0, ..SteppingSettings::default() };
    assert!(bad.validate().is_err());
    let bad = SteppingSettings { recenter: Some(RecenterSettings { rest_time: -1.0, ..RecenterSettings::default() }), ..SteppingSettings::default() };
    assert!(bad.validate().is_err());
}

fn recentering() -> SteppingSettings {
    SteppingSettings { recenter: Some(RecenterSettings::default()), ..SteppingSettings::default() }
}

/// After a step the left foot is 0.2 m ahead; at rest the robot shifts its
/// weight over the front foot, steps the rear foot beside it at the nominal
/// spacing (0.19 m, parallel), then brings ξ between the feet.
#[test]
fn at_rest_off_the_nominal_stance_the_robot_steps_back_to_it() {
    let mut s = Script::new(recentering());
    let recenter = RecenterSettings::default();
    let centre = Vector2::new(0.015, 0.0);
    s.tick(0.0, centre, centre, 0.0);
    s.soles[1] = Vector3::new(0.2, 0.095, 0.0);
    // Moving: nothing happens.
    let mid = Vector2::new(0.115, 0.0);
    for k in 1..100 {
        let command = s.tick(k as f64 * 0.01, mid, mid, 0.1);
        assert_eq!(command.hold, None);
    }
    // At rest for rest_time: the shift starts over the front (left) foot,
    // since the rear foot's step brings the feet's middle nearest the CoM.
    let rest = 1.0;
    s.tick(rest, mid, mid, 0.0);
    let command = s.tick(rest + recenter.rest_time, mid, mid, 0.0);
    assert_eq!(command.hold, Some(CapturePointHold::Sole(1)));
    assert_eq!(command.in_contact, [true, true], "no lift-off before ξ is over the stance sole");
    match s.events().last() {
        Some(StepEvent::RecenterStarted { sole: 0, target, .. }) => assert!((target - Vector2::new(0.2, -0.095)).norm() < 1e-12, "{target}"),
        other => panic!("expected the recentering to start, got {other:?}"),
    }
    // ξ over the left sole, 2 cm inside it: the right foot lifts toward its
    // nominal place, ξ still held over the left sole.
    let over_left = Vector2::new(0.215, 0.095);
    let command = s.tick(rest + 0.5, over_left, over_left, 0.0);
    assert_eq!(command.in_contact, [false, true]);
    let target = command.swing.expect("a recentering step");
    assert!((target.position.xy() - Vector2::new(0.2, -0.095)).norm() < 1e-12, "{}", target.position);
    assert_eq!(target.yaw, 0.0);
    assert_eq!(command.hold, Some(CapturePointHold::Sole(1)));
    // Lift, land: then ξ is brought between the feet.
    s.soles[0].z = 0.05;
    s.tick(rest + 0.6, over_left, over_left, 0.0);
    s.soles[0] = Vector3::new(0.2, -0.095, 0.0);
    s.forces[0] = 300.0;
    let command = s.tick(rest + 0.7, over_left, over_left, 0.0);
    assert_eq!(command.hold, Some(CapturePointHold::Centre));
    let middle = Vector2::new(0.215, 0.0);
    let command = s.tick(rest + 1.2, middle, middle, 0.0);
    assert_eq!(command.hold, None);
    assert!(matches!(s.events().last(), Some(StepEvent::Recentered { .. })));
    // Back in the nominal stance and centred: nothing more to do.
    for k in 0..100 {
        assert_eq!(s.tick(rest + 1.3 + k as f64 * 0.01, middle, middle, 0.0).hold, None);
    }
}

#[test]
fn a_push_during_the_weight_shift_gives_it_up_and_a_step_toward_the_capture_point_follows() {
    let mut s = Script::new(recentering());
    s.tick(0.0, Vector2::zeros(), Vector2::zeros(), 0.0);
    s.soles[1] = Vector3::new(0.2, 0.095, 0.0);
    let mid = Vector2::new(0.115, 0.0);
    s.tick(1.0, mid, mid, 0.0);
    assert_eq!(s.tick(1.2, mid, mid, 0.0).hold, Some(CapturePointHold::Sole(1)));
    // A push backward and to the right: ξ moves away from the left sole.
    let pushed = Vector2::new(0.05, -0.06);
    assert_eq!(s.tick(1.25, pushed, mid, 0.3).hold, None, "the shift is given up");
    // ξ leaves the support: the usual step toward it, aimed at ξ.
    let out = Vector2::new(-0.2, -0.1);
    let command = s.tick(1.3, out, mid, 0.5);
    assert_ne!(command.in_contact, [true, true]);
    let events = s.events();
    assert!(matches!(events[events.len() - 2..], [StepEvent::CapturePointLeftSupport { .. }, StepEvent::LiftOff { .. }]), "{events:?}");
    assert_eq!(command.hold, None);
}

#[test]
fn a_push_during_a_recentering_step_turns_it_into_a_step_toward_the_capture_point() {
    let mut s = Script::new(recentering());
    s.tick(0.0, Vector2::zeros(), Vector2::zeros(), 0.0);
    s.soles[1] = Vector3::new(0.2, 0.095, 0.0);
    let mid = Vector2::new(0.115, 0.0);
    s.tick(1.0, mid, mid, 0.0);
    s.tick(1.2, mid, mid, 0.0);
    let over_left = Vector2::new(0.215, 0.095);
    let command = s.tick(1.5, over_left, over_left, 0.0);
    assert!((command.swing.expect("lifting").position.xy() - Vector2::new(0.2, -0.095)).norm() < 1e-12);
    // A push forward: ξ leaves the left sole by 10 cm; the swing goes to ξ
    // (within the step rules: 0.16 m right of the left sole), no hold.
    let pushed = Vector2::new(0.45, -0.05);
    let command = s.tick(1.55, pushed, over_left, 0.6);
    let target = command.swing.expect("still swinging");
    assert!((target.position.xy() - Vector2::new(0.45, 0.095 - 0.16)).norm() < 1e-9, "{}", target.position);
    assert_eq!(command.hold, None);
}
