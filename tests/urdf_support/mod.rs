//! Shared set-up of the URDF import tests: scratch folders, a toy biped
//! URDF and its robot file, mesh files, and the standing run.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::Vector3;
use stepstack::controller::{Controller, ControllerSettings, TickOutcome};
use stepstack::robot::Robot;
use stepstack::plant::Simulation;
use stepstack::urdf::{import, ImportError};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder under the system's temporary folder, removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> Scratch {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static N: AtomicUsize = AtomicUsize::new(0);
        let path = std::env::temp_dir().join(format!("stepstack-urdf-test-{}-{tag}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Scratch(path)
    }

    pub fn is_empty(&self) -> bool {
        std::fs::read_dir(&self.0).map(|mut d| d.next().is_none()).unwrap_or(true)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Imports a shipped URDF with its robot file into a scratch folder and loads it.
pub fn import_shipped(urdf: &str, robot_file: &str) -> (Arc<Robot>, Scratch) {
    let out = Scratch::new("out");
    let imported = import(root().join(urdf), root().join(robot_file)).unwrap_or_else(|e| panic!("import fails: {e}"));
    for w in &imported.warnings {
        println!("warning: {w}");
    }
    let files = imported.write(&out.0).unwrap();
    println!("wrote {files:?}; root height {:.6} m, mass {:.3} kg", imported.root_height, imported.mass);
    let robot = Robot::from_description_file(imported.description_path(&out.0)).unwrap_or_else(|e| panic!("the import does not load: {e}"));
    (Arc::new(robot), out)
}

pub fn stack(name: &str) -> ControllerSettings {
    ControllerSettings::from_file(root().join("examples/stacks").join(name)).unwrap()
}

/// Runs the standing stack; returns the CoM drift and the sole slide (m) and
/// the ticks whose solve fell back.
pub fn stand(robot: &Arc<Robot>, seconds: f64) -> (f64, f64, Vec<usize>) {
    let mut simulation = Simulation::new(robot).unwrap();
    let mut controller = Controller::new(robot, stack("standing.toml"), &simulation.measurement()).unwrap();
    let sole_start: Vec<Vector3<f64>> = robot.soles.iter().map(|s| Vector3::from(simulation.data().site_position(s.site))).collect();
    let mut com_start = None;
    let (mut com_drift, mut sole_slide): (f64, f64) = (0.0, 0.0);
    let mut fallback_ticks = Vec::new();
    let ticks = (seconds / robot.model.timestep()).round() as usize;
    for tick in 0..ticks {
        let fall = simulation.tick(&mut controller).unwrap_or_else(|end| panic!("tick {tick}: {end:?}"));
        assert!(fall.is_none(), "{}", fall.unwrap());
        if matches!(controller.outcome(), TickOutcome::Fallback(_) | TickOutcome::NonFiniteState) {
            fallback_ticks.push(tick);
            println!("tick {tick}: {:?}", controller.outcome());
        }
        let com = controller.balance().com;
        com_drift = com_drift.max((com - *com_start.get_or_insert(com)).norm());
        for (s, sole) in robot.soles.iter().enumerate() {
            let p = Vector3::from(simulation.data().site_position(sole.site));
            sole_slide = sole_slide.max((p - sole_start[s]).xy().norm());
        }
        if tick % 1000 == 0 {
            println!("t = {:.1} s: CoM drift {:.2} mm, {:?}", tick as f64 / 1000.0, com_drift * 1e3, controller.outcome());
        }
    }
    println!("CoM drift {:.2} mm, sole slide {:.3} mm, fallback ticks {fallback_ticks:?}", com_drift * 1e3, sole_slide * 1e3);
    (com_drift, sole_slide, fallback_ticks)
}

pub fn inertial(mass: f64, rest: &str) -> String {
    format!("<inertial>{rest}<mass value=\"{mass}\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>")
}

/// A 4-joint biped: base › {r,l}_leg (hip pitch) › {r,l}_foot (ankle pitch),
/// plus a battery box welded to the base off its centre and tilted.
pub fn toy_urdf() -> String {
    let leg = |side: &str, y: f64| {
        format!(
            r#"
  <link name="{side}_leg">{}<collision><origin xyz="0 0 -0.25"/><geometry><cylinder radius="0.04" length="0.4"/></geometry></collision></link>
  <link name="{side}_foot">{}<collision><origin xyz="0.03 0 -0.04"/><geometry><box size="0.2 0.1 0.02"/></geometry></collision></link>
  <joint name="{side}_hip" type="revolute"><origin xyz="0 {y} -0.1"/><parent link="base"/><child link="{side}_leg"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="80" velocity="5"/></joint>
  <joint name="{side}_ankle" type="revolute"><origin xyz="0 0 -0.5"/><parent link="{side}_leg"/><child link="{side}_foot"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="40" velocity="5"/></joint>"#,
            inertial(2.0, "<origin xyz=\"0 0 -0.25\"/>"),
            inertial(0.5, "<origin xyz=\"0.03 0 -0.03\"/>"),
        )
    };
    format!(
        r#"<?xml version="1.0"?>
<robot name="toy">
  <link name="base">{}<collision><geometry><box size="0.2 0.3 0.2"/></geometry></collision></link>
  <link name="battery"><inertial><origin xyz="0.02 0.01 0.05" rpy="0.3 -0.2 0.5"/><mass value="1.5"/><inertia ixx="0.004" ixy="0.0005" ixz="-0.0003" iyy="0.006" iyz="0.0002" izz="0.005"/></inertial><visual><geometry><box size="0.05 0.05 0.05"/></geometry></visual></link>
  <link name="imu_frame"/>
  <joint name="battery_mount" type="fixed"><origin xyz="-0.05 0.02 0.12" rpy="0.1 0.2 -0.4"/><parent link="base"/><child link="battery"/></joint>
  <joint name="imu_mount" type="fixed"><origin xyz="0 0 0.1"/><parent link="battery"/><child link="imu_frame"/></joint>{}{}
</robot>
"#,
        inertial(8.0, ""),
        leg("r", -0.1),
        leg("l", 0.1)
    )
}

pub const TOY_ROBOT: &str = r#"
name = "toy"
root_body = "base"
trunk_body = "base"
nominal_keyframe = "stand"
[stepping]
leg_length = 0.55
max_step_length = 0.2
max_step_width = 0.3
min_foot_separation = 0.15
[import]
default_armature = 0.05
[[import.soles]]
name = "right"
link = "r_foot"
height = -0.05
x_min = -0.07
x_max = 0.13
y_min = -0.05
y_max = 0.05
[[import.soles]]
name = "left"
link = "l_foot"
height = -0.05
x_min = -0.07
x_max = 0.13
y_min = -0.05
y_max = 0.05
"#;

/// Writes a URDF and a robot file into a scratch folder.
pub fn toy_files(urdf: &str, robot_extra: &str) -> (Scratch, PathBuf, PathBuf) {
    let dir = Scratch::new("toy");
    let urdf_path = dir.0.join("toy.urdf");
    let robot_path = dir.0.join("toy_robot.toml");
    std::fs::write(&urdf_path, urdf).unwrap();
    std::fs::write(&robot_path, TOY_ROBOT.replace("[import]\n", &format!("[import]\n{robot_extra}\n"))).unwrap();
    (dir, urdf_path, robot_path)
}

pub fn toy_import(urdf: &str, robot_extra: &str) -> (Scratch, Result<Vec<PathBuf>, ImportError>, Scratch) {
    let (dir, urdf_path, robot_path) = toy_files(urdf, robot_extra);
    let out = Scratch::new("toy-out");
    let result = stepstack::urdf::run_import_command(&urdf_path, &robot_path, &out.0);
    (dir, result, out)
}

/// A bad URDF: one error that names `names`, and an empty output folder.
pub fn assert_rejected(urdf: &str, kind: fn(&ImportError) -> bool, names: &[&str]) {
    let (_dir, result, out) = toy_import(urdf, "");
    let error = result.expect_err("the import must fail");
    let message = error.to_string();
    println!("{message}");
    assert!(kind(&error), "unexpected kind of error: {error:?}");
    for name in names {
        assert!(message.contains(name), "the message does not name {name:?}: {message}");
    }
    assert!(out.is_empty(), "a failed import wrote into the output folder");
}

/// An ASCII STL of an axis-aligned box centred at the origin.
pub fn stl_box(hx: f64, hy: f64, hz: f64) -> String {
    let v = |i: usize| [if i & 1 == 0 { -hx } else { hx }, if i & 2 == 0 { -hy } else { hy }, if i & 4 == 0 { -hz } else { hz }];
    let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut s = String::from("solid box\n");
    for f in faces {
        for tri in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            s.push_str("facet normal 0 0 0\nouter loop\n");
            for i in tri {
                let p = v(i);
                s.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
            }
            s.push_str("endloop\nendfacet\n");
        }
    }
    s.push_str("endsolid box\n");
    s
}

/// The 12 outward triangles of the box [lo, hi].
pub fn box_triangles(lo: [f64; 3], hi: [f64; 3]) -> Vec<[[f64; 3]; 3]> {
    let v = |i: usize| [if i & 1 == 0 { lo[0] } else { hi[0] }, if i & 2 == 0 { lo[1] } else { hi[1] }, if i & 4 == 0 { lo[2] } else { hi[2] }];
    let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    faces.iter().flat_map(|f| [[v(f[0]), v(f[1]), v(f[2])], [v(f[0]), v(f[2]), v(f[3])]]).collect()
}

/// An ASCII STL of triangles.
pub fn ascii_stl(triangles: &[[[f64; 3]; 3]]) -> String {
    let mut s = String::from("solid part\n");
    for t in triangles {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for p in t {
            s.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid part\n");
    s
}

/// A binary STL's facets: (normal, corners). Panics on a malformed file.
pub fn read_binary_stl(path: &Path) -> Vec<([f32; 3], [[f32; 3]; 3])> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(!bytes.starts_with(b"solid"), "a binary STL header must not start with `solid`");
    let count = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
    assert_eq!(bytes.len(), 84 + 50 * count, "{} is not a binary STL", path.display());
    let float = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let vec3 = |at: usize| [float(at), float(at + 4), float(at + 8)];
    (0..count).map(|i| (vec3(84 + 50 * i), [vec3(96 + 50 * i), vec3(108 + 50 * i), vec3(120 + 50 * i)])).collect()
}

/// Writes `text` at `dir/relative`, making folders.
pub fn put(dir: &Path, relative: &str, text: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(relative);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, text).unwrap();
    path
}
