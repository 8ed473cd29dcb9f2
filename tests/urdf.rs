//! URDF import: the HRP-2-like robot round trip (MJCF → URDF → MJCF), bad
//! URDFs, meshes, and a humanoid URDF the project did not write (Unitree H1).

mod common;
mod urdf_support;

use std::sync::Arc;

use nalgebra::{DVector, Vector3};
use stepstack::robot::{Robot, RobotData};
use stepstack::plant::Simulation;
use stepstack::app::scenario::{run_reach, Mode, ReachSettings};
use stepstack::urdf::{import, ImportError};
use urdf_support::*;

// ---------------------------------------------------------------------------
// The generator of mjcf/urdf/hrp2_like.urdf from mjcf/hrp2_like.xml.
// ---------------------------------------------------------------------------

/// An XML element: enough of XML for the project's hand-written MJCF.
#[derive(Debug)]
struct Element {
    name: String,
    attributes: Vec<(String, String)>,
    children: Vec<Element>,
}

impl Element {
    fn get(&self, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    fn all<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

/// Parses elements and attributes; skips the prolog, comments and text.
fn parse_xml(text: &str) -> Element {
    let mut stack = vec![Element { name: "#document".into(), attributes: Vec::new(), children: Vec::new() }];
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        if rest.starts_with("<!--") {
            rest = &rest[rest.find("-->").expect("comment closes") + 3..];
            continue;
        }
        if rest.starts_with("<?") {
            rest = &rest[rest.find("?>").expect("prolog closes") + 2..];
            continue;
        }
        let end = rest.find('>').expect("tag closes");
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let done = stack.pop().unwrap();
            assert_eq!(done.name, name.trim(), "mismatched tag");
            stack.last_mut().unwrap().children.push(done);
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let (name, mut attrs) = tag.split_once(char::is_whitespace).unwrap_or((tag, ""));
        let mut attributes = Vec::new();
        while let Some(eq) = attrs.find('=') {
            let key = attrs[..eq].trim().to_string();
            let after = &attrs[eq + 1..];
            let open = after.find('"').unwrap();
            let close = after[open + 1..].find('"').unwrap() + open + 1;
            attributes.push((key, after[open + 1..close].to_string()));
            attrs = &after[close + 1..];
        }
        let element = Element { name: name.to_string(), attributes, children: Vec::new() };
        if self_closing {
            stack.last_mut().unwrap().children.push(element);
        } else {
            stack.push(element);
        }
    }
    assert_eq!(stack.len(), 1, "unclosed elements");
    stack.pop().unwrap()
}

fn numbers(text: &str) -> Vec<f64> {
    text.split_whitespace().map(|s| s.parse().unwrap()).collect()
}

fn join(xs: &[f64]) -> String {
    xs.iter().map(|x| if *x == 0.0 { "0".to_string() } else { format!("{x}") }).collect::<Vec<_>>().join(" ")
}

/// URDF `<origin>` and `<geometry>` of an MJCF geom.
fn urdf_geometry(geom: &Element) -> (String, String) {
    let kind = geom.get("type").unwrap_or("sphere");
    let size = numbers(geom.get("size").unwrap());
    if let Some(fromto) = geom.get("fromto") {
        // A capsule between two points: centred, its z axis along the segment.
        let p = numbers(fromto);
        let (a, b) = (Vector3::new(p[0], p[1], p[2]), Vector3::new(p[3], p[4], p[5]));
        let length = (b - a).norm();
        let mut d = (b - a) / length;
        if d.z < 0.0 {
            d = -d;
        }
        let center = (a + b) / 2.0;
        // R = Ry(pitch) Rx(roll) maps z to (cos r sin p, -sin r, cos r cos p).
        let roll = (-d.y).atan2((d.x * d.x + d.z * d.z).sqrt());
        let pitch = d.x.atan2(d.z);
        assert_eq!(kind, "capsule");
        return (
            format!("<origin xyz=\"{}\" rpy=\"{}\"/>", join(center.as_slice()), join(&[roll, pitch, 0.0])),
            format!("<capsule radius=\"{}\" length=\"{}\"/>", join(&size[..1]), join(&[length])),
        );
    }
    let origin = format!("<origin xyz=\"{}\" rpy=\"0 0 0\"/>", geom.get("pos").unwrap_or("0 0 0"));
    let shape = match kind {
        "box" => format!("<box size=\"{}\"/>", join(&size.iter().map(|h| 2.0 * h).collect::<Vec<_>>())),
        "sphere" => format!("<sphere radius=\"{}\"/>", join(&size[..1])),
        other => panic!("geom type {other} has no URDF counterpart here"),
    };
    (origin, shape)
}

/// mjcf/hrp2_like.xml as a URDF: one link per body (inertial, one collision
/// and one visual per geom), a revolute joint per hinge (limits from the
/// range, effort from the motor's ctrlrange, velocity from hrp2_like.toml),
/// a fixed joint per welded body. Sites, sensors, the scene, armatures and
/// the keyframe are not URDF: hrp2_like_import.toml restores them.
fn hrp2_urdf() -> String {
    let mjcf = parse_xml(&std::fs::read_to_string(root().join("mjcf/hrp2_like.xml")).unwrap());
    let mujoco = mjcf.child("mujoco").unwrap();
    let description: toml::Table = toml::from_str(&std::fs::read_to_string(root().join("mjcf/hrp2_like.toml")).unwrap()).unwrap();
    let velocity = description["velocity_limits"].as_table().unwrap();
    let motors = mujoco.child("actuator").unwrap();
    let effort = |joint: &str| -> String {
        let m = motors.all("motor").find(|m| m.get("joint") == Some(joint)).unwrap();
        m.get("ctrlrange").unwrap().split_whitespace().nth(1).unwrap().to_string()
    };
    let pelvis = mujoco.child("worldbody").unwrap().all("body").find(|b| b.get("name") == Some("pelvis")).unwrap();
    let mut links = String::new();
    let mut joints = String::new();
    fn visit(body: &Element, parent: Option<&str>, links: &mut String, joints: &mut String, effort: &dyn Fn(&str) -> String, velocity: &toml::Table) {
        let name = body.get("name").unwrap();
        links.push_str(&format!("  <link name=\"{name}\">\n"));
        let inertial = body.child("inertial").unwrap();
        let d = numbers(inertial.get("diaginertia").unwrap());
        let [ixx, iyy, izz] = [d[0], d[1], d[2]].map(|x| join(&[x]));
        links.push_str(&format!(
            "    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{ixx}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy}\" iyz=\"0\" izz=\"{izz}\"/>\n    </inertial>\n",
            inertial.get("pos").unwrap(),
            inertial.get("mass").unwrap()
        ));
        for geom in body.all("geom") {
            let (origin, shape) = urdf_geometry(geom);
            let material = match geom.get("rgba") {
                Some(rgba) => format!("<material name=\"\"><color rgba=\"{rgba}\"/></material>"),
                None => "<material name=\"robot\"/>".to_string(),
            };
            let geom_name = geom.get("name").unwrap();
            links.push_str(&format!(
                "    <visual>\n      {origin}\n      <geometry>\n        {shape}\n      </geometry>\n      {material}\n    </visual>\n"
            ));
            links.push_str(&format!(
                "    <collision name=\"{geom_name}\">\n      {origin}\n      <geometry>\n        {shape}\n      </geometry>\n    </collision>\n"
            ));
        }
        links.push_str("  </link>\n");
        if let Some(parent) = parent {
            let origin = format!("<origin xyz=\"{}\" rpy=\"0 0 0\"/>", body.get("pos").unwrap_or("0 0 0"));
            match body.child("joint") {
                Some(joint) => {
                    let j = joint.get("name").unwrap();
                    let range: Vec<&str> = joint.get("range").unwrap().split_whitespace().collect();
                    let v = velocity[j].as_float().unwrap();
                    joints.push_str(&format!(
                        "  <joint name=\"{j}\" type=\"revolute\">\n    {origin}\n    <parent link=\"{parent}\"/>\n    <child link=\"{name}\"/>\n    <axis xyz=\"{}\"/>\n    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{v}\"/>\n  </joint>\n",
                        joint.get("axis").unwrap(),
                        range[0],
                        range[1],
                        effort(j)
                    ));
                }
                None => joints.push_str(&format!(
                    "  <joint name=\"{name}_fixed\" type=\"fixed\">\n    {origin}\n    <parent link=\"{parent}\"/>\n    <child link=\"{name}\"/>\n  </joint>\n"
                )),
            }
        }
        for child in body.all("body") {
            visit(child, Some(name), links, joints, effort, velocity);
        }
    }
    visit(pelvis, None, &mut links, &mut joints, &effort, velocity);
    format!(
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n\
         <!-- hrp2_like.urdf: the HRP-2-like humanoid of mjcf/hrp2_like.xml as a URDF, generated by tests/urdf.rs\n     \
         (regenerate it with the ignored test regenerate_hrp2_urdf there). Links = the MJCF's bodies with\n     \
         their inertials and geoms (capsules as URDF 1.2 / urdf-rs <capsule>); joints = its hinges with their ranges, the\n     \
         motors' torque limits as effort and hrp2_like.toml's speed limits; the welded sole plates are fixed joints.\n     \
         Armature, sites, sensors and the keyframe are not URDF: hrp2_like_import.toml gives them to the importer. -->\n\
         <robot name=\"hrp2_like\">\n  <material name=\"robot\">\n    <color rgba=\"0.75 0.75 0.8 1\"/>\n  </material>\n{links}{joints}</robot>\n"
    )
}

#[test]
#[ignore = "writes mjcf/urdf/hrp2_like.urdf"]
fn regenerate_hrp2_urdf() {
    std::fs::write(root().join("mjcf/urdf/hrp2_like.urdf"), hrp2_urdf()).unwrap();
}

#[test]
fn the_shipped_hrp2_urdf_is_generated_from_the_hand_written_mjcf() {
    let shipped = std::fs::read_to_string(root().join("mjcf/urdf/hrp2_like.urdf")).unwrap();
    assert!(shipped == hrp2_urdf(), "mjcf/urdf/hrp2_like.urdf is stale: run cargo test --release --test urdf -- --ignored regenerate_hrp2_urdf");
}

// ---------------------------------------------------------------------------
// Round trip.
// ---------------------------------------------------------------------------


fn imported_hrp2() -> (Arc<Robot>, Scratch) {
    import_shipped("mjcf/urdf/hrp2_like.urdf", "mjcf/urdf/hrp2_like_import.toml")
}

#[test]
fn the_imported_hrp2_has_the_hand_written_models_sizes_mass_and_limits() {
    let (imported, _out) = imported_hrp2();
    let original = common::hrp2();
    let (a, b) = (&original.model, &imported.model);
    assert_eq!((a.nq(), a.nv(), a.nu()), (b.nq(), b.nv(), b.nu()));
    assert!((original.mass - imported.mass).abs() < 1e-3, "mass {} kg vs {} kg", imported.mass, original.mass);
    assert_eq!(original.joints.len(), imported.joints.len());
    for (o, i) in original.joints.iter().zip(&imported.joints) {
        assert_eq!(o.name, i.name);
        assert_eq!((o.qpos_index, o.dof_index), (i.qpos_index, i.dof_index), "{}", o.name);
        assert_eq!(o.position_limits, i.position_limits, "{}", o.name);
        assert_eq!(o.torque_limit, i.torque_limit, "{}", o.name);
        assert_eq!(o.velocity_limit, i.velocity_limit, "{}", o.name);
    }
    for (o, i) in original.soles.iter().zip(&imported.soles) {
        assert_eq!(o.name, i.name);
        assert_eq!(o.corners, i.corners);
    }
    let key_gap = (&original.nominal_qpos - &imported.nominal_qpos).amax();
    assert!(key_gap < 1e-6, "the keyframes differ by {key_gap:e}");
}

#[test]
fn the_imported_hrp2_has_the_same_mass_matrix_and_com_at_half_sitting() {
    let (imported, _out) = imported_hrp2();
    let original = common::hrp2();
    let q = original.nominal_qpos.clone();
    let v = DVector::zeros(original.model.nv());
    let mut a = RobotData::new(&original).unwrap();
    let mut b = RobotData::new(&imported).unwrap();
    a.update(q.as_slice(), v.as_slice()).unwrap();
    b.update(q.as_slice(), v.as_slice()).unwrap();
    let m_gap = (&a.mass_matrix - &b.mass_matrix).amax();
    let com_gap = (a.com - b.com).amax();
    let bias_gap = (&a.bias - &b.bias).amax();
    println!("|ΔM| {m_gap:e}, |ΔCoM| {com_gap:e} m, |Δbias| {bias_gap:e}");
    assert!(m_gap < 1e-6, "mass matrices differ by {m_gap:e}");
    assert!(com_gap < 1e-6, "CoMs differ by {com_gap:e} m");
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        assert!((fa.position - fb.position).amax() < 1e-6, "a sole, hand, trunk or root frame moved: {} vs {}", fa.position, fb.position);
    }
    // The sole plate stays a welded body, so its F/T sensor means what the hand-written one does.
    assert_eq!(imported.model.body_name(imported.soles[0].body), "r_foot");
}


#[test]
fn the_imported_hrp2_stands_ten_seconds() {
    let (robot, _out) = imported_hrp2();
    let (com_drift, sole_slide, fallbacks) = stand(&robot, 10.0);
    assert!(fallbacks.is_empty(), "every tick must solve: {fallbacks:?} did not");
    assert!(com_drift < 0.005, "CoM drifted {:.2} mm", com_drift * 1e3);
    assert!(sole_slide < 0.002, "a sole slid {:.3} mm", sole_slide * 1e3);
}

#[test]
fn the_imported_hrp2_steps_and_reaches_the_ball_like_the_hand_written_model() {
    let (imported, _out) = imported_hrp2();
    let settings = ReachSettings { mode: Mode::CpStep, ..Default::default() };
    let report = run_reach(&imported, &settings, |_| {}).expect("the scenario runs");
    let original = run_reach(&common::hrp2(), &settings, |_| {}).expect("the scenario runs");
    for (what, r) in [("imported", &report), ("hand-written", &original)] {
        println!("{what}: {:?}; final hand distance {:.1} mm; timeline {:?}", r.end, r.final_hand_distance * 1e3, r.timeline);
    }
    assert!(!report.fell(), "{:?}", report.end);
    assert!(report.time >= 3.999);
    assert!(!report.timeline.lift_offs.is_empty() && !report.timeline.touchdowns.is_empty(), "one foot must step and land");
    assert!(report.final_hand_distance < 0.02, "the hand ends {:.1} mm from the ball", report.final_hand_distance * 1e3);
    assert_eq!(report.fell(), original.fell());
    assert_eq!(report.timeline.lift_offs.len(), original.timeline.lift_offs.len(), "as many steps as the hand-written model");
    assert!((report.ball - original.ball).norm() < 1e-6, "same ball");
}

// ---------------------------------------------------------------------------
// A toy biped for the error cases, meshes and fixed-joint merging.
// ---------------------------------------------------------------------------


#[test]
fn the_toy_biped_imports_loads_and_merges_its_fixed_links() {
    let (_dir, result, out) = toy_import(&toy_urdf(), "");
    let files = result.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(files.len(), 2);
    let robot = Arc::new(Robot::from_description_file(out.0.join("toy.toml")).unwrap());
    assert_eq!((robot.model.nq(), robot.model.nv(), robot.model.nu()), (11, 10, 4));
    assert!((robot.mass - 14.5).abs() < 1e-12, "mass {}", robot.mass);
    assert!(robot.model.body("battery").is_err(), "the battery is merged into the base");
    // Soles on the floor in the keyframe.
    let simulation = Simulation::new(&robot).unwrap();
    for sole in &robot.soles {
        let z = simulation.data().site_position(sole.site)[2];
        assert!(z.abs() < 1e-9, "sole at z = {z}");
    }
    assert_eq!(robot.joints.iter().map(|j| j.torque_limit).collect::<Vec<_>>(), vec![80.0, 40.0, 80.0, 40.0]);
    assert_eq!(robot.joints[0].velocity_limit, 5.0);
}

#[test]
fn a_merged_fixed_link_has_the_same_whole_body_inertia_as_a_moving_one() {
    // The battery welded (merged: mass sum, CoM, parallel axes, rotated tensors)
    // against the battery on a hinge at q = 0: the free flyer's 6x6 block of M
    // is the whole robot's spatial inertia, and the CoM is the same.
    let merged = toy_urdf();
    let hinged = merged.replace(
        r#"<joint name="battery_mount" type="fixed"><origin xyz="-0.05 0.02 0.12" rpy="0.1 0.2 -0.4"/><parent link="base"/><child link="battery"/></joint>"#,
        r#"<joint name="battery_mount" type="revolute"><origin xyz="-0.05 0.02 0.12" rpy="0.1 0.2 -0.4"/><parent link="base"/><child link="battery"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>"#,
    );
    assert_ne!(merged, hinged);
    let load = |urdf: &str| {
        let (_dir, result, out) = toy_import(urdf, "");
        result.unwrap_or_else(|e| panic!("{e}"));
        Arc::new(Robot::from_description_file(out.0.join("toy.toml")).unwrap())
    };
    let (a, b) = (load(&merged), load(&hinged));
    assert_eq!(b.model.nv(), a.model.nv() + 1);
    let mut qa = a.nominal_qpos.clone();
    qa[3] = 0.9;
    qa[4] = 0.3;
    qa[5] = -0.2;
    qa[6] = 0.1;
    let n = (qa[3] * qa[3] + qa[4] * qa[4] + qa[5] * qa[5] + qa[6] * qa[6]).sqrt();
    for k in 3..7 {
        qa[k] /= n;
    }
    // The hinged model has the battery angle right after the free joint.
    let mut qb = DVector::zeros(b.model.nq());
    qb.rows_mut(0, 7).copy_from(&qa.rows(0, 7));
    qb.rows_mut(8, a.model.nq() - 7).copy_from(&qa.rows(7, a.model.nq() - 7));
    let mut da = RobotData::new(&a).unwrap();
    let mut db = RobotData::new(&b).unwrap();
    da.update(qa.as_slice(), DVector::zeros(a.model.nv()).as_slice()).unwrap();
    db.update(qb.as_slice(), DVector::zeros(b.model.nv()).as_slice()).unwrap();
    let block_gap = (da.mass_matrix.view((0, 0), (6, 6)) - db.mass_matrix.view((0, 0), (6, 6))).amax();
    let com_gap = (da.com - db.com).amax();
    println!("whole-body inertia gap {block_gap:e}, CoM gap {com_gap:e}");
    assert!(block_gap < 1e-9 && com_gap < 1e-12);
}

#[test]
fn malformed_xml_is_rejected_with_its_position() {
    let urdf = toy_urdf().replacen("</link>", "", 1);
    assert_rejected(&urdf, |e| matches!(e, ImportError::Urdf { .. }), &["toy.urdf", "<link name=\"base\"> (line 3)"]);
    let urdf = toy_urdf().replacen("<link name=\"battery\">", "<link name=\"battery>", 1);
    assert_rejected(&urdf, |e| matches!(e, ImportError::Urdf { .. }), &["toy.urdf", "Line: 4"]);
}

#[test]
fn a_joint_whose_parent_link_does_not_exist_is_rejected() {
    let urdf = toy_urdf().replace(r#"<parent link="r_leg"/>"#, r#"<parent link="r_thigh"/>"#);
    assert_rejected(&urdf, |e| matches!(e, ImportError::UnknownLink { .. }), &["r_ankle", "r_thigh", "parent"]);
}

#[test]
fn a_kinematic_loop_is_rejected() {
    let closing = r#"<joint name="closing" type="fixed"><parent link="l_foot"/><child link="r_leg"/></joint></robot>"#;
    let urdf = toy_urdf().replace("</robot>", closing);
    assert_rejected(&urdf, |e| matches!(e, ImportError::KinematicLoop { .. }), &["r_leg", "r_hip", "closing"]);
    // A loop with no way in: every link of it has a parent.
    let cycle = r#"<link name="a">X</link><link name="b">X</link>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#
        .replace('X', &inertial(1.0, ""));
    let urdf = toy_urdf().replace("</robot>", &cycle);
    assert_rejected(&urdf, |e| matches!(e, ImportError::KinematicLoop { .. }), &["a -> b -> a"]);
}

#[test]
fn a_missing_mesh_is_rejected_with_its_file_name() {
    let urdf = toy_urdf().replace(
        r#"<geometry><cylinder radius="0.04" length="0.4"/></geometry></collision></link>
  <link name="l_foot">"#,
        r#"<geometry><mesh filename="package://toy/meshes/left_leg.stl"/></geometry></collision></link>
  <link name="l_foot">"#,
    );
    assert!(urdf.contains("left_leg.stl"));
    assert_rejected(&urdf, |e| matches!(e, ImportError::Mesh { .. }), &["left_leg.stl", "l_leg"]);
}

#[test]
fn a_link_without_inertia_is_rejected() {
    let urdf = toy_urdf().replacen(&inertial(2.0, "<origin xyz=\"0 0 -0.25\"/>"), "", 1);
    assert_rejected(&urdf, |e| matches!(e, ImportError::Inertia { .. }), &["r_leg", "inertial"]);
}

#[test]
fn a_bad_inertia_or_a_missing_effort_is_rejected() {
    let urdf = toy_urdf().replacen(r#"<mass value="0.5"/>"#, r#"<mass value="-0.5"/>"#, 1);
    assert_rejected(&urdf, |e| matches!(e, ImportError::Inertia { .. }), &["r_foot", "-0.5"]);
    let urdf = toy_urdf().replacen(r#"ixx="0.01" ixy="0""#, r#"ixx="-0.01" ixy="0""#, 1);
    assert_rejected(&urdf, |e| matches!(e, ImportError::Inertia { .. }), &["base", "negative principal moment", "[import.inertial.base]"]);
    let urdf = toy_urdf().replacen(r#"effort="40""#, r#"effort="0""#, 1);
    assert_rejected(&urdf, |e| matches!(e, ImportError::Joint { .. }), &["r_ankle", "effort"]);
}

#[test]
fn continuous_and_prismatic_joints_locked_joints_and_massless_sole_frames() {
    // The right ankle continuous (unlimited), a prismatic toe on the left foot,
    // the left ankle locked at its posture angle, and the right sole on a massless
    // frame welded under the foot (it stays a body of its own for the F/T sensor).
    let urdf = toy_urdf()
        .replace(r#"<joint name="r_ankle" type="revolute">"#, r#"<joint name="r_ankle" type="continuous">"#)
        .replace(
            "</robot>",
            r#"<link name="r_sole_frame"/>
  <joint name="r_sole_mount" type="fixed"><origin xyz="0 0 -0.05"/><parent link="r_foot"/><child link="r_sole_frame"/></joint>
  <link name="l_toe"><inertial><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="l_toe_slide" type="prismatic"><origin xyz="0.12 0 -0.04"/><parent link="l_foot"/><child link="l_toe"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.02" effort="10" velocity="0.5"/><dynamics damping="0.5"/></joint>
</robot>"#,
        );
    let robot_extra = "lock_joints = [\"l_ankle\"]\nposture = { l_ankle = 0.1 }";
    let (dir, urdf_path, robot_path) = toy_files(&urdf, robot_extra);
    std::fs::write(&robot_path, std::fs::read_to_string(&robot_path).unwrap().replace("link = \"r_foot\"\nheight = -0.05", "link = \"r_sole_frame\"\nheight = 0.0")).unwrap();
    let out = Scratch::new("variants-out");
    let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    imported.write(&out.0).unwrap();
    let robot = Robot::from_description_file(out.0.join("toy.toml")).unwrap();
    let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["r_hip", "r_ankle", "l_hip", "l_toe_slide"]);
    assert_eq!(robot.joints[1].position_limits, (f64::NEG_INFINITY, f64::INFINITY), "continuous: unlimited");
    assert_eq!(robot.joints[3].position_limits, (-0.01, 0.02));
    assert!(imported.mjcf.contains(r#"<joint name="l_toe_slide" type="slide" axis="1 0 0" range="-0.01 0.02" damping="0.5" armature="0.05"/>"#), "{}", imported.mjcf);
    assert_eq!(robot.model.body_name(robot.soles[0].body), "r_sole_frame");
    assert_eq!(robot.model.body_mass(robot.soles[0].body), 0.0);
    // The locked ankle welds the foot at 0.1 rad; being a sole link, it stays a (jointless) body.
    let foot = robot.model.body("l_foot").unwrap();
    assert_eq!(robot.model.body_dofs(foot).1, 0);
    assert!(imported.mjcf.contains(r#"<body name="l_foot" pos="0 0 -0.5" quat="0.9987502603949663 0 0.04997916927067833 0">"#));
    drop(dir);
}

#[test]
fn an_import_never_overwrites_its_inputs() {
    // mjcf = "toy_robot.xml" makes the description toy_robot.toml: the robot file itself.
    let (dir, urdf_path, robot_path) = toy_files(&toy_urdf(), "");
    std::fs::write(&robot_path, format!("mjcf = \"toy_robot.xml\"\n{TOY_ROBOT}")).unwrap();
    let before = std::fs::read_to_string(&robot_path).unwrap();
    let error = stepstack::urdf::run_import_command(&urdf_path, &robot_path, &dir.0).expect_err("must refuse");
    println!("{error}");
    assert!(matches!(error, ImportError::Output(_)) && error.to_string().contains("toy_robot.toml"));
    assert_eq!(std::fs::read_to_string(&robot_path).unwrap(), before);
    assert!(!dir.0.join("toy_robot.xml").exists());
}


#[test]
fn stl_meshes_are_found_through_package_dirs_and_can_be_dropped() {
    let urdf = toy_urdf().replace(
        r#"<geometry><cylinder radius="0.04" length="0.4"/></geometry></collision></link>
  <link name="l_foot">"#,
        r#"<geometry><mesh filename="package://toy/meshes/Leg.STL" scale="1 1 2"/></geometry></collision></link>
  <link name="l_foot">"#,
    );
    let (dir, urdf_path, robot_path) = toy_files(&urdf, "package_dirs = [\"packages\"]");
    let meshes = dir.0.join("packages/toy/meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::write(meshes.join("Leg.STL"), stl_box(0.04, 0.04, 0.1)).unwrap();
    let out = Scratch::new("mesh-out");
    let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    assert!(imported.mjcf.contains("<mesh name=\"Leg\" file=\"meshes/Leg.stl\"/>"), "{}", imported.mjcf);
    let files = imported.write(&out.0).unwrap();
    assert!(files.contains(&out.0.join("meshes/Leg.stl")));
    let robot = Robot::from_description_file(out.0.join("toy.toml")).unwrap();
    assert!(robot.model.geom("l_leg").is_ok());

    std::fs::write(&robot_path, TOY_ROBOT.replace("[import]\n", "[import]\npackage_dirs = [\"packages\"]\ncollision_meshes = false\n")).unwrap();
    let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    assert!(!imported.mjcf.contains("<mesh") && imported.meshes.is_empty());
}

// ---------------------------------------------------------------------------
// A URDF the project did not write: Unitree H1 (mjcf/urdf/unitree_h1/README.md).
// Its text is not redistributed here: fetch it from Unitree's repository
// (the README names the file and its checksum) and run
//   STEPSTACK_H1_URDF=/path/to/h1.urdf cargo test --release --test urdf -- --ignored h1
// ---------------------------------------------------------------------------

#[test]
#[ignore = "needs Unitree's h1.urdf, which is not shipped: set STEPSTACK_H1_URDF"]
fn the_unitree_h1_urdf_imports_loads_and_stands_five_seconds() {
    let urdf = std::env::var("STEPSTACK_H1_URDF").expect("STEPSTACK_H1_URDF names Unitree's h1.urdf");
    let (robot, _out) = import_shipped(&urdf, "mjcf/urdf/unitree_h1/h1_import.toml");
    let model = &robot.model;
    // 19 joints: 5 per leg, the torso, 4 per arm; the sensor and logo links are merged into the torso.
    assert_eq!((model.nq(), model.nv(), model.nu()), (26, 25, 19));
    assert!(model.body("imu_link").is_err() && model.body("torso_link").is_ok());
    // The sum of the URDF's link masses.
    let urdf_mass = 5.983 + 2.0 * (2.965 + 2.715 + 4.953 + 2.824 + 0.725) + 17.789 + 2.0 * (1.142 + 0.852 + 0.862 + 0.745);
    assert!((robot.mass - urdf_mass).abs() < 1e-9, "mass {} kg, the URDF's links {urdf_mass} kg", robot.mass);
    let knee = robot.joints.iter().find(|j| j.name == "left_knee_joint").unwrap();
    assert_eq!((knee.position_limits, knee.torque_limit, knee.velocity_limit), ((-0.26, 2.05), 300.0, 14.0));
    let (com_drift, sole_slide, fallbacks) = stand(&robot, 5.0);
    // H1's legs have no ankle roll, so the two flat feet's 12 contact rows
    // have rank 11; in the first milliseconds the soft contact's settling
    // velocity makes the damped contact condition of the hard level slightly
    // inconsistent (slack 1.6e-3): the controller uses the least-squares
    // compromise (HardRelaxed) there, and no tick falls back.
    assert!(fallbacks.is_empty(), "ticks {fallbacks:?} fell back");
    assert!(com_drift < 0.005, "CoM drifted {:.2} mm", com_drift * 1e3);
    assert!(sole_slide < 0.002, "a sole slid {:.3} mm", sole_slide * 1e3);
}

