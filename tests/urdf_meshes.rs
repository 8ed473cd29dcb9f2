//! URDF import of meshes: a mirrored mesh used twice, COLLADA and OBJ files
//! converted (placement, unit, several parts) and drawn, and an import that
//! fails after meshes were staged leaving nothing behind.

mod urdf_support;

use std::path::Path;
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use stepstack::robot::Robot;
use stepstack::sim::{Data, Model, OffscreenRenderer};
use stepstack::urdf::{import, ImportError};
use urdf_support::*;

/// The right leg's collision cylinder (the first in the toy URDF).
const LEG_CYLINDER: &str = r#"<geometry><cylinder radius="0.04" length="0.4"/></geometry>"#;

/// The toy biped with the legs' collision geometry replaced, right then left.
fn toy_with_leg_geometry(right: &str, left: &str) -> String {
    let urdf = toy_urdf().replacen(LEG_CYLINDER, right, 1).replacen(LEG_CYLINDER, left, 1);
    assert!(!urdf.contains(LEG_CYLINDER));
    urdf
}

/// ∫ over the box [lo, hi] of x_i x_j, per unit density.
fn second_moment(lo: [f64; 3], hi: [f64; 3], i: usize, j: usize) -> f64 {
    let volume: f64 = (0..3).map(|k| hi[k] - lo[k]).product();
    let mean = |k: usize| (hi[k] + lo[k]) / 2.0;
    let mean_square = |k: usize| (hi[k].powi(3) - lo[k].powi(3)) / (3.0 * (hi[k] - lo[k]));
    volume * if i == j { mean_square(i) } else { mean(i) * mean(j) }
}

/// The inertia tensor about the origin of a uniform box, per unit density.
fn box_inertia_about_origin(lo: [f64; 3], hi: [f64; 3]) -> Matrix3<f64> {
    let s = |i, j| second_moment(lo, hi, i, j);
    Matrix3::new(
        s(1, 1) + s(2, 2),
        -s(0, 1),
        -s(0, 2),
        -s(0, 1),
        s(0, 0) + s(2, 2),
        -s(1, 2),
        -s(0, 2),
        -s(1, 2),
        s(0, 0) + s(1, 1),
    )
}

/// Mass and rotational block of the mass matrix (the inertia about the
/// body origin) of a free body carrying only `mesh_file`, as MuJoCo
/// computes it from the mesh with density 1000.
fn mujoco_mesh_inertia(folder: &Path, mesh_file: &str) -> (f64, Matrix3<f64>) {
    let xml = format!(
        r#"<mujoco><compiler inertiafromgeom="true"/><asset><mesh name="m" file="{mesh_file}"/></asset>
<worldbody><body name="b"><freejoint/><geom type="mesh" mesh="m" density="1000"/></body></worldbody></mujoco>"#
    );
    let path = put(folder, "inertia_check.xml", xml);
    let model = Arc::new(Model::from_xml_file(&path).unwrap_or_else(|e| panic!("{e}")));
    let mut data = Data::new(&model).unwrap();
    data.forward().unwrap();
    let mut m = vec![0.0; 36];
    data.full_mass_matrix(&mut m).unwrap();
    (m[0], Matrix3::from_fn(|i, j| m[6 * (3 + i) + 3 + j]))
}

#[test]
fn a_mirrored_mesh_used_twice_gives_two_mirrored_geoms_with_the_right_volume_and_inertia() {
    // One STL, used by the right leg as it is and by the left leg mirrored
    // in y, as URDFs of symmetric robots do.
    let (lo, hi) = ([0.02, 0.01, -0.3], [0.06, 0.05, -0.1]);
    let urdf = toy_with_leg_geometry(
        r#"<geometry><mesh filename="package://toy/meshes/leg.stl"/></geometry>"#,
        r#"<geometry><mesh filename="package://toy/meshes/leg.stl" scale="1 -1 1"/></geometry>"#,
    );
    let (dir, urdf_path, robot_path) = toy_files(&urdf, "");
    put(&dir.0, "toy/meshes/leg.stl", ascii_stl(&box_triangles(lo, hi)));
    let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    let files: Vec<&str> = imported.meshes.iter().map(|m| m.file.as_str()).collect();
    assert_eq!(files, ["meshes/leg.stl", "meshes/leg_2.stl"], "one output file per (file, scale)");
    assert!(imported.mjcf.contains(r#"<mesh name="leg" file="meshes/leg.stl"/>"#), "{}", imported.mjcf);
    assert!(imported.mjcf.contains(r#"<mesh name="leg_2" file="meshes/leg_2.stl"/>"#), "the scale is baked in: {}", imported.mjcf);
    let out = Scratch::new("mirror-out");
    let out_folder = out.0.join("toy");
    imported.write(&out_folder).unwrap_or_else(|e| panic!("{e}"));
    let robot = Arc::new(Robot::from_description_file(out_folder.join("toy.toml")).unwrap());
    // Both geoms in the scene, mirror images of each other about the
    // sagittal plane (MuJoCo places a mesh geom at the mesh's centroid).
    let mut data = Data::new(&robot.model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    data.kinematics();
    let at = |name: &str| {
        let g = robot.model.geom(name).unwrap_or_else(|e| panic!("geom {name} is not in the scene: {e}")).index();
        Vector3::from_column_slice(&data.geom_xpos()[3 * g..3 * g + 3])
    };
    let (right, left) = (at("r_leg"), at("l_leg"));
    println!("geoms at {right:?} and {left:?}");
    assert!((right - Vector3::new(left.x, -left.y, left.z)).amax() < 1e-6, "not mirrored: {right:?} and {left:?}");
    assert!((right.y - (-0.1 + 0.03)).abs() < 1e-6, "the right geom is not at its mesh's centroid");

    // The mirrored file: every triangle is the original's with y negated
    // and its winding reversed, and every facet normal points out of the box.
    let plain = read_binary_stl(&out_folder.join("meshes/leg.stl"));
    let mirrored = read_binary_stl(&out_folder.join("meshes/leg_2.stl"));
    assert_eq!((plain.len(), mirrored.len()), (12, 12));
    let flip = |p: [f32; 3]| [p[0], -p[1], p[2]];
    for ((_, a), (_, b)) in plain.iter().zip(&mirrored) {
        assert_eq!([flip(a[0]), flip(a[2]), flip(a[1])], *b);
    }
    for (facets, y_sign) in [(&plain, 1.0), (&mirrored, -1.0)] {
        let centre = Vector3::new((lo[0] + hi[0]) / 2.0, y_sign * (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0);
        for (normal, t) in facets.iter() {
            let v = |p: [f32; 3]| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            let winding = (v(t[1]) - v(t[0])).cross(&(v(t[2]) - v(t[0]))).normalize();
            assert!((v(*normal) - winding).norm() < 1e-6, "the facet normal follows the winding");
            let outward = (v(t[0]) + v(t[1]) + v(t[2])) / 3.0 - centre;
            assert!(winding.dot(&outward) > 0.0, "a facet faces into the box");
        }
    }

    // Volume and inertia as MuJoCo computes them from each file: the box's,
    // and its mirror image's (products of inertia with y change sign).
    // Vertices are f32 in STL: 1e-6 relative.
    let volume: f64 = (0..3).map(|k| hi[k] - lo[k]).product();
    let expected = box_inertia_about_origin(lo, hi) * 1000.0;
    let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    for (file, expected) in [("meshes/leg.stl", expected), ("meshes/leg_2.stl", mirror * expected * mirror)] {
        let (mass, inertia) = mujoco_mesh_inertia(&out_folder, file);
        println!("{file}: mass {mass} kg (box {} kg); inertia about the origin {inertia}", 1000.0 * volume);
        assert!((mass / 1000.0 - volume).abs() < 1e-6 * volume, "{file}: volume {} m^3, the box's {volume}", mass / 1000.0);
        assert!((inertia - expected).amax() < 1e-6 * expected.amax(), "{file}: inertia {inertia} against {expected}");
    }
}

/// A COLLADA document: `geometries` (id → triangles) and a visual scene.
fn collada(unit: f64, up_axis: &str, geometries: &[(&str, Vec<[[f64; 3]; 3]>)], scene: &str) -> String {
    let mut library = String::new();
    for (id, triangles) in geometries {
        let positions: Vec<String> = triangles.iter().flatten().flatten().map(|x| x.to_string()).collect();
        let indices: Vec<String> = (0..3 * triangles.len()).map(|i| i.to_string()).collect();
        library.push_str(&format!(
            r##"<geometry id="{id}" name="{id}"><mesh>
  <source id="{id}-pos"><float_array id="{id}-array" count="{}">{}</float_array>
    <technique_common><accessor source="#{id}-array" count="{}" stride="3"><param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
  <vertices id="{id}-vtx"><input semantic="POSITION" source="#{id}-pos"/></vertices>
  <triangles count="{}"><input semantic="VERTEX" source="#{id}-vtx" offset="0"/><p>{}</p></triangles>
</mesh></geometry>
"##,
            positions.len(),
            positions.join(" "),
            3 * triangles.len(),
            triangles.len(),
            indices.join(" ")
        ));
    }
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="{unit}" name="unit"/><up_axis>{up_axis}</up_axis></asset>
  <library_geometries>
{library}  </library_geometries>
  <library_visual_scenes><visual_scene id="scene" name="scene">{scene}</visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##
    )
}

fn bounds(facets: &[([f32; 3], [[f32; 3]; 3])]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in facets.iter().flat_map(|(_, t)| t.iter()) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn close(a: [f32; 3], b: [f64; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| (*x as f64 - y).abs() < 1e-6)
}

#[test]
fn collada_and_obj_meshes_are_placed_in_metres_as_their_files_say() {
    // In centimetres: a unit cube instanced twice, once under a rotated
    // parent node (child translation first, then the parent's rotation),
    // and a geometry no node instances.
    let cube = box_triangles([0.0; 3], [1.0; 3]);
    let scene = r##"<node id="parent"><rotate>0 0 1 90</rotate><node id="child"><translate>2 0 0</translate><instance_geometry url="#cube"/></node></node>
      <node id="lifted"><translate>0 0 5</translate><instance_geometry url="#cube"/></node>"##;
    let dae = collada(0.01, "Y_UP", &[("cube", cube.clone()), ("spare", cube)], scene);
    let obj = "o part\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    let urdf = toy_with_leg_geometry(
        r#"<geometry><mesh filename="package://toy/meshes/parts.dae"/></geometry>"#,
        r#"<geometry><mesh filename="package://toy/meshes/tetra.obj"/></geometry>"#,
    );
    let (dir, urdf_path, robot_path) = toy_files(&urdf, "");
    put(&dir.0, "toy/meshes/parts.dae", dae);
    put(&dir.0, "toy/meshes/tetra.obj", obj);
    let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    for w in &imported.warnings {
        println!("warning: {w}");
    }
    let warned = |what: &str| imported.warnings.iter().any(|w| w.contains("parts.dae") && w.contains(what));
    assert!(warned("unit (0.01 m) is applied"));
    assert!(warned("1 of its geometries are not in its visual scene"));
    assert!(warned("<up_axis> Y_UP is not applied"));
    assert!(warned("parts.dae (2)"), "the collision mesh's two instances are merged");
    let out = Scratch::new("collada-out");
    imported.write(&out.0).unwrap_or_else(|e| panic!("{e}"));
    let parts = read_binary_stl(&out.0.join("meshes/parts.stl"));
    assert_eq!(parts.len(), 24, "two instances of a 12-triangle cube");
    let corners: Vec<[f32; 3]> = parts.iter().flat_map(|(_, t)| t.iter().copied()).collect();
    // (2..3, 0..1, 0..1) cm turned a quarter about z, and (0..1, 0..1, 5..6) cm.
    for expected in [[-0.01, 0.02, 0.0], [0.0, 0.03, 0.01], [0.0, 0.0, 0.05], [0.01, 0.01, 0.06]] {
        assert!(corners.iter().any(|c| close(*c, expected)), "no corner at {expected:?}");
    }
    let (lo, hi) = bounds(&parts);
    assert!(close(lo, [-0.01, 0.0, 0.0]) && close(hi, [0.01, 0.03, 0.06]), "bounds {lo:?} {hi:?}");
    let tetra = read_binary_stl(&out.0.join("meshes/tetra.stl"));
    assert_eq!(tetra.len(), 4);
    let (lo, hi) = bounds(&tetra);
    assert!(close(lo, [0.0; 3]) && close(hi, [0.1; 3]), "bounds {lo:?} {hi:?}");
    assert!(Robot::from_description_file(out.0.join("toy.toml")).is_ok());
}

/// Pixels that are clearly red (the test's visual mesh).
fn red_fraction(rgb: &[u8]) -> f64 {
    rgb.chunks_exact(3).filter(|p| p[0] > 150 && p[1] < 90 && p[2] < 90).count() as f64 / (rgb.len() / 3) as f64
}

/// The imported toy's nominal posture seen from the front.
fn render_front(description: &Path) -> Vec<u8> {
    let robot = Robot::from_description_file(description).unwrap();
    let mut data = Data::new(&robot.model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    data.forward().unwrap();
    let mut renderer = OffscreenRenderer::new(&robot.model, 320, 240).expect("renderer");
    renderer.set_free_camera([0.0, 0.0, 0.7], 2.0, 180.0, -10.0);
    let mut rgb = Vec::new();
    renderer.render(&mut data, &[], &mut rgb).expect("render");
    rgb
}

#[test]
fn a_collada_visual_mesh_is_drawn_in_a_rendered_frame() {
    // A red 0.3 m cube in decimetres on top of the base, as a visual only.
    let cube = box_triangles([-1.5, -1.5, 1.0], [1.5, 1.5, 4.0]);
    let dae = collada(0.1, "Z_UP", &[("cube", cube)], r##"<node id="n"><instance_geometry url="#cube"/></node>"##);
    let visual = r#"<visual><geometry><mesh filename="package://toy/meshes/cube.dae"/></geometry><material name="red"><color rgba="1 0 0 1"/></material></visual></link>"#;
    let urdf = toy_urdf().replacen("</collision></link>", &format!("</collision>{visual}"), 1);
    assert!(urdf.contains("cube.dae"));
    let out = Scratch::new("render-out");
    let mut fractions = Vec::new();
    for (tag, extra) in [("with", ""), ("without", "visual_meshes = false")] {
        let (dir, urdf_path, robot_path) = toy_files(&urdf, extra);
        // The red target ball would count as the mesh.
        let robot_file = std::fs::read_to_string(&robot_path).unwrap();
        std::fs::write(&robot_path, format!("{robot_file}\n[import.scene]\ntarget_ball = false\n")).unwrap();
        put(&dir.0, "toy/meshes/cube.dae", &dae);
        let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
        let folder = out.0.join(tag);
        imported.write(&folder).unwrap_or_else(|e| panic!("{e}"));
        let fraction = red_fraction(&render_front(&folder.join("toy.toml")));
        println!("{tag} the visual mesh: {:.2} % of the frame is red", 100.0 * fraction);
        fractions.push(fraction);
    }
    // The cube covers about 0.3 m x 0.3 m of a frame 2 m away: several per cent.
    assert!(fractions[0] > 0.02, "the visual mesh is not drawn: {:.3} % red", 100.0 * fractions[0]);
    assert!(fractions[1] < 0.001, "red without the mesh: {:.3} %", 100.0 * fractions[1]);
}

#[test]
fn a_failure_after_meshes_were_staged_leaves_no_output_folder() {
    // A flat collision mesh (four points in a plane) after a good one:
    // MuJoCo fails on its convex hull once both are staged.
    let flat = [[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.0]], [[0.0, 0.0, 0.0], [0.1, 0.1, 0.0], [0.0, 0.1, 0.0]]];
    let urdf = toy_with_leg_geometry(
        r#"<geometry><mesh filename="package://toy/meshes/leg.stl"/></geometry>"#,
        r#"<geometry><mesh filename="package://toy/meshes/plate.stl"/></geometry>"#,
    );
    let (dir, urdf_path, robot_path) = toy_files(&urdf, "");
    put(&dir.0, "toy/meshes/leg.stl", ascii_stl(&box_triangles([-0.03; 3], [0.03; 3])));
    put(&dir.0, "toy/meshes/plate.stl", ascii_stl(&flat));
    let parent = Scratch::new("failed-out");
    let out = parent.0.join("robot");
    let error = stepstack::urdf::run_import_command(&urdf_path, &robot_path, &out).expect_err("a flat collision mesh fails");
    let message = error.to_string();
    println!("{message}");
    assert!(matches!(error, ImportError::Compile { .. }));
    for cause in ["plate.stl", "l_leg", "collision_meshes = false"] {
        assert!(message.contains(cause), "the message does not name {cause:?}");
    }
    assert!(!out.exists(), "a failed import left an output folder");
    assert!(parent.is_empty(), "a failed import left files beside the output folder");

    // A failure while moving files into an existing folder (a file where
    // the meshes folder goes) puts everything back as it was.
    let urdf = toy_urdf().replacen(LEG_CYLINDER, r#"<geometry><mesh filename="package://toy/meshes/leg.stl"/></geometry>"#, 1);
    std::fs::write(&urdf_path, urdf).unwrap();
    let imported = import(&urdf_path, &robot_path).unwrap_or_else(|e| panic!("{e}"));
    std::fs::create_dir_all(&out).unwrap();
    put(&out, "meshes", "not a folder");
    put(&out, "toy.toml", "an earlier import");
    let error = imported.write(&out).expect_err("meshes/ cannot be made");
    println!("{error}");
    let mut left: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["meshes", "toy.toml"], "the folder holds what it held");
    assert_eq!(std::fs::read_to_string(out.join("toy.toml")).unwrap(), "an earlier import");
    assert_eq!(std::fs::read_dir(&parent.0).unwrap().count(), 1, "no staging folder is left beside the output");
}
