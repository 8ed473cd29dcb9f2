//! The stepping state machine (paper Section IV-C) with scripted inputs.
//!
//! Convention in these tests: sole 0 is the right foot (y = −0.095 m), sole
//! 1 the left foot (y = +0.095 m), flat ground at z = 0.

use nalgebra::{Vector2, Vector3};
use stepstack::balance::ConvexPolygon;
use stepstack::stepping::{
    landing_turn, StepCommand, StepEvent, StepInputs, StepPhase, SteppingError, SteppingMachine,
    SteppingSettings, TouchdownCause, EVENT_LOG_CAPACITY, TURN_CONE,
};

const RIGHT: usize = 0;
const LEFT: usize = 1;

/// ω = √(g / z_c) for HRP-2's CoM height in half-sitting, 1/s.
const OMEGA: f64 = 3.48;

fn v2(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// World corners of an HRP-2-like sole (x −0.100..0.130, y −0.075..0.056 for
/// the right foot, mirrored for the left) at `origin`, yaw 0.
fn corners(origin: Vector3<f64>, sole: usize) -> [Vector2<f64>; 4] {
    let (lo, hi) = if sole == RIGHT {
        (-0.075, 0.056)
    } else {
        (-0.056, 0.075)
    };
    let o = origin.xy();
    [
        o + v2(-0.1, lo),
        o + v2(0.13, lo),
        o + v2(0.13, hi),
        o + v2(-0.1, hi),
    ]
}

fn double_support(soles: &[Vector3<f64>; 2]) -> ConvexPolygon {
    let mut pts = [Vector2::zeros(); 8];
    pts[..4].copy_from_slice(&corners(soles[0], 0));
    pts[4..].copy_from_slice(&corners(soles[1], 1));
    ConvexPolygon::convex_hull(&pts).expect("hull")
}

fn single_support(soles: &[Vector3<f64>; 2], sole: usize) -> ConvexPolygon {
    ConvexPolygon::convex_hull(&corners(soles[sole], sole)).expect("hull")
}

/// Each sole's own footprint, indexed by sole.
fn footprints(soles: &[Vector3<f64>; 2]) -> [ConvexPolygon; 2] {
    [single_support(soles, 0), single_support(soles, 1)]
}

/// A scripted world: soles, forces, ξ; builds the support polygon the way
/// the controller would (hull of the soles in contact per the last command).
struct Script {
    machine: SteppingMachine,
    soles: [Vector3<f64>; 2],
    forces: [f64; 2],
    in_contact: [bool; 2],
}

impl Script {
    fn new(settings: SteppingSettings) -> Self {
        Self {
            machine: SteppingMachine::new(settings).expect("valid settings"),
            soles: [
                Vector3::new(0.0, -0.095, 0.0),
                Vector3::new(0.0, 0.095, 0.0),
            ],
            forces: [290.0, 290.0],
            in_contact: [true, true],
        }
    }

    fn tick(&mut self, time: f64, xi: Vector2<f64>) -> StepCommand {
        let poly = match self.in_contact {
            [true, true] => double_support(&self.soles),
            [true, false] => single_support(&self.soles, 0),
            _ => single_support(&self.soles, 1),
        };
        let feet = footprints(&self.soles);
        let cmd = self.machine.update(&StepInputs {
            time,
            capture_point: xi,
            sole_positions: self.soles,
            sole_yaw: [0.0, 0.0],
            sole_normal_forces: self.forces,
            support_polygon: &poly,
            sole_polygons: [&feet[0], &feet[1]],
            omega: OMEGA,
            com: Vector2::zeros(),
            com_velocity: Vector2::zeros(),
        });
        self.in_contact = cmd.in_contact;
        cmd
    }
}

fn count_lift_offs(m: &SteppingMachine) -> usize {
    m.events()
        .iter()
        .filter(|e| matches!(e, StepEvent::LiftOff { .. }))
        .count()
}

#[test]
fn stays_in_double_support_while_capture_point_inside() {
    let mut s = Script::new(SteppingSettings::default());
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        // ξ wanders inside the 0.23 × 0.34 m double-support box, ≥ 1 cm in.
        let xi = v2(0.015 + 0.1 * (t * 3.0).sin(), 0.15 * (t * 2.0).cos());
        let cmd = s.tick(t, xi);
        assert_eq!(cmd.in_contact, [true, true]);
        assert!(cmd.swing.is_none());
    }
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    assert!(s.machine.events().is_empty());
}

/// ξ leaving in front-right lifts the right sole (0); front-left the left
/// sole (1). Lift-off target: (ξ, ground + 0.05 m), exact to 1e-12 m.
#[test]
fn capture_point_leaving_picks_the_closest_sole() {
    for (xi, swing) in [(v2(0.25, -0.12), RIGHT), (v2(0.25, 0.12), LEFT)] {
        let mut s = Script::new(SteppingSettings::default());
        s.tick(0.0, v2(0.0, 0.0));
        let cmd = s.tick(0.3, xi);
        assert_eq!(s.machine.phase(), StepPhase::Lifting { swing, since: 0.3 });
        assert_eq!(s.machine.swing_sole(), Some(swing));
        let mut expect_contact = [true, true];
        expect_contact[swing] = false;
        assert_eq!(cmd.in_contact, expect_contact);
        let target = cmd.swing.expect("swing target");
        assert_eq!(target.sole, swing);
        assert!((target.position - Vector3::new(xi.x, xi.y, 0.05)).amax() < 1e-12);
        assert!(matches!(target.phase, StepPhase::Lifting { .. }));
        match s.machine.events() {
            [StepEvent::CapturePointLeftSupport {
                time,
                capture_point,
                signed_distance,
            }, StepEvent::LiftOff { time: t2, sole }] => {
                assert_eq!((*time, *t2, *sole), (0.3, 0.3, swing));
                assert_eq!(*capture_point, xi);
                assert!(*signed_distance > 0.0);
            }
            other => panic!("unexpected events {other:?}"),
        }
    }
}

/// Full step: lift (target follows ξ at step height), landing at 0.045 m
/// (5 mm tolerance below 0.05 m), touchdown by force after min_lift_time;
/// no new step while swinging even with ξ far out; events carry times.
#[test]
fn lift_landing_touchdown_by_force() {
    let mut s = Script::new(SteppingSettings::default());
    s.tick(0.0, v2(0.0, 0.0));
    s.tick(0.3, v2(0.25, -0.12));
    s.forces[RIGHT] = 0.0;
    // Rising: target tracks ξ at z = 0.05; ξ far out of the stance foot
    // polygon does not start another step.
    s.soles[RIGHT].z = 0.02;
    let cmd = s.tick(0.31, v2(0.30, -0.13));
    assert!(
        matches!(s.machine.phase(), StepPhase::Lifting { swing: RIGHT, since } if since == 0.3)
    );
    let t = cmd.swing.expect("target");
    assert!((t.position - Vector3::new(0.30, -0.13, 0.05)).amax() < 1e-12);
    s.soles[RIGHT].z = 0.0449;
    s.tick(0.32, v2(0.31, -0.13));
    assert!(matches!(s.machine.phase(), StepPhase::Lifting { .. }));
    // Height reached (within 5 mm): the target drops to the ground.
    s.soles[RIGHT].z = 0.0451;
    let cmd = s.tick(0.33, v2(0.32, -0.13));
    assert_eq!(
        s.machine.phase(),
        StepPhase::Landing {
            swing: RIGHT,
            since: 0.33
        }
    );
    let t = cmd.swing.expect("target");
    assert!((t.position - Vector3::new(0.32, -0.13, 0.0)).amax() < 1e-12);
    assert_eq!(cmd.in_contact, [false, true]);
    // Early force spike (0.08 s after lift-off < min_lift_time 0.1 s): ignored.
    s.forces[RIGHT] = 500.0;
    s.soles[RIGHT].z = 0.01;
    s.tick(0.38, v2(0.32, -0.13));
    assert!(matches!(s.machine.phase(), StepPhase::Landing { .. }));
    // Force below the 100 N threshold at 1 cm height: still landing.
    s.forces[RIGHT] = 99.0;
    s.tick(0.42, v2(0.32, -0.13));
    assert!(matches!(s.machine.phase(), StepPhase::Landing { .. }));
    assert_eq!(count_lift_offs(&s.machine), 1);
    // Touchdown by force.
    s.forces[RIGHT] = 150.0;
    s.soles[RIGHT] = Vector3::new(0.32, -0.13, 0.008);
    let cmd = s.tick(0.45, v2(0.32, -0.13));
    assert_eq!(cmd.in_contact, [true, true]);
    assert!(cmd.swing.is_none());
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    let times: Vec<f64> = s.machine.events().iter().map(|e| e.time()).collect();
    assert_eq!(times, vec![0.3, 0.3, 0.33, 0.45]);
    match s.machine.events()[3] {
        StepEvent::Touchdown {
            time,
            sole,
            position,
            cause,
        } => {
            assert_eq!((time, sole, cause), (0.45, RIGHT, TouchdownCause::Force));
            assert_eq!(position, Vector3::new(0.32, -0.13, 0.008));
        }
        e => panic!("expected touchdown, got {e:?}"),
    }
    assert!(
        matches!(s.machine.events()[2], StepEvent::StepHeightReached { sole: RIGHT, height, .. } if (height - 0.0451).abs() < 1e-12)
    );
}

/// Touchdown by height: no force reading, sole down to 2 mm (< 3 mm).
#[test]
fn touchdown_by_height() {
    let mut s = Script::new(SteppingSettings::default());
    s.tick(0.0, v2(0.0, 0.0));
    s.tick(0.25, v2(0.25, 0.12));
    assert_eq!(s.machine.swing_sole(), Some(LEFT));
    s.forces = [580.0, 0.0];
    s.soles[LEFT].z = 0.05;
    s.tick(0.30, v2(0.25, 0.12));
    assert!(matches!(
        s.machine.phase(),
        StepPhase::Landing { swing: LEFT, .. }
    ));
    s.soles[LEFT].z = 0.0035;
    s.tick(0.40, v2(0.25, 0.12));
    assert!(matches!(s.machine.phase(), StepPhase::Landing { .. }));
    s.soles[LEFT].z = 0.002;
    s.tick(0.41, v2(0.25, 0.12));
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    assert!(matches!(
        s.machine.events().last(),
        Some(StepEvent::Touchdown { sole: LEFT, cause: TouchdownCause::Height, time, .. }) if *time == 0.41
    ));
}

/// min_double_support_time (0.2 s) counts from the start and from each
/// touchdown; after a touchdown, ξ leaving the new polygon starts a second
/// step (here with the other foot).
#[test]
fn min_double_support_time_and_second_step() {
    let mut s = Script::new(SteppingSettings::default());
    // From start (t = 0): ξ outside at 0.05 s and 0.199 s does not trigger.
    s.tick(0.0, v2(0.5, -0.1));
    s.tick(0.05, v2(0.5, -0.1));
    s.tick(0.199, v2(0.5, -0.1));
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    s.tick(0.2, v2(0.25, -0.12));
    assert_eq!(s.machine.swing_sole(), Some(RIGHT));
    // Swing quickly and land at (0.25, −0.12) at t = 0.5.
    s.soles[RIGHT].z = 0.05;
    s.tick(0.3, v2(0.25, -0.12));
    s.soles[RIGHT] = Vector3::new(0.25, -0.12, 0.0);
    s.forces[RIGHT] = 300.0;
    s.tick(0.5, v2(0.25, -0.12));
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    // ξ inside the new double support: nothing.
    s.tick(0.6, v2(0.2, 0.0));
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    // ξ leaves the new polygon to the left at 0.65 s (closer to the left
    // sole: 0.22 m vs 0.38 m): too early (0.15 s after touchdown).
    let xi = v2(0.15, 0.25);
    assert!(double_support(&s.soles).signed_distance(xi) > 0.0);
    s.tick(0.65, xi);
    s.tick(0.699, xi);
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    let cmd = s.tick(0.70, xi);
    assert_eq!(
        s.machine.phase(),
        StepPhase::Lifting {
            swing: LEFT,
            since: 0.70
        }
    );
    assert_eq!(cmd.in_contact, [true, false]);
    assert_eq!(count_lift_offs(&s.machine), 2);
    // Ground z is the stance (right) sole's z; lateral rule keeps the left
    // target ≥ 0.16 m left of the right sole (−0.12 + 0.16 = 0.04 < 0.25)
    // and within 0.40 m of it (0.38 m): the target is ξ itself.
    let t = cmd.swing.expect("target");
    assert!((t.position - Vector3::new(0.15, 0.25, 0.05)).amax() < 1e-12);
    // Right foot ahead, ξ just past its toe (x 0.38 m). Judged on ξ now
    // (capture_horizon 0) the closest-sole rule picks the front foot.
    let mut s2 = Script::new(SteppingSettings { capture_horizon: 0.0, ..SteppingSettings::default() });
    s2.soles[RIGHT] = Vector3::new(0.25, -0.12, 0.0);
    s2.tick(0.0, v2(0.2, 0.0));
    s2.tick(0.2, v2(0.40, -0.10));
    assert_eq!(s2.machine.swing_sole(), Some(RIGHT));
    // With the default 0.2 s horizon, ξ over the left stance foot's nearest
    // corner (0.13, 0.039) would run to (0.67, −0.24), 0.35 m past what the
    // right foot can reach; over the right foot's toe it stays at
    // (0.42, −0.10), 0.14 m from the left foot's best target: the rear
    // (left) foot steps, as in walking.
    let mut walking = Script::new(SteppingSettings::default());
    walking.soles[RIGHT] = Vector3::new(0.25, -0.12, 0.0);
    walking.tick(0.0, v2(0.2, 0.0));
    walking.tick(0.2, v2(0.40, -0.10));
    assert_eq!(walking.machine.swing_sole(), Some(LEFT));
    // ξ ahead and to the left: the right sole is closer, but it must stay
    // right of the left one and cannot get within 0.2 m of ξ, while the left
    // sole can land on ξ itself: the left sole steps.
    let mut s3 = Script::new(SteppingSettings::default());
    s3.soles[RIGHT] = Vector3::new(0.25, -0.12, 0.0);
    s3.tick(0.0, v2(0.2, 0.0));
    s3.tick(0.2, v2(0.40, 0.15));
    assert_eq!(s3.machine.swing_sole(), Some(LEFT));
}

/// Foot-separation and step-length rules, in the stance sole's frame.
#[test]
fn feet_separation_and_step_length_clamp_the_target() {
    let settings = SteppingSettings::default();
    // ξ just right of centre, ahead: closest is the right sole, but ξ is only
    // 0.115 m right of the left (stance) sole → clamped to 0.16 m: y = −0.065.
    let mut s = Script::new(settings);
    s.tick(0.0, v2(0.0, 0.0));
    let cmd = s.tick(0.3, v2(0.3, -0.02));
    let t = cmd.swing.expect("target");
    assert_eq!(t.sole, RIGHT);
    assert!(
        (t.position - Vector3::new(0.3, 0.095 - 0.16, 0.05)).amax() < 1e-12,
        "{}",
        t.position
    );
    // The clamp keeps following ξ every tick.
    let cmd = s.tick(0.31, v2(0.25, 0.0));
    let t = cmd.swing.expect("target");
    assert!((t.position.xy() - v2(0.25, -0.065)).amax() < 1e-12);
    // Far ξ: 0.6 m ahead → distance limited to 0.40 m with 0.16 m lateral.
    let cmd = s.tick(0.32, v2(0.6, -0.095));
    let p = cmd.swing.expect("target").position.xy();
    let rel = p - s.soles[LEFT].xy();
    assert!(
        (rel.norm() - 0.40).abs() < 1e-12 && (rel.y + 0.16).abs() < 1e-12,
        "{rel}"
    );
    // ξ far to the right: radial limit only (lateral already ≥ 0.16).
    let cmd = s.tick(0.33, v2(0.0, -0.6));
    let rel = cmd.swing.expect("target").position.xy() - s.soles[LEFT].xy();
    assert!((rel - v2(0.0, -0.40)).amax() < 1e-12, "{rel}");
}

/// The rules are applied in the stance sole's frame: rotating the whole
/// scene by a yaw rotates the target with it (1e-12 m).
#[test]
fn clamp_follows_stance_yaw() {
    let yaw = 0.7_f64;
    let (sn, cs) = yaw.sin_cos();
    let rot = |p: Vector2<f64>| v2(cs * p.x - sn * p.y, sn * p.x + cs * p.y);
    let rot3 = |p: Vector3<f64>| {
        let q = rot(p.xy());
        Vector3::new(q.x, q.y, p.z)
    };
    let run = |soles: [Vector3<f64>; 2], yaws: [f64; 2], xi: Vector2<f64>, poly: &ConvexPolygon, feet: &[ConvexPolygon; 2]| {
        let mut m = SteppingMachine::new(SteppingSettings::default()).expect("valid");
        let mut inputs = StepInputs {
            time: 0.0,
            capture_point: xi,
            sole_positions: soles,
            sole_yaw: yaws,
            sole_normal_forces: [290.0; 2],
            support_polygon: poly,
            sole_polygons: [&feet[0], &feet[1]],
            omega: OMEGA,
            com: Vector2::zeros(),
            com_velocity: Vector2::zeros(),
        };
        m.update(&inputs);
        inputs.time = 0.3;
        m.update(&inputs)
    };
    let soles = [
        Vector3::new(0.0, -0.095, 0.0),
        Vector3::new(0.0, 0.095, 0.0),
    ];
    let poly = double_support(&soles);
    let xi = v2(0.6, -0.05);
    let feet = footprints(&soles);
    let a = run(soles, [0.0; 2], xi, &poly, &feet).swing.expect("target");
    let rotate_polygon = |polygon: &ConvexPolygon| {
        let mut rotated = [Vector2::zeros(); 8];
        let n = polygon.vertices().len();
        for (r, p) in rotated.iter_mut().zip(polygon.vertices()) {
            *r = rot(*p);
        }
        ConvexPolygon::convex_hull(&rotated[..n]).expect("hull")
    };
    let rpoly = rotate_polygon(&poly);
    let rfeet = [rotate_polygon(&feet[0]), rotate_polygon(&feet[1])];
    let b = run([rot3(soles[0]), rot3(soles[1])], [yaw; 2], rot(xi), &rpoly, &rfeet)
        .swing
        .expect("target");
    assert_eq!(a.sole, b.sole);
    assert!((rot3(a.position) - b.position).amax() < 1e-12);
}

#[test]
fn exit_margin_delays_the_trigger() {
    let settings = SteppingSettings {
        exit_margin: 0.02,
        ..SteppingSettings::default()
    };
    let mut s = Script::new(settings);
    s.tick(0.0, v2(0.0, 0.0));
    // Front edge at x = 0.13: 1.5 cm out does not trigger, 2.5 cm does.
    s.tick(0.3, v2(0.145, -0.1));
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    s.tick(0.301, v2(0.155, -0.1));
    assert_eq!(s.machine.swing_sole(), Some(RIGHT));
}

/// The log keeps the last 32 events, oldest first; reset empties it.
#[test]
fn event_log_is_bounded_and_reset_clears() {
    let mut s = Script::new(SteppingSettings::default());
    let mut t = 0.0;
    s.tick(t, v2(0.0, 0.0));
    for _ in 0..12 {
        // One step of 4 events, landing in place.
        t += 0.3;
        s.tick(t, v2(0.25, -0.12));
        s.soles[RIGHT].z = 0.05;
        t += 0.1;
        s.tick(t, v2(0.25, -0.12));
        s.soles[RIGHT].z = 0.0;
        t += 0.1;
        s.tick(t, v2(0.25, -0.12));
        assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    }
    assert_eq!(s.machine.events().len(), EVENT_LOG_CAPACITY);
    assert_eq!(s.machine.events_dropped(), 48 - EVENT_LOG_CAPACITY as u64);
    let times: Vec<f64> = s.machine.events().iter().map(|e| e.time()).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    assert!((times[EVENT_LOG_CAPACITY - 1] - t).abs() < 1e-12);
    s.machine.reset();
    assert!(s.machine.events().is_empty());
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    // After reset the double-support timer restarts at the next update.
    s.tick(t + 1.0, v2(0.25, -0.12));
    assert_eq!(s.machine.phase(), StepPhase::DoubleSupport);
    s.tick(t + 1.2, v2(0.25, -0.12));
    assert_eq!(s.machine.swing_sole(), Some(RIGHT));
}

#[test]
fn invalid_settings_are_rejected() {
    let d = SteppingSettings::default();
    assert_eq!(d.validate(), Ok(()));
    let bad = [
        SteppingSettings {
            step_height: 0.0,
            ..d
        },
        SteppingSettings {
            step_height: f64::NAN,
            ..d
        },
        SteppingSettings {
            touchdown_force: 0.0,
            ..d
        },
        SteppingSettings {
            touchdown_height: 0.046,
            ..d
        },
        SteppingSettings {
            touchdown_height: -0.001,
            ..d
        },
        SteppingSettings {
            min_lift_time: -0.1,
            ..d
        },
        SteppingSettings {
            min_double_support_time: f64::INFINITY,
            ..d
        },
        SteppingSettings {
            min_foot_separation: -0.1,
            ..d
        },
        SteppingSettings {
            max_step_length: 0.16,
            ..d
        },
        SteppingSettings {
            capture_horizon: -0.01,
            ..d
        },
        SteppingSettings {
            capture_horizon: f64::NAN,
            ..d
        },
        SteppingSettings {
            max_step_turn: -0.1,
            ..d
        },
        SteppingSettings {
            turn_dead_band: f64::INFINITY,
            ..d
        },
    ];
    for b in bad {
        assert!(
            matches!(b.validate(), Err(SteppingError::InvalidSetting { .. })),
            "{b:?}"
        );
        assert!(SteppingMachine::new(b).is_err());
    }
}

#[test]
fn a_capture_point_leaving_sideways_past_the_far_foot_lifts_the_foot_that_can_reach_it() {
    // Right sole 0 behind at (0, -0.095), left sole 1 ahead at (0.35, 0.08);
    // ξ at (0.30, -0.20): the left sole is closer, but it must stay left of
    // the right one, so it cannot land nearer than 0.25 m; the right sole can.
    let settings = SteppingSettings { min_double_support_time: 0.0, ..SteppingSettings::default() };
    let mut machine = SteppingMachine::new(settings).unwrap();
    let soles = [nalgebra::Vector3::new(0.0, -0.095, 0.0), nalgebra::Vector3::new(0.35, 0.08, 0.0)];
    let support = stepstack::balance::ConvexPolygon::from_box(-0.1, 0.48, -0.17, 0.155).unwrap();
    let feet = footprints(&soles);
    let inputs = StepInputs {
        time: 0.0,
        capture_point: Vector2::new(0.30, -0.20),
        sole_positions: soles,
        sole_yaw: [0.0, 0.0],
        sole_normal_forces: [300.0, 300.0],
        support_polygon: &support,
        sole_polygons: [&feet[0], &feet[1]],
        omega: OMEGA,
        com: Vector2::zeros(),
        com_velocity: Vector2::zeros(),
    };
    let command = machine.update(&inputs);
    assert_eq!(command.in_contact, [false, true], "the right sole (0) must lift");
}

#[test]
fn every_vertex_of_the_landing_region_is_a_target_the_machine_accepts() {
    // Right sole lifts (ξ ahead-right); the landing region around the left
    // stance sole must be made of points the swing target reaches unclamped,
    // for a stance sole at yaw 0 and turned by 0.4 rad.
    for yaw in [0.0, 0.4] {
        let settings = SteppingSettings { min_double_support_time: 0.0, ..SteppingSettings::default() };
        let mut machine = SteppingMachine::new(settings).unwrap();
        let soles = [Vector3::new(0.0, -0.095, 0.0), Vector3::new(0.0, 0.095, 0.0)];
        let support = double_support(&soles);
        let feet = footprints(&soles);
        let mut inputs = StepInputs {
            time: 0.0,
            capture_point: v2(0.3, -0.1),
            sole_positions: soles,
            sole_yaw: [yaw, yaw],
            sole_normal_forces: [290.0, 290.0],
            support_polygon: &support,
            sole_polygons: [&feet[0], &feet[1]],
            omega: OMEGA,
            com: Vector2::zeros(),
            com_velocity: Vector2::zeros(),
        };
        assert_eq!(machine.update(&inputs).in_contact, [false, true]);
        let mut region = [Vector2::zeros(); stepstack::stepping::LANDING_REGION_VERTICES];
        machine.landing_region(soles[LEFT].xy(), yaw, &mut region);
        for vertex in region {
            let local = vertex - soles[LEFT].xy();
            let (s, c) = yaw.sin_cos();
            let lateral = -s * local.x + c * local.y;
            assert!(lateral <= -settings.min_foot_separation + 1e-12, "vertex {vertex} on the wrong side");
            assert!(local.norm() <= settings.max_step_length + 1e-12, "vertex {vertex} out of reach");
            inputs.time += 0.001;
            inputs.capture_point = vertex;
            let target = machine.update(&inputs).swing.expect("swinging").position.xy();
            assert!((target - vertex).norm() < 1e-9, "yaw {yaw}: vertex {vertex} moved to {target}");
        }
        let polygon = ConvexPolygon::convex_hull(&region).expect("a proper polygon");
        assert!(polygon.area() > 0.1, "area {}", polygon.area());
    }
}

/// The landing heading: no turn straight ahead, within the dead band,
/// sideways or at the midpoint; beyond the dead band the excess, capped;
/// relative to the stance sole's heading and with ξ's side (1e-12 rad).
#[test]
fn a_step_turns_toward_where_the_capture_point_goes() {
    let (max_turn, dead_band) = (0.5, 0.35);
    let turn = |direction: Vector2<f64>, stance_yaw: f64| landing_turn(direction, stance_yaw, max_turn, dead_band);
    assert_eq!(turn(v2(0.3, 0.0), 0.0), 0.0);
    assert_eq!(turn(v2(0.3, 0.3 * 0.3_f64.tan()), 0.0), 0.0, "0.3 rad is inside the dead band");
    assert!((turn(v2(0.3, 0.3 * 0.6_f64.tan()), 0.0) - 0.25).abs() < 1e-12);
    assert!((turn(v2(0.3, -0.3 * 0.6_f64.tan()), 0.0) + 0.25).abs() < 1e-12, "to the right: clockwise");
    assert!((turn(v2(0.3, 0.3), 0.0) - (std::f64::consts::FRAC_PI_4 - dead_band)).abs() < 1e-12);
    assert!((turn(v2(0.1, 0.3 * 1.0_f64.tan() * 0.1 / 0.3), 0.0) - max_turn.min(1.0 - dead_band)).abs() < 1e-12);
    assert_eq!(turn(v2(0.0, 0.3), 0.0), 0.0, "sideways (beyond the {TURN_CONE} rad cone)");
    assert_eq!(turn(v2(-0.3, 0.0), 0.0), 0.0, "backward");
    assert_eq!(turn(v2(0.0, 0.0), 0.0), 0.0, "at the midpoint");
    // A stance sole already turned by 0.6 rad, ξ along its heading: no turn.
    assert!(turn(v2(0.6_f64.cos(), 0.6_f64.sin()), 0.6).abs() < 1e-12);
    assert_eq!(landing_turn(v2(0.3, 0.3), 0.0, 0.0, dead_band), 0.0, "max_step_turn 0: the paper's steps");
}

/// At lift-off the swing target carries the heading: side by side, ξ ahead
/// and 45° to the left of the feet's midpoint, the left sole lifts and is
/// held at π/4 − 0.35 rad; straight ahead it keeps the stance heading.
#[test]
fn the_swing_target_holds_the_landing_heading() {
    let settings = SteppingSettings { min_double_support_time: 0.0, ..SteppingSettings::default() };
    let mut s = Script::new(settings);
    let command = s.tick(0.0, v2(0.25, 0.25));
    let target = command.swing.expect("a step");
    assert_eq!(target.sole, LEFT);
    assert!((target.yaw - (std::f64::consts::FRAC_PI_4 - settings.turn_dead_band)).abs() < 1e-12, "yaw {}", target.yaw);
    let mut straight = Script::new(settings);
    let target = straight.tick(0.0, v2(0.35, 0.0)).swing.expect("a step");
    assert_eq!(target.yaw, 0.0);
}
