//! URDF import: a URDF (parsed with `urdf-rs`) plus a robot file become an
//! MJCF scene and a robot description that [`crate::robot::Robot`] accepts.
//!
//! MuJoCo 2.2's own URDF compiler welds the base to the world, drops effort
//! limits and adds no actuators or sensors; this importer instead writes
//! - a free joint on the root link, and every revolute, continuous and
//!   prismatic joint with its axis, limits (continuous: unlimited), damping
//!   and friction (as `frictionloss`), plus the armature the robot file gives;
//! - fixed joints merged into the parent body as MuJoCo does: transforms
//!   composed, inertias combined (mass sum, mass-weighted CoM,
//!   parallel-axis theorem). The exception is a sole link attached by a
//!   fixed joint, which stays a welded body of its own so that the
//!   force/torque sensor measures across that joint, as a foot F/T sensor
//!   does (mjcf/hrp2_like.xml's `*_foot`);
//! - inertials as given: `diaginertia` (+ `quat` from the origin rpy) when
//!   the tensor is diagonal, else `fullinertia` in the body axes;
//! - one `motor` per joint, gear 1, ctrlrange ± the URDF effort limit, named
//!   after the joint, in joint order;
//! - collision geometry (box, cylinder, capsule, sphere, mesh), and visual
//!   geometry with contype/conaffinity 0. STL, COLLADA and OBJ meshes are
//!   converted to binary STL, one file per (mesh, scale), mirroring scales
//!   included (`mesh.rs`, [`geometry`]); MSH files are copied;
//! - from the robot file's `[import]` table (see [`settings`]): sole boxes
//!   with force/torque/touch sensors and corner sites (the rectangle
//!   proposed from the foot's collision geometry where the robot file
//!   leaves it out, see [`soles`]), hand sites, armature, the nominal
//!   posture keyframe with the root height that puts the lowest sole corner
//!   at z = 0 (found by forward kinematics in MuJoCo), the floor, light,
//!   tracking camera, target ball and off-screen size.
//!
//! Inertia rules: see [`inertia`]. In short, a welded link may be massless
//! or a point mass; a body on a joint needs a positive mass and three
//! positive moments; every bad link is named in one error with the setting
//! that fixes it.
//!
//! Nothing is written unless everything succeeded: [`import`] builds the
//! scene in memory and validates it in a temporary folder (MuJoCo compiles
//! it, meshes included, and [`crate::robot::Robot::new`] accepts it); then
//! [`ImportedModel::write`] stages the files beside the output folder,
//! checks them there again and moves them into place (`stage.rs`).

pub mod geometry;
pub mod inertia;
mod mesh;
pub mod mjcf;
pub mod settings;
pub mod soles;
mod stage;
pub mod tree;
mod xmlcheck;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::robot::{Robot, RobotDescription};
use crate::sim::{Data, Model};

pub use inertia::InertiaProblem;
pub use settings::{ImportHand, ImportSettings, ImportSole, RobotFile};
pub use soles::Sole;

/// Why an import failed. Every variant names the element at fault.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("URDF {path} cannot be parsed: {message}")]
    Urdf { path: PathBuf, message: String },
    #[error("robot file {path}: {message}")]
    RobotFile { path: PathBuf, message: String },
    #[error("robot file {path}: {message}")]
    Setting { path: PathBuf, message: String },
    #[error("URDF: {message}")]
    Structure { message: String },
    #[error("URDF: joint {joint:?} names {role} link {link:?}, which does not exist")]
    UnknownLink { joint: String, role: &'static str, link: String },
    #[error("URDF: kinematic loop: {message}")]
    KinematicLoop { message: String },
    #[error("URDF: joint {joint:?}: {message}")]
    Joint { joint: String, message: String },
    /// Every link whose inertia cannot be used.
    #[error("{}", inertia::describe(.problems))]
    Inertia { problems: Vec<InertiaProblem> },
    #[error("URDF: link {link:?}: {message}")]
    Geometry { link: String, message: String },
    #[error("URDF: link {link:?}: mesh {file:?}: {message}")]
    Mesh { link: String, file: String, message: String },
    #[error("MuJoCo rejected the generated model: {message}")]
    Compile { message: String },
    #[error("the generated robot does not pass stepstack's checks: {message}")]
    Robot { message: String },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{0}")]
    Output(String),
}

/// A validated import, held in memory until [`ImportedModel::write`].
#[derive(Clone, Debug)]
pub struct ImportedModel {
    /// Robot name (from the robot file).
    pub name: String,
    /// File name of the MJCF, e.g. `hrp2_like_import.xml`.
    pub mjcf_name: String,
    /// File name of the description, e.g. `hrp2_like_import.toml`.
    pub description_name: String,
    /// The MJCF document.
    pub mjcf: String,
    /// The robot description (TOML).
    pub description: String,
    /// Mesh files to write beside the MJCF.
    pub meshes: Vec<MeshFile>,
    /// Root height of the nominal keyframe, m.
    pub root_height: f64,
    pub nq: usize,
    pub nv: usize,
    pub nu: usize,
    /// Robot mass, kg.
    pub mass: f64,
    /// Links merged into another body: (link, body, joint).
    pub merged_links: Vec<(String, String, String)>,
    /// The soles as imported (given or proposed).
    pub soles: Vec<Sole>,
    /// For each sole proposed from collision geometry: what was chosen.
    pub sole_proposals: Vec<String>,
    /// Things changed, dropped or worth a look: a visual mesh that cannot
    /// be read, a mesh file's merged parts or unit, a balanced inertia, a
    /// tilted sole, MuJoCo's own warnings.
    pub warnings: Vec<String>,
    /// Files the import read, which writing must not replace.
    inputs: Vec<PathBuf>,
}

/// A mesh file of the output.
#[derive(Clone, Debug)]
pub struct MeshFile {
    /// The files it was made from.
    pub sources: Vec<PathBuf>,
    /// Path relative to the output folder, e.g. `meshes/foot.stl`.
    pub file: String,
    /// Contents (binary STL, or a copied MSH).
    pub bytes: Vec<u8>,
}

/// Imports a URDF with its robot file; writes nothing (see [`ImportedModel::write`]).
pub fn import(urdf_path: impl AsRef<Path>, robot_file_path: impl AsRef<Path>) -> Result<ImportedModel, ImportError> {
    let urdf_path = urdf_path.as_ref();
    let robot_file_path = robot_file_path.as_ref();
    let file = RobotFile::from_file(robot_file_path, urdf_path)
        .map_err(|message| ImportError::RobotFile { path: robot_file_path.to_path_buf(), message })?;
    let text = std::fs::read_to_string(urdf_path).map_err(|source| ImportError::Io { path: urdf_path.to_path_buf(), source })?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| {
        let mut message = e.to_string();
        if let Some(where_) = xmlcheck::diagnose(&text) {
            message = format!("{message}: {where_}");
        }
        ImportError::Urdf { path: urdf_path.to_path_buf(), message }
    })?;
    let tree = tree::build(&robot, urdf_path, &file, &mjcf::reserved_geom_names(&file))?;
    check_roles(&tree, &file)?;
    let (soles, sole_proposals) = soles::resolve(&tree, &file)?;
    let description = description_toml(&tree, &file, &soles, urdf_path)?;
    let source = format!("{} and {}", display_name(urdf_path), display_name(robot_file_path));
    let meshes: Vec<MeshFile> =
        tree.meshes.iter().map(|m| MeshFile { sources: m.sources.clone(), file: m.file.clone(), bytes: m.bytes.clone() }).collect();

    let temp = stage::TempDir::new()?;
    let mesh_files: Vec<(String, &[u8])> = meshes.iter().map(|m| (m.file.clone(), m.bytes.as_slice())).collect();
    stage::write_files(&temp.0, &mesh_files)?;
    let mjcf_path = temp.0.join(&file.mjcf_name);
    let load = |xml: &str| -> Result<Arc<Model>, ImportError> {
        std::fs::write(&mjcf_path, xml).map_err(|source| ImportError::Write { path: mjcf_path.clone(), source })?;
        Model::from_xml_file(&mjcf_path).map(Arc::new).map_err(|e| {
            // The temporary folder is gone by the time the message is read.
            let message = e.to_string().replace(&format!("{}/", temp.0.display()), "");
            ImportError::Compile { message: explain_compile(&message, &tree) }
        })
    };
    crate::sim::take_warnings();
    // First pass with the root at z = 0: forward kinematics gives the sole height.
    let model = load(&mjcf::write(&tree, &file, &soles, 0.0, &source))?;
    let (root_height, sole_warnings) = root_height(&model, &file, &soles)?;
    let xml = mjcf::write(&tree, &file, &soles, root_height, &source);
    let model = load(&xml)?;
    let robot = check_robot(&description, &temp.0.join(file.description_name()), &model)?;
    let mut warnings = tree.warnings.clone();
    warnings.extend(sole_warnings);
    warnings.extend(crate::sim::take_warnings().into_iter().map(|w| format!("MuJoCo: {w}")));
    let mut inputs = vec![urdf_path.to_path_buf(), robot_file_path.to_path_buf()];
    inputs.extend(tree.meshes.iter().flat_map(|m| m.sources.iter().cloned()));
    Ok(ImportedModel {
        name: file.name.clone(),
        mjcf_name: file.mjcf_name.clone(),
        description_name: file.description_name(),
        mjcf: xml,
        description,
        meshes,
        root_height,
        nq: model.nq(),
        nv: model.nv(),
        nu: model.nu(),
        mass: robot.mass,
        merged_links: tree.merged.clone(),
        soles,
        sole_proposals,
        warnings,
        inputs,
    })
}

/// The robot a description and a compiled model make, as the controller
/// would load it (`description_path` gives the folder it is resolved in).
fn check_robot(description: &str, description_path: &Path, model: &Arc<Model>) -> Result<Robot, ImportError> {
    let mut parsed = RobotDescription::from_toml_str(description, description_path).map_err(|e| ImportError::Robot { message: e.to_string() })?;
    parsed.folder = description_path.parent().map(Path::to_path_buf).unwrap_or_default();
    Robot::new(parsed, Arc::clone(model)).map_err(|e| ImportError::Robot { message: e.to_string() })
}

/// MuJoCo's compile error with the mesh it names traced back to the URDF.
fn explain_compile(message: &str, tree: &tree::Tree) -> String {
    let mut text = message.trim_end().to_string();
    let named = message.split("Object name = ").nth(1).and_then(|rest| rest.split(',').next()).map(str::trim);
    if let Some(asset) = named.and_then(|n| tree.meshes.iter().find(|m| m.name == n)) {
        let uses: Vec<&str> = asset.uses.iter().map(|(f, _)| f.as_str()).collect();
        text.push_str(&format!(
            "\n(mesh {:?} is {}, made from {} of link {})",
            asset.name,
            asset.file,
            uses.join(", "),
            asset.links.join(", ")
        ));
        if message.contains("qhull") {
            text.push_str(
                "\nMuJoCo builds the convex hull of every collision mesh, and this one is flat or degenerate: \
                 fix the mesh, or set collision_meshes = false in [import] to drop mesh collision geometry",
            );
        }
    }
    text
}

/// Imports and writes in one go. Returns the files written.
pub fn run_import_command(urdf: &Path, robot_file: &Path, out: &Path) -> Result<Vec<PathBuf>, ImportError> {
    import(urdf, robot_file)?.write(out)
}

fn display_name(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string())
}

impl ImportedModel {
    /// Path of the description once written to `out`.
    pub fn description_path(&self, out: &Path) -> PathBuf {
        out.join(&self.description_name)
    }

    /// Path of the MJCF once written to `out`.
    pub fn mjcf_path(&self, out: &Path) -> PathBuf {
        out.join(&self.mjcf_name)
    }

    /// Writes the MJCF, the description and the meshes into `out`, all or
    /// nothing: they are staged beside `out`, compiled and checked there,
    /// then moved into place; a failure leaves no output folder and no partial file.
    pub fn write(&self, out: &Path) -> Result<Vec<PathBuf>, ImportError> {
        let mut files: Vec<(String, &[u8])> =
            vec![(self.mjcf_name.clone(), self.mjcf.as_bytes()), (self.description_name.clone(), self.description.as_bytes())];
        files.extend(self.meshes.iter().map(|m| (m.file.clone(), m.bytes.as_slice())));
        for (k, (file, _)) in files.iter().enumerate() {
            if files[..k].iter().any(|(other, _)| other.eq_ignore_ascii_case(file)) {
                return Err(ImportError::Output(format!("two output files are named {file}: an importer bug, please report it")));
            }
            let target = out.join(file);
            if let Some(input) = self.inputs.iter().find(|i| same_file(i, &target)) {
                return Err(ImportError::Output(format!(
                    "writing {} would replace the input {}: choose another output folder or `mjcf` name",
                    target.display(),
                    input.display()
                )));
            }
        }
        let staged = stage::Staged::new(out, &files)?;
        let model = Model::from_xml_file(staged.path().join(&self.mjcf_name)).map(Arc::new).map_err(|e| {
            // The staging folder is gone by the time the message is read.
            ImportError::Compile { message: e.to_string().replace(&format!("{}/", staged.path().display()), "") }
        })?;
        check_robot(&self.description, &staged.path().join(&self.description_name), &model)?;
        staged.commit(out)
    }

    /// What the CLI prints after writing `files`: sizes, mass, the soles
    /// (and how they were chosen), merged links and every warning.
    pub fn summary(&self, files: &[PathBuf]) -> String {
        let mut text = format!(
            "stepstack import: {} (nq {}, nv {}, nu {}, {:.3} kg, root at z = {:.4} m in the nominal posture)\n",
            self.name, self.nq, self.nv, self.nu, self.mass, self.root_height
        );
        text.push_str(&format!("wrote {} files:\n", files.len()));
        for file in files {
            text.push_str(&format!("  {}\n", file.display()));
        }
        for sole in &self.soles {
            text.push_str(&format!(
                "sole {:?}: link {:?}, surface at z = {:.4} m in the link frame, x in [{:.4}, {:.4}], y in [{:.4}, {:.4}] m\n",
                sole.name, sole.link, sole.height, sole.x_min, sole.x_max, sole.y_min, sole.y_max
            ));
        }
        for proposal in &self.sole_proposals {
            text.push_str(&format!("  {proposal}\n"));
        }
        if !self.merged_links.is_empty() {
            text.push_str(&format!("{} links merged into their parent bodies by fixed joints\n", self.merged_links.len()));
        }
        if self.warnings.is_empty() {
            text.push_str("no warnings\n");
        } else {
            let n = self.warnings.len();
            text.push_str(&format!("{n} warning{}:\n", if n == 1 { "" } else { "s" }));
            for w in &self.warnings {
                text.push_str(&format!("  warning: {w}\n"));
            }
        }
        text
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The root body must be the URDF's root link, and the trunk a body.
fn check_roles(tree: &tree::Tree, file: &RobotFile) -> Result<(), ImportError> {
    let setting = |message: String| ImportError::Setting { path: file.path.clone(), message };
    let root = &tree.bodies[0].name;
    if &file.root_body != root {
        return Err(setting(match tree.links.get(&file.root_body) {
            Some(p) if p.body == 0 => format!("root_body {:?} is merged into the root link {root:?} by a fixed joint: name {root:?}", file.root_body),
            _ => format!("root_body must be the URDF's root link {root:?} (it gets the free joint), not {:?}", file.root_body),
        }));
    }
    match tree.links.get(&file.trunk_body) {
        None => return Err(setting(format!("trunk_body: the URDF has no link {:?}", file.trunk_body))),
        Some(p) if p.merged_by.is_some() => {
            return Err(setting(format!(
                "trunk_body {:?} is merged into body {:?} by fixed joint {:?}: name {:?}",
                file.trunk_body,
                tree.bodies[p.body].name,
                p.merged_by.as_deref().unwrap_or(""),
                tree.bodies[p.body].name
            )))
        }
        Some(_) => {}
    }
    Ok(())
}

/// The description the controller reads: the robot file's fields, with the
/// soles, hands and MJCF name the import made, and the URDF's speed limits
/// under the robot file's.
fn description_toml(tree: &tree::Tree, file: &RobotFile, soles: &[Sole], urdf_path: &Path) -> Result<String, ImportError> {
    use toml::Value;
    let mut table = file.description.clone();
    table.insert("mjcf".into(), Value::String(file.mjcf_name.clone()));
    let soles: Vec<Value> = soles
        .iter()
        .map(|s| {
            let p = s.prefix.clone();
            let (body, _, _) = mjcf::sole_frame(tree, s);
            let mut t = toml::Table::new();
            t.insert("name".into(), Value::String(s.name.clone()));
            t.insert("site".into(), Value::String(p.clone()));
            t.insert("geom".into(), Value::String(p.clone()));
            t.insert("body".into(), Value::String(tree.bodies[body].name.clone()));
            t.insert(
                "corner_sites".into(),
                Value::Array(["fr", "fl", "bl", "br"].iter().map(|c| Value::String(format!("{p}_corner_{c}"))).collect()),
            );
            t.insert("force_sensor".into(), Value::String(format!("{p}_force")));
            t.insert("torque_sensor".into(), Value::String(format!("{p}_torque")));
            t.insert("touch_sensor".into(), Value::String(format!("{p}_touch")));
            for (k, v) in [("x_min", s.x_min), ("x_max", s.x_max), ("y_min", s.y_min), ("y_max", s.y_max)] {
                t.insert(k.into(), Value::Float(v));
            }
            Value::Table(t)
        })
        .collect();
    table.insert("soles".into(), Value::Array(soles));
    let hands: Vec<Value> = file
        .import
        .hands
        .iter()
        .map(|h| {
            let mut t = toml::Table::new();
            t.insert("name".into(), Value::String(h.name.clone()));
            t.insert("site".into(), Value::String(h.site()));
            t.insert("body".into(), Value::String(tree.bodies[tree.links[&h.link].body].name.clone()));
            Value::Table(t)
        })
        .collect();
    table.insert("hands".into(), Value::Array(hands));
    let mut limits: toml::Table = tree::velocity_limits(tree).into_iter().map(|(k, v)| (k, Value::Float(v))).collect();
    if let Some(Value::Table(given)) = file.description.get("velocity_limits") {
        for (k, v) in given {
            limits.insert(k.clone(), v.clone());
        }
    }
    table.insert("velocity_limits".into(), Value::Table(limits));
    let body = toml::to_string(&table).map_err(|e| ImportError::Output(format!("cannot write the description: {e}")))?;
    Ok(format!(
        "# Robot description generated by stepstack's URDF importer from {} and {}.\n# Do not edit: change the robot file and import again.\n{body}",
        display_name(urdf_path),
        display_name(&file.path)
    ))
}

/// Height of the root that puts the lowest sole corner at z = 0, found by
/// MuJoCo's forward kinematics at the nominal keyframe (root at z = 0).
fn root_height(model: &Arc<Model>, file: &RobotFile, soles: &[Sole]) -> Result<(f64, Vec<String>), ImportError> {
    let sim = |e: crate::sim::SimError| ImportError::Compile { message: e.to_string() };
    let key = model.key(&file.nominal_keyframe).map_err(sim)?;
    let mut data = Data::new(model).map_err(sim)?;
    data.reset_to_keyframe(key).map_err(sim)?;
    data.kinematics();
    let mut lowest = f64::INFINITY;
    let mut sole_z = Vec::new();
    let mut warnings = Vec::new();
    for sole in soles {
        let p = &sole.prefix;
        for c in ["fr", "fl", "bl", "br"] {
            let site = model.site(&format!("{p}_corner_{c}")).map_err(sim)?;
            lowest = lowest.min(data.site_position(site)[2]);
        }
        let site = model.site(p).map_err(sim)?;
        sole_z.push(data.site_position(site)[2]);
        let tilt = data.site_rotation(site)[8].clamp(-1.0, 1.0).acos();
        if tilt > 0.5f64.to_radians() {
            warnings.push(format!("sole {:?} is tilted {:.2}° from level in the nominal posture", sole.name, tilt.to_degrees()));
        }
    }
    if (sole_z[0] - sole_z[1]).abs() > 1e-3 {
        warnings.push(format!(
            "the soles are {:.1} mm apart in height in the nominal posture: only the lower one touches the floor",
            (sole_z[0] - sole_z[1]).abs() * 1e3
        ));
    }
    Ok((-lowest, warnings))
}
