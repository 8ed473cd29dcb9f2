//! The two soles of an import: as the robot file gives them, or proposed
//! from the sole link's collision geometry where it leaves them out.
//!
//! A proposal takes the collision geometry of the sole link, in the link
//! frame (boxes by their corners, cylinders, capsules and spheres by their
//! bounding boxes, meshes by their vertices): the sole surface is at its
//! lowest point, and the rectangle is the x-y extent of the points within
//! [`CONTACT_BAND`] of it (for a box: its bottom face; for a mesh foot:
//! the part that touches a flat floor). The sole frame has the link's axes
//! and its origin at `origin_xy` (default: under the link origin). What was
//! proposed is returned as a note for the CLI to print.

use super::settings::{ImportSole, RobotFile};
use super::tree::Tree;
use super::ImportError;

/// Points this close above the lowest one count as the contact patch, m.
pub const CONTACT_BAND: f64 = 0.005;

/// A sole with all its geometry.
#[derive(Clone, Debug)]
pub struct Sole {
    pub name: String,
    pub link: String,
    /// Prefix of the generated site, geom and sensor names.
    pub prefix: String,
    pub origin_xy: [f64; 2],
    /// z of the sole surface in the link frame, m.
    pub height: f64,
    /// The rectangle in the sole frame, m.
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
    pub thickness: f64,
    pub friction: [f64; 3],
    pub solref: [f64; 2],
    pub solimp: [f64; 3],
}

/// The soles of the robot file, proposals filled in; with a note for each proposal.
pub fn resolve(tree: &Tree, file: &RobotFile) -> Result<(Vec<Sole>, Vec<String>), ImportError> {
    let mut soles = Vec::new();
    let mut notes = Vec::new();
    for spec in &file.import.soles {
        let (height, x_min, x_max, y_min, y_max) = if spec.needs_proposal() {
            let proposal = propose(tree, file, spec)?;
            let pick = |given: Option<f64>, proposed: f64| given.unwrap_or(proposed);
            let chosen = (
                pick(spec.height, proposal.height),
                pick(spec.x_min, proposal.x_min),
                pick(spec.x_max, proposal.x_max),
                pick(spec.y_min, proposal.y_min),
                pick(spec.y_max, proposal.y_max),
            );
            notes.push(format!(
                "sole {:?} proposed from the collision geometry of link {:?} ({}): surface at z = {:.4} m in the link frame, \
                 x in [{:.4}, {:.4}], y in [{:.4}, {:.4}] m about ({}, {}); write these in [[import.soles]] to keep them",
                spec.name,
                spec.link,
                proposal.sources.join(", "),
                chosen.0,
                chosen.1,
                chosen.2,
                chosen.3,
                chosen.4,
                spec.origin_xy[0],
                spec.origin_xy[1]
            ));
            chosen
        } else {
            (spec.height.unwrap_or(0.0), spec.x_min.unwrap_or(0.0), spec.x_max.unwrap_or(0.0), spec.y_min.unwrap_or(0.0), spec.y_max.unwrap_or(0.0))
        };
        if !(x_min < x_max && y_min < y_max) {
            return Err(setting(file, format!("sole {:?}: the rectangle x in [{x_min}, {x_max}], y in [{y_min}, {y_max}] is empty", spec.name)));
        }
        soles.push(Sole {
            name: spec.name.clone(),
            link: spec.link.clone(),
            prefix: spec.prefix(),
            origin_xy: spec.origin_xy,
            height,
            x_min,
            x_max,
            y_min,
            y_max,
            thickness: spec.thickness,
            friction: spec.friction,
            solref: spec.solref,
            solimp: spec.solimp,
        });
    }
    Ok((soles, notes))
}

fn setting(file: &RobotFile, message: String) -> ImportError {
    ImportError::Setting { path: file.path.clone(), message }
}

struct Proposal {
    height: f64,
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
    sources: Vec<String>,
}

fn propose(tree: &Tree, file: &RobotFile, spec: &ImportSole) -> Result<Proposal, ImportError> {
    let geometry = tree.sole_geometry.get(&spec.link).filter(|g| !g.points.is_empty()).ok_or_else(|| {
        setting(
            file,
            format!(
                "sole {:?}: link {:?} has no collision geometry to propose the sole from: give height, x_min, x_max, y_min and y_max in \
                 [[import.soles]], or name the foot link that carries the collision geometry",
                spec.name, spec.link
            ),
        )
    })?;
    let lowest = geometry.points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let patch: Vec<_> = geometry.points.iter().filter(|p| p.z <= lowest + CONTACT_BAND).collect();
    let [ox, oy] = spec.origin_xy;
    let extent = |f: &dyn Fn(&nalgebra::Vector3<f64>) -> f64| {
        patch.iter().map(|p| f(p)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let (x_min, x_max) = extent(&|p| p.x - ox);
    let (y_min, y_max) = extent(&|p| p.y - oy);
    Ok(Proposal { height: lowest, x_min, x_max, y_min, y_max, sources: geometry.sources.clone() })
}
