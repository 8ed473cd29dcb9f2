//! Romeo (Aldebaran, from the `example-robot-data` package on PyPI): a
//! humanoid URDF with COLLADA meshes that nobody here wrote. Its files are
//! not shipped; fetch them (mjcf/urdf/romeo/README.md) and run
//!   STEPSTACK_ROMEO_URDF=/path/to/romeo_small.urdf cargo test --release --test urdf_romeo -- --ignored
//! STEPSTACK_ROMEO_FRAME=/path/to/frame.png also saves the rendered frame.

mod urdf_support;

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::{DVector, Matrix6, Vector2, Vector6};
use stepstack::robot::{Robot, RobotData};
use stepstack::plant::Simulation;
use stepstack::app::scenario::{run_reach, Mode, ReachSettings};
use stepstack::sim::OffscreenRenderer;
use stepstack::urdf::import;
use urdf_support::*;

const ROBOT_FILE: &str = "mjcf/urdf/romeo/romeo_import.toml";

fn romeo_urdf() -> String {
    std::env::var("STEPSTACK_ROMEO_URDF").expect("STEPSTACK_ROMEO_URDF names example-robot-data's romeo_small.urdf")
}

/// Imports Romeo with the shipped robot file, `keys` added to its
/// `[import]` table (e.g. `visual = false`) and `tables` at its end.
fn import_romeo_with(keys: &str, tables: &str) -> (Arc<Robot>, Scratch) {
    let dir = Scratch::new("romeo-file");
    let text = std::fs::read_to_string(root().join(ROBOT_FILE)).unwrap().replace("[import]\n", &format!("[import]\n{keys}\n"));
    let text = format!("{text}\n{tables}\n");
    let robot_file = put(&dir.0, "romeo_import.toml", text);
    let imported = import(romeo_urdf(), &robot_file).unwrap_or_else(|e| panic!("import fails: {e}"));
    print!("{}", imported.summary(&[]));
    let out = Scratch::new("romeo-out");
    imported.write(&out.0).unwrap_or_else(|e| panic!("{e}"));
    let robot = Robot::from_description_file(imported.description_path(&out.0)).unwrap_or_else(|e| panic!("{e}"));
    (Arc::new(robot), out)
}

fn import_romeo(keys: &str) -> (Arc<Robot>, Scratch) {
    import_romeo_with(keys, "")
}

#[test]
#[ignore = "needs example-robot-data's romeo_small.urdf: set STEPSTACK_ROMEO_URDF"]
fn romeo_imports_with_its_visual_meshes_stands_five_seconds_and_is_seen() {
    let (robot, out) = import_romeo("");
    let model = &robot.model;
    // 31 joints: 6 per leg, the trunk yaw, 4 in the neck, 7 per arm.
    assert_eq!((model.nq(), model.nv(), model.nu()), (38, 37, 31));
    assert!((robot.mass - 40.52937).abs() < 1e-9, "mass {} kg, the URDF's links 40.52937 kg", robot.mass);
    let xml = std::fs::read_to_string(out.0.join("romeo.xml")).unwrap();
    let visual_meshes = xml.lines().filter(|l| l.contains("class=\"visual\" type=\"mesh\"")).count();
    println!("{visual_meshes} visual mesh geoms");
    assert_eq!(visual_meshes, 20, "every visual DAE of romeo_small.urdf is drawn");

    let (com_drift, sole_slide, fallbacks) = stand(&robot, 5.0);
    assert!(fallbacks.is_empty(), "ticks {fallbacks:?} fell back");
    assert!(com_drift < 0.005, "CoM drifted {:.2} mm", com_drift * 1e3);
    assert!(sole_slide < 0.002, "a sole slid {:.3} mm", sole_slide * 1e3);

    // Seen: the frame from the tracking camera against the same frame of
    // an import without visual or mesh geometry (where only the sole boxes
    // and the scene are drawn).
    let frame = |robot: &Arc<Robot>| {
        let mut simulation = Simulation::new(robot).unwrap();
        simulation.data_mut().forward().unwrap();
        let mut renderer = OffscreenRenderer::new(&robot.model, 640, 480).expect("renderer");
        renderer.set_tracking_camera("track").unwrap();
        let mut rgb = Vec::new();
        renderer.render(simulation.data_mut(), &[], &mut rgb).expect("render");
        rgb
    };
    let with = frame(&robot);
    let (bare, _bare_out) = import_romeo("visual = false\ncollision_meshes = false");
    let without = frame(&bare);
    let differing = with.chunks_exact(3).zip(without.chunks_exact(3)).filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 30)).count();
    let fraction = differing as f64 / (640.0 * 480.0);
    println!("the visual meshes change {:.1} % of the frame", 100.0 * fraction);
    if let Ok(path) = std::env::var("STEPSTACK_ROMEO_FRAME") {
        // A closer view for the README.
        let mut simulation = Simulation::new(&robot).unwrap();
        simulation.data_mut().forward().unwrap();
        let mut renderer = OffscreenRenderer::new(&robot.model, 480, 480).expect("renderer");
        renderer.set_free_camera([0.0, 0.0, 0.7], 2.0, 210.0, -12.0);
        let mut rgb = Vec::new();
        renderer.render(simulation.data_mut(), &[], &mut rgb).expect("render");
        stepstack::app::video::write_png(std::path::Path::new(&path), 480, 480, &rgb).unwrap();
    }
    // The robot spans about 60 x 250 pixels (5 % of the frame) from the tracking camera.
    assert!(fraction > 0.02, "the robot's meshes cover {:.2} % of the frame", 100.0 * fraction);
}

/// qpos index of each actuated joint, by name.
fn joint_index(robot: &Robot) -> HashMap<String, (usize, usize)> {
    robot.joints.iter().enumerate().map(|(k, j)| (j.name.clone(), (j.qpos_index, k))).collect()
}

/// The static torques that hold `q` (at rest) on the right sole alone:
/// the sole wrench that balances gravity on the free flyer's rows, then
/// τ = g − Jᵀ w on the actuated rows. Returns τ (actuator order) and the
/// centre of pressure in the sole frame, m.
fn single_support_torques(robot: &Arc<Robot>, data: &mut RobotData, q: &DVector<f64>) -> (DVector<f64>, Vector2<f64>) {
    let nv = robot.model.nv();
    data.update(q.as_slice(), &vec![0.0; nv]).unwrap();
    let sole = &data.frames[data.sole_frame(0)];
    let base: Matrix6<f64> = sole.jacobian.fixed_view::<6, 6>(0, 0).transpose();
    let gravity_on_base: Vector6<f64> = data.bias.fixed_rows::<6>(0).into_owned();
    let wrench = base.lu().solve(&gravity_on_base).expect("the sole Jacobian's free-flyer block is invertible");
    let tau_full = &data.bias - sole.jacobian.transpose() * wrench;
    let tau = DVector::from_iterator(robot.joints.len(), robot.joints.iter().map(|j| tau_full[j.dof_index]));
    // The moment about the sole origin, in the sole frame: p × f = m.
    let force = sole.rotation.transpose() * wrench.fixed_rows::<3>(0);
    let moment = sole.rotation.transpose() * wrench.fixed_rows::<3>(3);
    (tau, Vector2::new(-moment.y / force.z, moment.x / force.z))
}

/// The nominal posture with both knees bent by `knee` (hips and ankles
/// pitched by −knee/2, the trunk upright), leaned over the right foot: the
/// right leg's ankle pitch/roll and hip pitch/roll turned together so that
/// the CoM is above the right ankle. Returns q.
fn single_support_posture(robot: &Arc<Robot>, data: &mut RobotData, knee: f64) -> DVector<f64> {
    let index = joint_index(robot);
    let mut q = robot.nominal_qpos.clone();
    let set = |q: &mut DVector<f64>, name: &str, value: f64| q[index[name].0] = value;
    for side in ["L", "R"] {
        set(&mut q, &format!("{side}HipPitch"), -knee / 2.0);
        set(&mut q, &format!("{side}KneePitch"), knee);
        set(&mut q, &format!("{side}AnklePitch"), -knee / 2.0);
    }
    let lean = |data: &mut RobotData, pitch: f64, roll: f64| -> (DVector<f64>, Vector2<f64>) {
        let mut q = q.clone();
        for side in ["L", "R"] {
            q[index[&format!("{side}HipPitch")].0] = -knee / 2.0 - pitch;
            q[index[&format!("{side}AnklePitch")].0] = -knee / 2.0 + pitch;
            q[index[&format!("{side}HipRoll")].0] = -roll;
            q[index[&format!("{side}AnkleRoll")].0] = roll;
        }
        data.update(q.as_slice(), &vec![0.0; robot.model.nv()]).unwrap();
        let sole = &data.frames[data.sole_frame(0)];
        let com = sole.rotation.transpose() * (data.com - sole.position);
        (q, com.xy())
    };
    let (mut pitch, mut roll) = (0.0, 0.0);
    for _ in 0..20 {
        let (_, e) = lean(data, pitch, roll);
        if e.norm() < 1e-9 {
            break;
        }
        let h = 1e-6;
        let dp = (lean(data, pitch + h, roll).1 - e) / h;
        let dr = (lean(data, pitch, roll + h).1 - e) / h;
        let step = nalgebra::Matrix2::from_columns(&[dp, dr]).lu().solve(&(-e)).expect("the lean moves the CoM");
        pitch += step.x;
        roll += step.y;
    }
    let (q, e) = lean(data, pitch, roll);
    assert!(e.norm() < 1e-6, "the CoM is {:.3} mm from above the ankle", e.norm() * 1e3);
    q
}

#[test]
#[ignore = "needs example-robot-data's romeo_small.urdf: set STEPSTACK_ROMEO_URDF"]
fn romeo_single_support_torques_by_knee_bend() {
    let (robot, _out) = import_romeo("");
    let mut data = RobotData::new(&robot).unwrap();
    let index = joint_index(&robot);
    let shown = ["RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll", "LHipRoll", "LHipPitch"];
    println!("static torques on the right foot alone, CoM above the right ankle, |tau| / limit:");
    println!("knee rad | CoM height m | {} | largest", shown.join(" | "));
    let nominal_knee = robot.nominal_qpos[index["RKneePitch"].0];
    let mut nominal = None;
    for knee in [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, nominal_knee] {
        let q = single_support_posture(&robot, &mut data, knee);
        let (tau, cop) = single_support_torques(&robot, &mut data, &q);
        let ratio = |k: usize| tau[k].abs() / robot.joints[k].torque_limit;
        let largest = (0..tau.len()).max_by(|&a, &b| ratio(a).total_cmp(&ratio(b))).unwrap();
        let sole_z = data.frames[data.sole_frame(0)].position.z;
        let row: Vec<String> = shown.iter().map(|n| format!("{:.1}/{:.1} N m", tau[index[*n].1].abs(), robot.joints[index[*n].1].torque_limit)).collect();
        println!(
            "{knee:.3} | {:.3} | {} | {} {:.0} %  (CoP {:.1}, {:.1} mm)",
            data.com.z - sole_z,
            row.join(" | "),
            robot.joints[largest].name,
            100.0 * ratio(largest),
            cop.x * 1e3,
            cop.y * 1e3
        );
        assert!(cop.norm() < 1e-6, "the CoP is under the CoM");
        if knee == nominal_knee {
            let named = |n: &str| ratio(index[n].1);
            nominal = Some((named("RKneePitch"), named("RAnklePitch").max(named("RAnkleRoll")), ratio(largest)));
        }
    }
    // The robot file's posture: its limits hold it on one leg, with half
    // the knee's and the ankles' limits left for the motion.
    let (knee, ankle, largest) = nominal.unwrap();
    assert!(knee <= 0.5 && ankle <= 0.5, "on one leg the nominal posture needs {:.0} % of the knee's and {:.0} % of an ankle's limit", 100.0 * knee, 100.0 * ankle);
    assert!(largest < 1.0, "a joint cannot hold the nominal posture on one leg ({:.0} % of its limit)", 100.0 * largest);
}

/// For each joint: the largest |τ| / limit of a run and the ticks it spent
/// at its limit (|τ| within 0.1 % of it).
#[derive(Default)]
struct TorqueUse {
    largest: Vec<f64>,
    at_limit: Vec<u64>,
    first_at_limit: Vec<Option<f64>>,
}

impl TorqueUse {
    fn record(&mut self, robot: &Robot, time: f64, ctrl: &[f64]) {
        let n = robot.joints.len();
        if self.largest.is_empty() {
            *self = TorqueUse { largest: vec![0.0; n], at_limit: vec![0; n], first_at_limit: vec![None; n] };
        }
        for (k, joint) in robot.joints.iter().enumerate() {
            let ratio = ctrl[k].abs() / joint.torque_limit;
            self.largest[k] = self.largest[k].max(ratio);
            if ratio > 0.999 {
                self.at_limit[k] += 1;
                self.first_at_limit[k].get_or_insert(time);
            }
        }
    }

    fn print(&self, robot: &Robot) {
        let mut order: Vec<usize> = (0..self.largest.len()).collect();
        // Largest first; those at their limit in the order they reached it.
        let first = |k: usize| self.first_at_limit[k].unwrap_or(f64::INFINITY);
        order.sort_by(|&a, &b| self.largest[b].min(1.0).total_cmp(&self.largest[a].min(1.0)).then(first(a).total_cmp(&first(b))));
        for &k in order.iter().filter(|&&k| self.largest[k] > 0.9) {
            let joint = &robot.joints[k];
            let first = self.first_at_limit[k].map(|t| format!(", first at t = {t:.3} s")).unwrap_or_default();
            println!(
                "  {:16} largest |tau| {:5.1} of {:5.1} N m ({:3.0} %), {} ticks at the limit{first}",
                joint.name,
                self.largest[k] * joint.torque_limit,
                joint.torque_limit,
                100.0 * self.largest[k],
                self.at_limit[k]
            );
        }
    }
}

/// The cp-step reach (the paper's experiment, default ball) and the torques it asks for.
fn reach(robot: &Arc<Robot>) -> (stepstack::app::scenario::ReachReport, TorqueUse) {
    let settings = ReachSettings { mode: Mode::CpStep, ..Default::default() };
    let mut torques = TorqueUse::default();
    let report = run_reach(robot, &settings, |view| torques.record(robot, view.time, view.simulation.data().ctrl())).expect("the scenario runs");
    println!(
        "ball {:?}: {:?}; hand closest {:.1} mm, final {:.1} mm; fallback ticks {}",
        report.ball.as_slice(),
        report.end,
        report.closest_hand_distance * 1e3,
        report.final_hand_distance * 1e3,
        report.fallback_ticks
    );
    println!("lift-offs {:?}, touchdowns {:?}", report.timeline.lift_offs, report.timeline.touchdowns);
    println!("torques, largest first:");
    torques.print(robot);
    (report, torques)
}

/// Robot-file tables that set every torque limit to ten times the URDF's
/// and every speed limit to 10 rad/s, but for the joints whose names
/// contain one of `urdf_torque` (torque) or `urdf_speed` (speed).
fn relaxed_limits(robot: &Robot, urdf_torque: &[&str], urdf_speed: &[&str]) -> String {
    let kept = |name: &str, patterns: &[&str]| patterns.iter().any(|p| name.contains(p));
    let mut efforts = String::from("[import.effort]\n");
    let mut speeds = String::from("[velocity_limits]\n");
    for j in &robot.joints {
        if !kept(&j.name, urdf_torque) {
            efforts.push_str(&format!("{} = {}\n", j.name, 10.0 * j.torque_limit));
        }
        if !kept(&j.name, urdf_speed) {
            speeds.push_str(&format!("{} = 10.0\n", j.name));
        }
    }
    format!("{efforts}\n{speeds}")
}

#[test]
#[ignore = "needs example-robot-data's romeo_small.urdf: set STEPSTACK_ROMEO_URDF"]
fn romeo_cp_step_reach() {
    let (robot, _out) = import_romeo("");
    println!("== with the URDF's torque and speed limits");
    let (report, torques) = reach(&robot);
    let fall = report.timeline.fall.as_ref().map(|f| f.time);
    assert!(!report.timeline.lift_offs.is_empty(), "the capture point leaves the feet and a foot lifts");
    assert!(fall.is_some(), "Romeo falls within its limits (the README says so)");
    let legs: Vec<&str> = robot
        .joints
        .iter()
        .enumerate()
        .filter(|(k, j)| ["Hip", "Knee", "Ankle"].iter().any(|p| j.name.contains(p)) && torques.first_at_limit[*k].is_some_and(|t| t < fall.unwrap()))
        .map(|(_, j)| j.name.as_str())
        .collect();
    println!("leg joints at their torque limit before the fall: {legs:?}");
    assert!(!legs.is_empty(), "a leg joint reaches its torque limit before the fall");

    // The URDF's limits: down before its foot lands.
    let touchdown_before_fall = report.timeline.touchdowns.iter().any(|&t| t < fall.unwrap());
    assert!(!touchdown_before_fall, "with the URDF's limits the step lands before the fall");

    // Every torque limit ten times the URDF's and every speed limit 10 rad/s:
    // the step lands and the robot stands for 2 s after it. What it does
    // later (more steps, or a fall at 3.5 s) moves with the solver's
    // round-off, so it is printed, not asserted.
    println!("== with torque limits x10 and speed limits 10 rad/s");
    let (relaxed, _relaxed_out) = import_romeo_with("", &relaxed_limits(&robot, &[], &[]));
    let (report, _) = reach(&relaxed);
    let landed = report.timeline.touchdowns.first().copied().expect("with relaxed limits the first step lands");
    let fall = report.timeline.fall.as_ref().map(|f| f.time);
    assert!(fall.is_none_or(|t| t > landed + 2.0), "with relaxed limits it falls at {fall:?}, less than 2 s after its step lands at {landed:.3} s");
    // Then one group of the URDF's leg limits at a time: each of the first
    // five brings it down within 2.5 s in the two builds we ran; the hip yaw
    // and roll torques alone leave it to the round-off (a fall at 3.9 or
    // 4.8 s, a fall at 2.1 s or none), so they are printed only.
    let groups: [(&str, &[&str], &[&str], bool); 7] = [
        ("hip pitch torque (46.6 N m)", &["HipPitch"], &[], true),
        ("knee torque (38.2 N m)", &["Knee"], &[], true),
        ("ankle torques (25.8 N m)", &["Ankle"], &[], true),
        ("hip yaw speed (0.32 rad/s)", &[], &["HipYaw"], true),
        ("other leg speeds (2.1 to 6 rad/s)", &[], &["HipRoll", "HipPitch", "Knee", "Ankle"], true),
        ("hip yaw torque (9.2 N m)", &["HipYaw"], &[], false),
        ("hip roll torque (46.6 N m)", &["HipRoll"], &[], false),
    ];
    let mut outcomes = Vec::new();
    for (what, torque, speed, must_fall) in groups {
        println!("== relaxed but for the URDF's {what}");
        let (variant, _variant_out) = import_romeo_with("", &relaxed_limits(&robot, torque, speed));
        let (report, _) = reach(&variant);
        outcomes.push((what, report.timeline.fall.as_ref().map(|f| f.time), report.closest_hand_distance, must_fall));
    }
    println!("only this URDF limit kept | outcome | hand closest");
    for (what, fall, closest, _) in &outcomes {
        let outcome = fall.map(|t| format!("falls at {t:.2} s")).unwrap_or_else(|| "stands".into());
        println!("{what} | {outcome} | {:.0} mm", closest * 1e3);
    }
    for (what, fall, _, must_fall) in &outcomes {
        if *must_fall {
            assert!(fall.is_some_and(|t| t < 2.5), "the URDF's {what} alone: {fall:?}, not a fall within 2.5 s");
        }
    }
}
