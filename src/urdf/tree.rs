//! From a parsed URDF to the body tree of the MJCF: fixed joints merged into
//! their parent as MuJoCo's own URDF compiler does (transforms composed,
//! inertias combined, see [`super::inertia`]), moving joints kept, geometry
//! placed ([`super::geometry`]).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

pub use super::geometry::{GeomSpec, MeshAsset, Shape, SoleGeometry};
use super::geometry::GeometryBuilder;
use super::inertia::{self, InertiaProblem, LinkInertia};
pub use super::inertia::InertialSpec;
use super::settings::RobotFile;
use super::ImportError;

/// A URDF `<origin>` as an isometry (rpy: R = Rz(yaw) Ry(pitch) Rx(roll)).
pub fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// A hinge or a slide.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Hinge,
    Slide,
}

/// A moving joint of the MJCF.
#[derive(Clone, Debug)]
pub struct JointSpec {
    pub name: String,
    pub kind: JointKind,
    /// Unit axis in the body frame.
    pub axis: Vector3<f64>,
    /// Position limits, None: unlimited.
    pub range: Option<(f64, f64)>,
    pub damping: f64,
    pub frictionloss: f64,
    pub armature: f64,
    /// Torque (force) limit of its motor.
    pub effort: f64,
    /// Nominal posture value.
    pub posture: f64,
    /// URDF speed limit, when finite and positive.
    pub velocity: Option<f64>,
}

/// A body of the MJCF.
#[derive(Clone, Debug)]
pub struct BodySpec {
    pub name: String,
    /// Pose in the parent body (the world for the root).
    pub pose: Isometry3<f64>,
    /// None: the root (free joint) or a link welded by a fixed joint and kept as a body.
    pub joint: Option<JointSpec>,
    pub inertial: Option<InertialSpec>,
    pub mass: f64,
    pub geoms: Vec<GeomSpec>,
    pub children: Vec<usize>,
    /// URDF links this body is made of (first: the one it is named after).
    pub links: Vec<String>,
}

/// Where a URDF link ended up.
#[derive(Clone, Debug)]
pub struct LinkPlace {
    pub body: usize,
    /// body_from_link.
    pub transform: Isometry3<f64>,
    /// Fixed or locked joint that merged it into that body, if any.
    pub merged_by: Option<String>,
}

/// The MJCF body tree.
#[derive(Clone, Debug)]
pub struct Tree {
    /// Pre-order: body 0 is the root; a body's children follow it.
    pub bodies: Vec<BodySpec>,
    pub links: HashMap<String, LinkPlace>,
    pub meshes: Vec<MeshAsset>,
    pub warnings: Vec<String>,
    /// Collision geometry of the sole links whose sole is to be proposed.
    pub sole_geometry: HashMap<String, SoleGeometry>,
    /// Link, body it was merged into, joint that merged it.
    pub merged: Vec<(String, String, String)>,
}

impl Tree {
    /// Moving joints in MuJoCo's order (the bodies' pre-order).
    pub fn joints(&self) -> impl Iterator<Item = &JointSpec> {
        self.bodies.iter().filter_map(|b| b.joint.as_ref())
    }

    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
}

/// Joint, link and setting names checked, joints indexed by parent link.
struct Graph<'a> {
    robot: &'a urdf_rs::Robot,
    link_index: HashMap<&'a str, usize>,
    /// Joints whose parent is the link, in URDF order.
    children: Vec<Vec<usize>>,
    root: usize,
}

fn graph(robot: &urdf_rs::Robot) -> Result<Graph<'_>, ImportError> {
    if robot.links.is_empty() {
        return Err(ImportError::Structure { message: "the URDF has no <link>".into() });
    }
    let mut link_index = HashMap::new();
    for (i, link) in robot.links.iter().enumerate() {
        if link.name.is_empty() {
            return Err(ImportError::Structure { message: format!("link number {} has no name", i + 1) });
        }
        if link_index.insert(link.name.as_str(), i).is_some() {
            return Err(ImportError::Structure { message: format!("two links are named {:?}", link.name) });
        }
    }
    let mut joint_names = BTreeSet::new();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        if !joint_names.insert(joint.name.as_str()) {
            return Err(ImportError::Structure { message: format!("two joints are named {:?}", joint.name) });
        }
        let find = |role: &'static str, name: &str| {
            link_index.get(name).copied().ok_or_else(|| ImportError::UnknownLink { joint: joint.name.clone(), role, link: name.to_string() })
        };
        let parent = find("parent", &joint.parent.link)?;
        let child = find("child", &joint.child.link)?;
        if parent == child {
            return Err(ImportError::KinematicLoop {
                message: format!("joint {:?} connects link {:?} to itself", joint.name, joint.child.link),
            });
        }
        if let Some(other) = parent_joint[child] {
            return Err(ImportError::KinematicLoop {
                message: format!(
                    "link {:?} is the child of two joints, {:?} and {:?}: a URDF must be a tree",
                    joint.child.link, robot.joints[other].name, joint.name
                ),
            });
        }
        parent_joint[child] = Some(j);
        children[parent].push(j);
    }
    // A link whose chain of parents comes back to itself is in a loop.
    let parent_link = |l: usize| parent_joint[l].map(|j| link_index[robot.joints[j].parent.link.as_str()]);
    for start in 0..robot.links.len() {
        let mut seen = vec![start];
        let mut l = start;
        while let Some(p) = parent_link(l) {
            if p == start {
                // Parent to child: start, ..., start.
                let mut names = vec![robot.links[start].name.as_str()];
                names.extend(seen.iter().rev().map(|&i| robot.links[i].name.as_str()));
                return Err(ImportError::KinematicLoop {
                    message: format!("the joints form a loop through links {}", names.join(" -> ")),
                });
            }
            if seen.len() > robot.links.len() {
                break;
            }
            seen.push(p);
            l = p;
        }
    }
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
    if roots.len() != 1 {
        let names: Vec<&str> = roots.iter().map(|&l| robot.links[l].name.as_str()).collect();
        return Err(ImportError::Structure {
            message: format!("the URDF has {} root links ({}): it must be one tree with one root", roots.len(), names.join(", ")),
        });
    }
    Ok(Graph { robot, link_index, children, root: roots[0] })
}

struct Builder<'a> {
    graph: Graph<'a>,
    file: &'a RobotFile,
    sole_links: BTreeSet<&'a str>,
    locked: BTreeSet<&'a str>,
    tree: Tree,
    /// Per body: the inertias of its links in the body frame.
    inertias: Vec<Vec<(LinkInertia, Isometry3<f64>)>>,
    /// Links whose inertia cannot be used (all reported at once).
    problems: Vec<InertiaProblem>,
    geometry: GeometryBuilder<'a>,
}

/// Builds the body tree. `reserved` holds geom names the importer adds itself.
pub fn build(robot: &urdf_rs::Robot, urdf_path: &Path, file: &RobotFile, reserved: &[String]) -> Result<Tree, ImportError> {
    let graph = graph(robot)?;
    check_settings(&graph, file)?;
    let mut builder = Builder {
        sole_links: file.import.soles.iter().map(|s| s.link.as_str()).collect(),
        locked: file.import.lock_joints.iter().map(String::as_str).collect(),
        graph,
        file,
        tree: Tree {
            bodies: Vec::new(),
            links: HashMap::new(),
            meshes: Vec::new(),
            warnings: Vec::new(),
            sole_geometry: HashMap::new(),
            merged: Vec::new(),
        },
        inertias: Vec::new(),
        problems: Vec::new(),
        geometry: GeometryBuilder::new(file, urdf_path, &robot.materials, reserved),
    };
    let root = builder.graph.root;
    let root_body = builder.new_body(root, Isometry3::identity(), None, None);
    builder.visit(root, root_body, Isometry3::identity(), None)?;
    builder.finish_inertias()?;
    let Builder { mut tree, mut geometry, .. } = builder;
    tree.warnings.extend(geometry.finish_warnings());
    tree.meshes = geometry.assets;
    tree.sole_geometry = geometry.sole_geometry;
    Ok(tree)
}

/// Every name the robot file uses must exist in the URDF.
fn check_settings(graph: &Graph<'_>, file: &RobotFile) -> Result<(), ImportError> {
    let robot = graph.robot;
    let joints: HashMap<&str, &urdf_rs::Joint> = robot.joints.iter().map(|j| (j.name.as_str(), j)).collect();
    let moving = |j: &urdf_rs::Joint| {
        matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic)
    };
    let setting = |message: String| ImportError::Setting { path: file.path.clone(), message };
    let import = &file.import;
    for (table, names) in [
        ("armature", import.armature.keys().collect::<Vec<_>>()),
        ("effort", import.effort.keys().collect()),
        ("damping", import.damping.keys().collect()),
        ("posture", import.posture.keys().collect()),
        ("lock_joints", import.lock_joints.iter().collect()),
    ] {
        for name in names {
            match joints.get(name.as_str()) {
                None => return Err(setting(format!("[import.{table}] names joint {name:?}, which the URDF does not have"))),
                Some(j) if !moving(j) => {
                    return Err(setting(format!("[import.{table}] names joint {name:?}, which is not a revolute, continuous or prismatic joint")))
                }
                _ => {}
            }
        }
    }
    if let Some(name) = file.description.get("velocity_limits").and_then(|v| v.as_table()).and_then(|t| t.keys().find(|k| !joints.contains_key(k.as_str()))) {
        return Err(setting(format!("[velocity_limits] names joint {name:?}, which the URDF does not have")));
    }
    for link in import.inertial.keys() {
        if !graph.link_index.contains_key(link.as_str()) {
            return Err(setting(format!("[import.inertial.{link}]: the URDF has no link {link:?}")));
        }
    }
    for sole in &import.soles {
        if !graph.link_index.contains_key(sole.link.as_str()) {
            return Err(setting(format!("sole {:?}: the URDF has no link {:?}", sole.name, sole.link)));
        }
        if graph.link_index[sole.link.as_str()] == graph.root {
            return Err(setting(format!("sole {:?}: link {:?} is the root link", sole.name, sole.link)));
        }
    }
    if import.soles[0].link == import.soles[1].link {
        return Err(setting("the two soles are on the same link".into()));
    }
    for hand in &import.hands {
        if !graph.link_index.contains_key(hand.link.as_str()) {
            return Err(setting(format!("hand {:?}: the URDF has no link {:?}", hand.name, hand.link)));
        }
    }
    Ok(())
}

impl Builder<'_> {
    fn new_body(&mut self, link: usize, pose: Isometry3<f64>, joint: Option<JointSpec>, parent: Option<usize>) -> usize {
        let index = self.tree.bodies.len();
        self.tree.bodies.push(BodySpec {
            name: self.graph.robot.links[link].name.clone(),
            pose,
            joint,
            inertial: None,
            mass: 0.0,
            geoms: Vec::new(),
            children: Vec::new(),
            links: Vec::new(),
        });
        self.inertias.push(Vec::new());
        if let Some(p) = parent {
            self.tree.bodies[p].children.push(index);
        }
        index
    }

    fn visit(&mut self, link: usize, body: usize, body_from_link: Isometry3<f64>, merged_by: Option<String>) -> Result<(), ImportError> {
        let robot = self.graph.robot;
        let l = &robot.links[link];
        if let Some(joint) = &merged_by {
            self.tree.merged.push((l.name.clone(), self.tree.bodies[body].name.clone(), joint.clone()));
        }
        self.tree.links.insert(l.name.clone(), LinkPlace { body, transform: body_from_link, merged_by });
        self.tree.bodies[body].links.push(l.name.clone());
        let balance = self.file.import.balance_inertia;
        match inertia::link_inertia(l, self.file.import.inertial.get(&l.name), balance, &mut self.tree.warnings) {
            Ok(Some(inertia)) => self.inertias[body].push((inertia, body_from_link)),
            Ok(None) => {}
            Err(message) => self.problems.push(InertiaProblem { link: l.name.clone(), message }),
        }
        let geoms = self.geometry.link_geoms(l, body_from_link)?;
        self.tree.bodies[body].geoms.extend(geoms);
        for j in self.graph.children[link].clone() {
            let joint = &robot.joints[j];
            let child = self.graph.link_index[joint.child.link.as_str()];
            let origin = body_from_link * pose(&joint.origin);
            let locked = self.locked.contains(joint.name.as_str());
            use urdf_rs::JointType as T;
            match joint.joint_type {
                T::Fixed => self.weld(child, body, origin, &joint.name)?,
                T::Revolute | T::Continuous | T::Prismatic if locked => {
                    let q = self.file.import.posture.get(&joint.name).copied().unwrap_or(0.0);
                    let axis = unit_axis(joint)?;
                    let motion = if joint.joint_type == T::Prismatic {
                        Isometry3::from_parts(Translation3::from(axis * q), UnitQuaternion::identity())
                    } else {
                        Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), q))
                    };
                    self.weld(child, body, origin * motion, &joint.name)?
                }
                T::Revolute | T::Continuous | T::Prismatic => {
                    let spec = self.joint_spec(joint)?;
                    let new = self.new_body(child, origin, Some(spec), Some(body));
                    self.visit(child, new, Isometry3::identity(), None)?;
                }
                ref other => {
                    return Err(ImportError::Joint {
                        joint: joint.name.clone(),
                        message: format!("type {other:?} is not supported (revolute, continuous, prismatic and fixed are)"),
                    })
                }
            }
        }
        Ok(())
    }

    /// A link attached by a fixed (or locked) joint: merged into the parent
    /// body, except a sole link, which stays a welded body of its own.
    fn weld(&mut self, child: usize, body: usize, body_from_child: Isometry3<f64>, joint: &str) -> Result<(), ImportError> {
        let name = self.graph.robot.links[child].name.as_str();
        if self.sole_links.contains(name) {
            let new = self.new_body(child, body_from_child, None, Some(body));
            self.visit(child, new, Isometry3::identity(), None)
        } else {
            self.visit(child, body, body_from_child, Some(joint.to_string()))
        }
    }

    fn joint_spec(&self, joint: &urdf_rs::Joint) -> Result<JointSpec, ImportError> {
        let import = &self.file.import;
        let error = |message: String| ImportError::Joint { joint: joint.name.clone(), message };
        let axis = unit_axis(joint)?;
        let limit = &joint.limit;
        let kind = if joint.joint_type == urdf_rs::JointType::Prismatic { JointKind::Slide } else { JointKind::Hinge };
        let range = match joint.joint_type {
            urdf_rs::JointType::Continuous => None,
            _ => {
                let (lo, hi) = (limit.lower, limit.upper);
                if lo.is_nan() || hi.is_nan() {
                    return Err(error("its <limit> lower/upper is not a number".into()));
                }
                if lo == f64::NEG_INFINITY && hi == f64::INFINITY {
                    None
                } else if lo >= hi || !lo.is_finite() || !hi.is_finite() {
                    return Err(error(format!(
                        "its <limit lower=\"{lo}\" upper=\"{hi}\"> is not a range (lower < upper); a joint without limits must be of type continuous"
                    )));
                } else {
                    Some((lo, hi))
                }
            }
        };
        let effort = import.effort.get(&joint.name).copied().unwrap_or(limit.effort);
        if !(effort.is_finite() && effort > 0.0) {
            return Err(error(format!(
                "it has no effort limit (<limit effort=\"{}\">): its motor needs a torque range; give one in [import.effort] of the robot file",
                limit.effort
            )));
        }
        let dynamics = joint.dynamics.clone().unwrap_or_default();
        let damping = import.damping.get(&joint.name).copied().unwrap_or(dynamics.damping);
        if !(damping.is_finite() && damping >= 0.0 && dynamics.friction.is_finite() && dynamics.friction >= 0.0) {
            return Err(error("its <dynamics> damping and friction must be >= 0".into()));
        }
        let posture = import.posture.get(&joint.name).copied().unwrap_or(0.0);
        if let Some((lo, hi)) = range {
            if posture < lo || posture > hi {
                return Err(ImportError::Setting {
                    path: self.file.path.clone(),
                    message: format!(
                        "the nominal posture puts joint {:?} at {posture}, outside its range [{lo}, {hi}]; set it in [import.posture]",
                        joint.name
                    ),
                });
            }
        }
        Ok(JointSpec {
            name: joint.name.clone(),
            kind,
            axis,
            range,
            damping,
            frictionloss: dynamics.friction,
            armature: import.armature.get(&joint.name).copied().unwrap_or(import.default_armature),
            effort,
            posture,
            velocity: (limit.velocity.is_finite() && limit.velocity > 0.0).then_some(limit.velocity),
        })
    }


    /// Combines the inertias of each body's links; every moving body needs
    /// a mass and three positive moments. Reports every bad link at once.
    fn finish_inertias(&mut self) -> Result<(), ImportError> {
        let mut problems = std::mem::take(&mut self.problems);
        for (b, parts) in self.inertias.iter().enumerate() {
            let body = &mut self.tree.bodies[b];
            let moving = b == 0 || body.joint.is_some();
            // A link already reported is not reported again through its body.
            let bad_link = problems.iter().any(|p| body.links.contains(&p.link));
            if moving && !bad_link {
                if let Err(message) = inertia::check_moving_body(parts, &body.links) {
                    problems.push(InertiaProblem { link: body.name.clone(), message });
                }
            }
            if let Some((mass, spec)) = inertia::combine(parts) {
                body.mass = mass;
                body.inertial = Some(spec);
            }
        }
        if problems.is_empty() { Ok(()) } else { Err(ImportError::Inertia { problems }) }
    }
}


/// A joint's axis, normalised.
fn unit_axis(joint: &urdf_rs::Joint) -> Result<Vector3<f64>, ImportError> {
    let a = Vector3::from(joint.axis.xyz.0);
    let n = a.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(ImportError::Joint { joint: joint.name.clone(), message: format!("its <axis xyz> {:?} is not a direction", joint.axis.xyz.0) });
    }
    Ok(if (n - 1.0).abs() < 1e-12 { a } else { a / n })
}

/// Joint names with their URDF speed limits (for the description's velocity_limits).
pub fn velocity_limits(tree: &Tree) -> BTreeMap<String, f64> {
    tree.joints().filter_map(|j| j.velocity.map(|v| (j.name.clone(), v))).collect()
}
