//! URDF import of soles the robot file leaves out: proposed from the foot
//! links' collision geometry (a box, a mesh with a raised toe), partly
//! given, or refused when there is nothing to propose them from.

mod urdf_support;

use stepstack::urdf::{import, ImportError, ImportedModel, Sole};
use urdf_support::*;

/// The toy robot file with the soles' height and rectangle cut out, but
/// for the lines in `keep`.
fn robot_file_without_soles(keep: &[&str]) -> String {
    TOY_ROBOT
        .lines()
        .filter(|l| {
            let sole_geometry = ["height", "x_min", "x_max", "y_min", "y_max"].iter().any(|k| l.starts_with(k));
            !sole_geometry || keep.contains(l)
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn import_with(urdf: &str, robot_file: &str, files: &[(&str, String)]) -> (Result<ImportedModel, ImportError>, Scratch) {
    let (dir, urdf_path, robot_path) = toy_files(urdf, "");
    std::fs::write(&robot_path, robot_file).unwrap();
    for (relative, text) in files {
        put(&dir.0, relative, text);
    }
    (import(&urdf_path, &robot_path), dir)
}

fn geometry(s: &Sole) -> [f64; 5] {
    [s.height, s.x_min, s.x_max, s.y_min, s.y_max]
}

/// Within `tolerance`, m.
fn assert_sole(sole: &Sole, expected: [f64; 5], tolerance: f64) {
    let got = geometry(sole);
    assert!(got.iter().zip(&expected).all(|(a, b)| (a - b).abs() < tolerance), "sole {}: {got:?}, expected {expected:?}", sole.name);
}

#[test]
fn soles_left_out_are_proposed_from_the_foot_collision_boxes() {
    let given = import_with(&toy_urdf(), TOY_ROBOT, &[]).0.unwrap_or_else(|e| panic!("{e}"));
    let (proposed, _dir) = import_with(&toy_urdf(), &robot_file_without_soles(&[]), &[]);
    let proposed = proposed.unwrap_or_else(|e| panic!("{e}"));
    // The foot box (0.2 x 0.1 x 0.02 m at (0.03, 0, -0.04)) is the
    // rectangle and height the toy's robot file gives.
    for (p, g) in proposed.soles.iter().zip(&given.soles) {
        assert_sole(p, geometry(g), 1e-12);
    }
    assert_eq!(proposed.sole_proposals.len(), 2);
    let summary = proposed.summary(&[]);
    println!("{summary}");
    assert!(summary.contains(r#"sole "right" proposed from the collision geometry of link "r_foot" (box 0.2 x 0.1 x 0.02 m)"#));
    assert!((proposed.root_height - given.root_height).abs() < 1e-12);
}

#[test]
fn a_mesh_foot_gives_the_patch_that_touches_the_floor() {
    // A foot box with a toe 1 cm higher: the toe is not part of the sole.
    let mut foot = box_triangles([-0.06, -0.04, -0.06], [0.12, 0.04, -0.02]);
    foot.extend(box_triangles([0.12, -0.03, -0.05], [0.16, 0.03, -0.03]));
    let urdf = toy_urdf().replacen(
        r#"<geometry><box size="0.2 0.1 0.02"/></geometry>"#,
        r#"<geometry><mesh filename="package://toy/meshes/foot.stl"/></geometry>"#,
        1,
    );
    // Right sole: all proposed; left sole: only its rectangle (height given).
    let keep = ["height = -0.05"];
    let robot_file = robot_file_without_soles(&keep).replacen("height = -0.05\n", "", 1);
    assert_eq!(robot_file.matches("height").count(), 1);
    let (imported, _dir) = import_with(&urdf, &robot_file, &[("toy/meshes/foot.stl", ascii_stl(&foot))]);
    let imported = imported.unwrap_or_else(|e| panic!("{e}"));
    for p in &imported.sole_proposals {
        println!("{p}");
    }
    // The mesh is placed at the collision origin (0.03, 0, -0.04); STL
    // vertices are f32: 1e-6 m.
    assert_sole(&imported.soles[0], [-0.10, -0.03, 0.15, -0.04, 0.04], 1e-6);
    assert_sole(&imported.soles[1], [-0.05, -0.07, 0.13, -0.05, 0.05], 1e-12);
    assert!(!imported.mjcf.contains("foot.stl"), "the sole box replaces the foot mesh");
}

#[test]
fn a_sole_on_a_link_without_collision_geometry_must_be_given() {
    let urdf = toy_urdf().replacen(r#"<collision><origin xyz="0.03 0 -0.04"/><geometry><box size="0.2 0.1 0.02"/></geometry></collision>"#, "", 1);
    let (result, _dir) = import_with(&urdf, &robot_file_without_soles(&[]), &[]);
    let message = result.expect_err("nothing to propose the sole from").to_string();
    println!("{message}");
    for part in ["sole \"right\"", "r_foot", "no collision geometry", "x_min"] {
        assert!(message.contains(part), "the message does not name {part:?}");
    }
}
