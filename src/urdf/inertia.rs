//! Link inertias: each link's `<inertial>` read and checked, the links of a
//! body (fixed joints merged) combined, and what a body needs.
//!
//! The rules:
//! - every link: finite numbers, mass ≥ 0, a tensor that a rigid body can
//!   have, i.e. principal moments ≥ 0 (a point mass, all moments 0, or a
//!   rod is valid) satisfying A + B ≥ C. A tensor that breaks A + B ≥ C is
//!   refused unless `balance_inertia = true` in `[import]`: its three
//!   principal moments then become their mean, as MuJoCo's
//!   `<compiler balanceinertia="true">` does, with a warning;
//! - a body on a joint (or the free-floating root) needs the combination of
//!   its links to have a positive mass and three positive principal
//!   moments; a welded link kept as a body of its own (a sole) may be
//!   massless or a point mass.
//!
//! Every bad link is reported in one error, each with the robot-file
//! setting that fixes it.

use nalgebra::{Isometry3, Matrix3, Point3, SymmetricEigen, UnitQuaternion, Vector3};

use super::settings::InertialOverride;

/// A link's inertial in its own frame.
#[derive(Clone, Debug)]
pub struct LinkInertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    /// Rotation from the inertia's frame (origin rpy) to the link.
    pub rotation: UnitQuaternion<f64>,
    /// Tensor about the CoM in the inertia's frame, kg m².
    pub tensor: Matrix3<f64>,
}

/// The `<inertial>` of an MJCF body.
#[derive(Clone, Debug)]
pub enum InertialSpec {
    /// Principal moments in a frame rotated by `quat` (None: body axes).
    Diagonal { pos: Vector3<f64>, quat: Option<UnitQuaternion<f64>>, mass: f64, diagonal: [f64; 3] },
    /// The full tensor in the body axes: ixx iyy izz ixy ixz iyz.
    Full { pos: Vector3<f64>, mass: f64, full: [f64; 6] },
}

/// One link whose inertia the import cannot use.
#[derive(Clone, Debug)]
pub struct InertiaProblem {
    pub link: String,
    pub message: String,
}

/// The error text for a list of problems.
pub fn describe(problems: &[InertiaProblem]) -> String {
    match problems {
        [one] => format!("URDF: link {:?}: {}", one.link, one.message),
        many => {
            let mut text = format!("URDF: {} links have no usable inertia:", many.len());
            for p in many {
                text.push_str(&format!("\n  link {:?}: {}", p.link, p.message));
            }
            text
        }
    }
}

fn tensor(ixx: f64, iyy: f64, izz: f64, ixy: f64, ixz: f64, iyz: f64) -> Matrix3<f64> {
    Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz)
}

/// Principal moments, ascending.
fn principal_moments(t: &Matrix3<f64>) -> [f64; 3] {
    let eigen = SymmetricEigen::new(*t);
    let mut m = [eigen.eigenvalues[0], eigen.eigenvalues[1], eigen.eigenvalues[2]];
    m.sort_by(f64::total_cmp);
    m
}

fn show(t: &Matrix3<f64>) -> String {
    format!("ixx {} iyy {} izz {} ixy {} ixz {} iyz {}", t[(0, 0)], t[(1, 1)], t[(2, 2)], t[(0, 1)], t[(0, 2)], t[(1, 2)])
}

/// Reads and checks one link's inertia; None for a massless link. With
/// `balance`, a tensor that breaks A + B ≥ C is balanced and a warning
/// pushed. Err holds the message (the caller names the link).
pub fn link_inertia(
    link: &urdf_rs::Link,
    replacement: Option<&InertialOverride>,
    balance: bool,
    warnings: &mut Vec<String>,
) -> Result<Option<LinkInertia>, String> {
    let fix = format!("replace it in [import.inertial.{}] of the robot file", link.name);
    let (mass, com, rotation, mut t) = match replacement {
        Some(r) => {
            let [ixx, iyy, izz, ixy, ixz, iyz] = r.inertia;
            (r.mass, Vector3::from(r.com), UnitQuaternion::identity(), tensor(ixx, iyy, izz, ixy, ixz, iyz))
        }
        None => {
            let i = &link.inertial;
            let p = super::tree::pose(&i.origin);
            let t = &i.inertia;
            (i.mass.value, p.translation.vector, p.rotation, tensor(t.ixx, t.iyy, t.izz, t.ixy, t.ixz, t.iyz))
        }
    };
    if !mass.is_finite() || t.iter().any(|x| !x.is_finite()) || com.iter().any(|x| !x.is_finite()) {
        return Err(format!("its <inertial> holds a non-finite number: {fix}"));
    }
    if mass < 0.0 {
        return Err(format!("its mass {mass} kg is not positive: {fix}"));
    }
    if mass == 0.0 {
        if t.iter().any(|&x| x != 0.0) {
            return Err(format!("its mass is 0 but its inertia is not ({}): a link needs a positive mass with its inertia; {fix}", show(&t)));
        }
        return Ok(None);
    }
    let m = principal_moments(&t);
    let scale = m[2].abs().max(f64::MIN_POSITIVE);
    if m[0] < -1e-9 * scale {
        return Err(format!(
            "its inertia ({}) has a negative principal moment ({:.6e}, {:.6e}, {:.6e} kg m^2): no body has that inertia; {fix}",
            show(&t),
            m[0],
            m[1],
            m[2]
        ));
    }
    if m[0] + m[1] < m[2] * (1.0 - 1e-9) {
        if !balance {
            return Err(format!(
                "its principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 break the triangle inequality (A + B >= C): no rigid body has that inertia; \
                 set balance_inertia = true in [import] (each moment becomes their mean, as MuJoCo's balanceinertia does) or {fix}",
                m[0], m[1], m[2]
            ));
        }
        let mean = (m[0] + m[1] + m[2]) / 3.0;
        warnings.push(format!(
            "link {:?}: its principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 break A + B >= C; balanced to {mean:.6e} each (balance_inertia)",
            link.name, m[0], m[1], m[2]
        ));
        t = Matrix3::identity() * mean;
    }
    Ok(Some(LinkInertia { mass, com, rotation, tensor: t }))
}

/// Mass and MJCF inertial of a body made of `parts` (each link's inertia
/// and body_from_link): mass sum, mass-weighted CoM, tensors rotated into
/// the body axes and moved to the CoM (parallel axes). A single part with
/// a diagonal tensor keeps its own frame (`diaginertia` + `quat`).
pub fn combine(parts: &[(LinkInertia, Isometry3<f64>)]) -> Option<(f64, InertialSpec)> {
    let mass: f64 = parts.iter().map(|(p, _)| p.mass).sum();
    if parts.is_empty() {
        return None;
    }
    if let [(p, body_from_link)] = parts {
        let pos = body_from_link * Point3::from(p.com);
        let rotation = body_from_link.rotation * p.rotation;
        let t = p.tensor;
        if t[(0, 1)] == 0.0 && t[(0, 2)] == 0.0 && t[(1, 2)] == 0.0 {
            let quat = (rotation.i != 0.0 || rotation.j != 0.0 || rotation.k != 0.0).then_some(rotation);
            return Some((mass, InertialSpec::Diagonal { pos: pos.coords, quat, mass, diagonal: [t[(0, 0)], t[(1, 1)], t[(2, 2)]] }));
        }
    }
    let (com, t) = body_tensor(parts, mass);
    Some((
        mass,
        if t[(0, 1)] == 0.0 && t[(0, 2)] == 0.0 && t[(1, 2)] == 0.0 {
            InertialSpec::Diagonal { pos: com, quat: None, mass, diagonal: [t[(0, 0)], t[(1, 1)], t[(2, 2)]] }
        } else {
            InertialSpec::Full { pos: com, mass, full: [t[(0, 0)], t[(1, 1)], t[(2, 2)], t[(0, 1)], t[(0, 2)], t[(1, 2)]] }
        },
    ))
}

/// CoM and tensor about it in the body axes of a body of mass `mass`.
fn body_tensor(parts: &[(LinkInertia, Isometry3<f64>)], mass: f64) -> (Vector3<f64>, Matrix3<f64>) {
    let place = |(p, body_from_link): &(LinkInertia, Isometry3<f64>)| (body_from_link * Point3::from(p.com)).coords;
    let com = if parts.len() == 1 {
        place(&parts[0])
    } else {
        parts.iter().map(|part| place(part) * part.0.mass).fold(Vector3::zeros(), |a, b| a + b) / mass
    };
    let mut total = Matrix3::zeros();
    for part in parts {
        let (p, body_from_link) = part;
        let r = (body_from_link.rotation * p.rotation).to_rotation_matrix();
        let d = place(part) - com;
        total += r.matrix() * p.tensor * r.matrix().transpose() + p.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
    }
    (com, total)
}

/// Why a body on a joint cannot move with the inertia of its links, if it
/// cannot. `links` are the body's links (first: the one it is named after).
pub fn check_moving_body(parts: &[(LinkInertia, Isometry3<f64>)], links: &[String]) -> Result<(), String> {
    let fix = format!("give link {:?} an inertia in [import.inertial.{}] of the robot file", links[0], links[0]);
    let welded = if links.len() > 1 { format!(" (with the links welded to it: {})", links[1..].join(", ")) } else { String::new() };
    let mass: f64 = parts.iter().map(|(p, _)| p.mass).sum();
    if parts.is_empty() || mass <= 0.0 {
        return Err(format!(
            "it has no <inertial> (or a zero mass){welded}: a link on a joint needs a positive mass and inertia (only links welded by a fixed joint may be massless); {fix}"
        ));
    }
    let (_, t) = body_tensor(parts, mass);
    let m = principal_moments(&t);
    if m[0] <= 1e-12 * m[2].abs() || m[0] <= 1e-15 {
        return Err(format!(
            "its body{welded} has principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 (a point mass or a rod): a body on a joint needs three positive moments; {fix}",
            m[0], m[1], m[2]
        ));
    }
    Ok(())
}
