//! Mesh files turned into what MuJoCo 2.2 reads best: binary STL.
//!
//! [`read`] takes STL (ASCII or binary), COLLADA (`.dae`) and OBJ through
//! `mesh-loader` and returns the file's triangles in its own frame, in
//! metres: every mesh of the file, merged into one triangle list.
//! [`bake`] applies a URDF `scale` (a mirroring scale, whose determinant is
//! negative, also reverses each triangle's winding so that the faces still
//! point outwards) and [`binary_stl`] writes the result with facet normals
//! that follow the winding.
//!
//! COLLADA: `mesh-loader` places geometry by node transforms in the wrong
//! order for nested nodes and leaves translations out of `<unit>`, so the
//! placement is done here: the visual scene is read with `roxmltree`, each
//! `<instance_geometry>` gets unit × parent × … × node (COLLADA's column
//! vectors, transforms in document order), and `mesh-loader` only reads the
//! geometry (with the visual scenes taken out of the text). A geometry
//! instanced twice appears twice; one the visual scene does not instance is
//! dropped. `<up_axis>` is not applied, as in ROS tools (rviz, MoveIt's
//! geometric_shapes), which read URDF meshes in the link frame whatever the
//! file declares; a file that declares another axis than Z_UP gets a note.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix4, Rotation3, Unit, Vector3};

/// A triangle: three corners, counter-clockwise seen from outside, m.
pub type Triangle = [[f64; 3]; 3];

/// The triangles of a mesh file, in its own frame, m.
#[derive(Clone, Debug, Default)]
pub struct SourceMesh {
    pub triangles: Vec<Triangle>,
    /// How many meshes (or COLLADA instances) the triangles were merged from.
    pub parts: usize,
    /// What the reading did that is worth a look (a unit applied, an up
    /// axis not applied, geometry dropped).
    pub notes: Vec<String>,
}

/// File extensions [`read`] converts.
pub const CONVERTED: [&str; 3] = ["stl", "dae", "obj"];

/// Reads a mesh file (format from the extension, lower case).
pub fn read(path: &Path, extension: &str) -> Result<SourceMesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read it: {e}"))?;
    let mesh = match extension {
        "dae" => read_collada(&bytes, path)?,
        "stl" | "obj" => {
            let scene = load(&bytes, path)?;
            let mut triangles = Vec::new();
            for m in &scene.meshes {
                triangles.extend(mesh_triangles(m, &Matrix4::identity()));
            }
            SourceMesh { triangles, parts: scene.meshes.len(), notes: Vec::new() }
        }
        other => return Err(format!("a .{other} mesh cannot be converted (STL, COLLADA and OBJ can)")),
    };
    if mesh.triangles.is_empty() {
        return Err("it holds no triangle".into());
    }
    if mesh.triangles.iter().flatten().flatten().any(|x| !x.is_finite()) {
        return Err("a vertex is not a finite number".into());
    }
    Ok(mesh)
}

/// `mesh-loader` on bytes; a panic inside it (it has some on malformed
/// input) becomes an error.
fn load(bytes: &[u8], path: &Path) -> Result<mesh_loader::Scene, String> {
    let loader = mesh_loader::Loader::default();
    match std::panic::catch_unwind(|| loader.load_from_slice(bytes, path)) {
        Ok(Ok(scene)) => Ok(scene),
        Ok(Err(e)) => Err(format!("mesh-loader cannot read it: {e}")),
        Err(_) => Err("mesh-loader failed on it (a malformed file?)".into()),
    }
}

/// The triangles of one loaded mesh, each corner mapped by `placement`.
fn mesh_triangles(mesh: &mesh_loader::Mesh, placement: &Matrix4<f64>) -> Vec<Triangle> {
    let vertex = |i: u32| -> Option<[f64; 3]> {
        let v = mesh.vertices.get(i as usize)?;
        let p = placement.transform_point(&nalgebra::Point3::new(v[0] as f64, v[1] as f64, v[2] as f64));
        Some([p.x, p.y, p.z])
    };
    let flip = placement.fixed_view::<3, 3>(0, 0).determinant() < 0.0;
    mesh.faces
        .iter()
        .filter_map(|f| {
            let (a, b, c) = (vertex(f[0])?, vertex(f[1])?, vertex(f[2])?);
            Some(if flip { [a, c, b] } else { [a, b, c] })
        })
        .collect()
}

/// An `<instance_geometry>`: the geometry's id and where it is placed.
struct Instance {
    geometry: String,
    placement: Matrix4<f64>,
}

/// What the COLLADA document says about units, axes and instances.
struct ColladaLayout {
    unit: f64,
    up_axis: Option<String>,
    instances: Vec<Instance>,
    /// Byte ranges of `<library_visual_scenes>` and `<scene>`, taken out
    /// before `mesh-loader` reads the geometry.
    scene_ranges: Vec<std::ops::Range<usize>>,
    unsupported: Vec<String>,
}

fn read_collada(bytes: &[u8], path: &Path) -> Result<SourceMesh, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "it is not UTF-8 text (a COLLADA file is XML)".to_string())?;
    let layout = collada_layout(text)?;
    let mut stripped = String::with_capacity(text.len());
    let mut at = 0;
    for range in &layout.scene_ranges {
        stripped.push_str(&text[at..range.start]);
        at = range.end;
    }
    stripped.push_str(&text[at..]);
    let scene = load(stripped.as_bytes(), path)?;
    let by_id: HashMap<&str, &mesh_loader::Mesh> = scene.meshes.iter().map(|m| (m.name.as_str(), m)).collect();
    let mut notes = layout.unsupported;
    let unit = nalgebra::Matrix4::new_scaling(layout.unit);
    let mut triangles = Vec::new();
    let mut used = std::collections::BTreeSet::new();
    for instance in &layout.instances {
        match by_id.get(instance.geometry.as_str()) {
            Some(mesh) => {
                triangles.extend(mesh_triangles(mesh, &(unit * instance.placement)));
                used.insert(instance.geometry.as_str());
            }
            None => notes.push(format!("its scene instances geometry {:?}, which holds no triangle mesh", instance.geometry)),
        }
    }
    let dropped = scene.meshes.iter().filter(|m| !used.contains(m.name.as_str()) && !m.faces.is_empty()).count();
    if dropped > 0 {
        notes.push(format!("{dropped} of its geometries are not in its visual scene: left out"));
    }
    if layout.unit != 1.0 {
        notes.push(format!("its unit ({} m) is applied", layout.unit));
    }
    if let Some(axis) = layout.up_axis.filter(|a| a != "Z_UP") {
        notes.push(format!("its <up_axis> {axis} is not applied (as in rviz and MoveIt: URDF meshes are read in the link frame)"));
    }
    Ok(SourceMesh { triangles, parts: layout.instances.len(), notes })
}

fn numbers(node: roxmltree::Node<'_, '_>, count: usize) -> Result<Vec<f64>, String> {
    let values: Vec<f64> = node
        .text()
        .unwrap_or("")
        .split_whitespace()
        .map(|w| w.replace(',', ".").parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("<{}> on line {} holds a word that is not a number", node.tag_name().name(), line(node)))?;
    if values.len() != count {
        return Err(format!("<{}> on line {} holds {} numbers, not {count}", node.tag_name().name(), line(node), values.len()));
    }
    Ok(values)
}

fn line(node: roxmltree::Node<'_, '_>) -> u32 {
    node.document().text_pos_at(node.range().start).row
}

/// The first child element of `node` named `name`.
fn child<'a, 'input>(node: roxmltree::Node<'a, 'input>, name: &str) -> Option<roxmltree::Node<'a, 'input>> {
    node.children().find(|c| c.tag_name().name() == name)
}

fn collada_layout(text: &str) -> Result<ColladaLayout, String> {
    let document = roxmltree::Document::parse(text).map_err(|e| format!("it is not well-formed XML: {e}"))?;
    let root = document.root_element();
    if root.tag_name().name() != "COLLADA" {
        return Err("its root element is not <COLLADA>".into());
    }
    let mut layout = ColladaLayout { unit: 1.0, up_axis: None, instances: Vec::new(), scene_ranges: Vec::new(), unsupported: Vec::new() };
    if let Some(asset) = child(root, "asset") {
        if let Some(unit) = child(asset, "unit").and_then(|u| u.attribute("meter")) {
            layout.unit = unit
                .replace(',', ".")
                .parse::<f64>()
                .ok()
                .filter(|u| u.is_finite() && *u > 0.0)
                .ok_or_else(|| format!("its <unit meter=\"{unit}\"> is not a positive number"))?;
        }
        layout.up_axis = child(asset, "up_axis").and_then(|a| a.text()).map(|t| t.trim().to_string());
    }
    let scenes: Vec<roxmltree::Node<'_, '_>> = root.children().filter(|c| c.tag_name().name() == "library_visual_scenes").collect();
    let chosen = child(root, "scene")
        .and_then(|s| child(s, "instance_visual_scene"))
        .and_then(|i| i.attribute("url"))
        .map(|u| u.trim_start_matches('#').to_string());
    for library in &scenes {
        for scene in library.children().filter(|c| c.tag_name().name() == "visual_scene") {
            let is_chosen = match &chosen {
                Some(id) => scene.attribute("id") == Some(id.as_str()),
                None => true,
            };
            if is_chosen {
                for node in scene.children().filter(|c| c.tag_name().name() == "node") {
                    visit_node(node, &Matrix4::identity(), &mut layout)?;
                }
            }
        }
        layout.scene_ranges.push(library.range());
    }
    if let Some(scene) = child(root, "scene") {
        layout.scene_ranges.push(scene.range());
    }
    layout.scene_ranges.sort_by_key(|r| r.start);
    Ok(layout)
}

/// Collects the instances under a `<node>` whose parent is placed at `parent`.
fn visit_node(node: roxmltree::Node<'_, '_>, parent: &Matrix4<f64>, layout: &mut ColladaLayout) -> Result<(), String> {
    let mut local = Matrix4::identity();
    for element in node.children().filter(|c| c.is_element()) {
        let transform = match element.tag_name().name() {
            "matrix" => Some(Matrix4::from_row_slice(&numbers(element, 16)?)),
            "translate" => Some(Matrix4::new_translation(&Vector3::from_column_slice(&numbers(element, 3)?))),
            "scale" => Some(Matrix4::new_nonuniform_scaling(&Vector3::from_column_slice(&numbers(element, 3)?))),
            "rotate" => {
                let r = numbers(element, 4)?;
                let axis = Vector3::new(r[0], r[1], r[2]);
                if axis.norm() < 1e-12 {
                    Some(Matrix4::identity())
                } else {
                    Some(Rotation3::from_axis_angle(&Unit::new_normalize(axis), r[3].to_radians()).to_homogeneous())
                }
            }
            "lookat" | "skew" => {
                layout.unsupported.push(format!("its <{}> on line {} is not applied", element.tag_name().name(), line(element)));
                None
            }
            _ => None,
        };
        if let Some(t) = transform {
            local *= t;
        }
    }
    let placement = parent * local;
    for element in node.children().filter(|c| c.is_element()) {
        match element.tag_name().name() {
            "instance_geometry" => {
                let url = element.attribute("url").unwrap_or("");
                layout.instances.push(Instance { geometry: url.trim_start_matches('#').to_string(), placement });
            }
            "node" => visit_node(element, &placement, layout)?,
            "instance_node" => layout.unsupported.push(format!("its <instance_node> on line {} is not followed: that part is left out", line(element))),
            _ => {}
        }
    }
    Ok(())
}

/// The triangles scaled by a URDF `scale` (per axis), in f32 as STL keeps
/// them; a negative determinant reverses each triangle's winding.
pub fn bake(mesh: &SourceMesh, scale: [f64; 3]) -> Vec<[[f32; 3]; 3]> {
    let flip = scale[0] * scale[1] * scale[2] < 0.0;
    let map = |p: &[f64; 3]| [(p[0] * scale[0]) as f32, (p[1] * scale[1]) as f32, (p[2] * scale[2]) as f32];
    mesh.triangles
        .iter()
        .map(|[a, b, c]| if flip { [map(a), map(c), map(b)] } else { [map(a), map(b), map(c)] })
        .collect()
}

/// The outward normal of a triangle from its winding (zero when degenerate).
pub fn normal(t: &[[f32; 3]; 3]) -> [f32; 3] {
    let v = |p: &[f32; 3]| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let n = (v(&t[1]) - v(&t[0])).cross(&(v(&t[2]) - v(&t[0])));
    let length = n.norm();
    if length > 0.0 { [(n.x / length) as f32, (n.y / length) as f32, (n.z / length) as f32] } else { [0.0; 3] }
}

/// A binary STL of the triangles; `source` names the file in the header.
pub fn binary_stl(triangles: &[[[f32; 3]; 3]], source: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * triangles.len());
    let mut header = [b' '; 80];
    // A binary STL header must not start with "solid" (readers take that for ASCII).
    let tag = format!("binary STL by stepstack's URDF importer from {source}");
    let tag: Vec<u8> = tag.bytes().filter(|b| b.is_ascii_graphic() || *b == b' ').take(80).collect();
    header[..tag.len()].copy_from_slice(&tag);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        for x in normal(t).iter().chain(t.iter().flatten()) {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}
