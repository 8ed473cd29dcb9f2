//! URDF import of inertias: welded point masses merged into their parent,
//! a moving point mass refused, a tensor that breaks the triangle
//! inequality refused or balanced (and the warning printed by the CLI).

mod urdf_support;

use std::process::Command;
use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use stepstack::robot::{Robot, RobotData};
use stepstack::urdf::{import, ImportError, ImportedModel};
use urdf_support::*;

const ZERO_INERTIA: &str = r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#;

/// A welded sensor frame: `mass` kg at `com` in its frame, zero inertia
/// tensor, fixed to `parent` at `xyz`, `rpy`.
struct PointMass {
    name: &'static str,
    parent: &'static str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    com: [f64; 3],
    mass: f64,
}

impl PointMass {
    fn urdf(&self) -> String {
        let j = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
        format!(
            r#"<link name="{0}"><inertial><origin xyz="{2}"/><mass value="{3}"/>{ZERO_INERTIA}</inertial></link>
  <joint name="{0}_mount" type="fixed"><origin xyz="{4}" rpy="{5}"/><parent link="{1}"/><child link="{0}"/></joint>
"#,
            self.name,
            self.parent,
            j(self.com),
            self.mass,
            j(self.xyz),
            j(self.rpy)
        )
    }

    fn parent_from_self(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }
}

/// Five sensor frames of 0.01 kg: three on the base (one welded under
/// another, through a turned frame), two on the right leg, which moves.
fn sensors() -> Vec<PointMass> {
    vec![
        PointMass { name: "gyro", parent: "base", xyz: [0.05, -0.04, 0.08], rpy: [0.0, 0.0, 0.0], com: [0.01, 0.02, 0.03], mass: 0.01 },
        PointMass { name: "camera", parent: "base", xyz: [0.1, 0.0, 0.09], rpy: [0.2, -0.3, 1.2], com: [0.0, 0.0, 0.0], mass: 0.01 },
        PointMass { name: "camera_lens", parent: "camera", xyz: [0.03, 0.0, 0.0], rpy: [0.0, 0.0, 0.0], com: [0.01, 0.0, -0.005], mass: 0.01 },
        PointMass { name: "thigh_fsr", parent: "r_leg", xyz: [0.04, 0.0, -0.2], rpy: [0.0, 0.0, 0.0], com: [0.0, 0.0, 0.0], mass: 0.01 },
        PointMass { name: "knee_fsr", parent: "r_leg", xyz: [0.04, 0.01, -0.45], rpy: [0.5, 0.0, 0.0], com: [0.0, 0.002, 0.0], mass: 0.01 },
    ]
}

fn import_toy(urdf: &str, robot_extra: &str) -> (Result<ImportedModel, ImportError>, Scratch) {
    let (dir, urdf_path, robot_path) = toy_files(urdf, robot_extra);
    (import(&urdf_path, &robot_path), dir)
}

fn load(imported: &ImportedModel) -> (Arc<Robot>, Scratch) {
    let out = Scratch::new("inertia-out");
    imported.write(&out.0).unwrap_or_else(|e| panic!("{e}"));
    (Arc::new(Robot::from_description_file(imported.description_path(&out.0)).unwrap()), out)
}

#[test]
fn welded_point_masses_are_merged_keeping_the_mass_and_the_com() {
    let frames = sensors();
    let with: String = frames.iter().map(PointMass::urdf).collect();
    let urdf = toy_urdf().replace("</robot>", &format!("{with}</robot>"));
    let without = import_toy(&toy_urdf(), "").0.unwrap_or_else(|e| panic!("{e}"));
    let merged = import_toy(&urdf, "").0.unwrap_or_else(|e| panic!("{e}"));
    for link in ["gyro", "camera", "camera_lens", "thigh_fsr", "knee_fsr"] {
        assert!(merged.merged_links.iter().any(|(l, _, _)| l == link), "{link} is merged into its parent");
    }
    let ((a, _out_a), (b, _out_b)) = (load(&without), load(&merged));
    assert_eq!(a.model.nbody(), b.model.nbody(), "no body is added");
    assert_eq!(without.root_height, merged.root_height);

    // Where each point mass is at the nominal posture (all joints at 0, the
    // base upright at the root height), from the URDF's own frames.
    let base = Isometry3::translation(0.0, 0.0, merged.root_height);
    let r_leg = base * Isometry3::translation(0.0, -0.1, -0.1);
    let mut world_from: std::collections::HashMap<&str, Isometry3<f64>> = [("base", base), ("r_leg", r_leg)].into();
    let mut moment = Vector3::zeros();
    let mut added = 0.0;
    for f in &frames {
        let frame = world_from[f.parent] * f.parent_from_self();
        world_from.insert(f.name, frame);
        moment += (frame * Point3::from(f.com)).coords * f.mass;
        added += f.mass;
    }
    let com = |robot: &Arc<Robot>| {
        let mut data = RobotData::new(robot).unwrap();
        data.update(robot.nominal_qpos.as_slice(), &vec![0.0; robot.model.nv()]).unwrap();
        data.com
    };
    let expected = (com(&a) * a.mass + moment) / (a.mass + added);
    println!("mass {} -> {} kg; CoM {} -> {} (expected {})", a.mass, b.mass, com(&a), com(&b), expected);
    assert!((b.mass - a.mass - added).abs() < 1e-9, "mass {} kg, expected {} kg", b.mass, a.mass + added);
    assert!((com(&b) - expected).amax() < 1e-9, "CoM {} m, expected {expected}", com(&b));
}

#[test]
fn moving_point_masses_are_refused_together_with_the_setting_that_fixes_them() {
    // Both feet (on the ankle joints) as point masses: one error names both.
    let foot = r#"<mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#;
    let urdf = toy_urdf().replace(foot, &format!(r#"<mass value="0.5"/>{ZERO_INERTIA}"#));
    assert_eq!(urdf.matches(ZERO_INERTIA).count(), 2);
    let error = import_toy(&urdf, "").0.expect_err("a body on a joint needs an inertia");
    let message = error.to_string();
    println!("{message}");
    assert!(matches!(&error, ImportError::Inertia { problems } if problems.len() == 2));
    for part in ["r_foot", "l_foot", "[import.inertial.r_foot]", "[import.inertial.l_foot]", "point mass"] {
        assert!(message.contains(part), "the message does not name {part:?}");
    }
    // The setting it names fixes it.
    let fixed = "[import.inertial.r_foot]\nmass = 0.5\ncom = [0.03, 0, -0.03]\ninertia = [0.001, 0.001, 0.001, 0, 0, 0]\n\
                 [import.inertial.l_foot]\nmass = 0.5\ncom = [0.03, 0, -0.03]\ninertia = [0.001, 0.001, 0.001, 0, 0, 0]";
    let (dir, urdf_path, robot_path) = toy_files(&urdf, "");
    let robot_file = std::fs::read_to_string(&robot_path).unwrap();
    std::fs::write(&robot_path, format!("{robot_file}\n{fixed}\n")).unwrap();
    import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    drop(dir);
}

/// The right leg with principal moments 0.01, 0.01, 0.05: A + B < C.
fn triangle_breaking_urdf() -> String {
    let leg = r#"<origin xyz="0 0 -0.25"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#;
    let urdf = toy_urdf().replacen(leg, r#"<origin xyz="0 0 -0.25"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/>"#, 1);
    assert_ne!(urdf, toy_urdf());
    urdf
}

#[test]
fn an_inertia_that_breaks_the_triangle_inequality_is_refused_unless_balanced() {
    let error = import_toy(&triangle_breaking_urdf(), "").0.expect_err("no rigid body has that inertia");
    let message = error.to_string();
    println!("{message}");
    for part in ["r_leg", "triangle inequality", "balance_inertia = true", "[import.inertial.r_leg]"] {
        assert!(message.contains(part), "the message does not name {part:?}");
    }
    let imported = import_toy(&triangle_breaking_urdf(), "balance_inertia = true").0.unwrap_or_else(|e| panic!("{e}"));
    let warning = imported.warnings.iter().find(|w| w.contains("r_leg")).expect("a warning names the link");
    println!("{warning}");
    assert!(warning.contains("balanced to 2.333333e-2"), "{warning}");
    // MuJoCo's balanceinertia: each principal moment becomes their mean.
    let mean = 0.07_f64 / 3.0;
    assert!(imported.mjcf.contains(&format!(r#"<inertial pos="0 0 -0.25" mass="2" diaginertia="{mean} {mean} {mean}"/>"#)), "{}", imported.mjcf);
    let (robot, _out) = load(&imported);
    assert!((robot.mass - 14.5).abs() < 1e-12, "mass {}", robot.mass);
}

#[test]
fn the_import_command_prints_the_soles_and_every_warning() {
    let (dir, urdf_path, robot_path) = toy_files(&triangle_breaking_urdf(), "balance_inertia = true");
    let out = dir.0.join("out");
    let output = Command::new(env!("CARGO_BIN_EXE_stepstack"))
        .arg("import")
        .arg(&urdf_path)
        .arg("--robot-file")
        .arg(&robot_path)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("the binary runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success());
    assert!(stdout.contains("warning: link \"r_leg\": its principal moments"), "the balanced inertia is not printed");
    assert!(stdout.contains(r#"sole "right": link "r_foot", surface at z = -0.0500 m in the link frame, x in [-0.0700, 0.1300], y in [-0.0500, 0.0500] m"#));
    assert!(out.join("toy.xml").is_file() && out.join("toy.toml").is_file());
}
