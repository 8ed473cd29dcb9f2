//! Position, orientation and pose tasks on a tracked frame (sole, hand, trunk).

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::{matrix_row, AxisMask, Gains, Task, TaskContext, TaskRows, Trajectory3};

/// Which part of a frame's motion a task controls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FramePart {
    /// The origin's position (3 rows).
    Position,
    /// The orientation (3 rows).
    Orientation,
    /// Both (6 rows: position, then orientation).
    Pose,
}

/// Drives a frame toward a reference with a PD law in the world frame:
/// J v̇ = ë* − J̇ v, with ë* = a_ref − k_p e − k_v ė.
///
/// The position error is p − p_ref (m); the orientation error is the
/// rotation vector of R R_refᵀ (rad, world axes), with a zero reference
/// angular velocity. [`Task::error_norm`] is the norm over the controlled
/// axes of the active rows: m for a position task, rad for an orientation
/// task, √(‖e_p‖² + ‖e_R‖²) with 1 m counted as 1 rad for a pose task.
pub struct FrameTask {
    name: String,
    /// Index into `RobotData::frames`.
    frame: usize,
    part: FramePart,
    position_mask: AxisMask,
    orientation_mask: AxisMask,
    gains: Gains,
    orientation_gains: Gains,
    reference: Box<dyn Trajectory3>,
    orientation_reference: Matrix3<f64>,
    /// A fixed target that overrides `reference` (set each tick, no allocation).
    target_override: Option<Vector3<f64>>,
    /// Position errors longer than this are shortened to it, m: far targets
    /// then ask for a bounded acceleration instead of an impossible one.
    max_position_error: f64,
    /// Rows are active only while enabled (e.g. a swing foot).
    enabled: bool,
    error: f64,
}

impl FrameTask {
    /// A task on frame `frame` of [`crate::robot::RobotData::frames`].
    pub fn new(name: impl Into<String>, frame: usize, part: FramePart, gains: Gains, reference: Box<dyn Trajectory3>) -> FrameTask {
        FrameTask {
            name: name.into(),
            frame,
            part,
            position_mask: [true; 3],
            orientation_mask: [true; 3],
            gains,
            orientation_gains: gains,
            reference,
            orientation_reference: Matrix3::identity(),
            target_override: None,
            max_position_error: f64::INFINITY,
            enabled: true,
            error: 0.0,
        }
    }

    /// Selects the world axes of the position rows.
    pub fn with_position_mask(mut self, mask: AxisMask) -> Self {
        self.position_mask = mask;
        self
    }

    /// Selects the world axes of the orientation rows.
    pub fn with_orientation_mask(mut self, mask: AxisMask) -> Self {
        self.orientation_mask = mask;
        self
    }

    /// Saturates the position error at `limit` m.
    pub fn with_position_error_limit(mut self, limit: f64) -> Self {
        self.max_position_error = limit;
        self
    }

    /// Separate gains for the orientation rows.
    pub fn with_orientation_gains(mut self, gains: Gains) -> Self {
        self.orientation_gains = gains;
        self
    }

    /// The reference orientation, world_from_frame.
    pub fn with_orientation_reference(mut self, rotation: Matrix3<f64>) -> Self {
        self.orientation_reference = rotation;
        self
    }

    /// Replaces the position reference.
    pub fn set_reference(&mut self, reference: Box<dyn Trajectory3>) {
        self.reference = reference;
    }

    /// Follows a fixed point from now on, overriding the trajectory; cheap
    /// enough to call every tick.
    pub fn set_target(&mut self, target: Vector3<f64>) {
        self.target_override = Some(target);
    }

    /// Sets the reference orientation, world_from_frame.
    pub fn set_orientation_reference(&mut self, rotation: Matrix3<f64>) {
        self.orientation_reference = rotation;
    }

    /// Turns the rows on or off (off: all rows inactive).
    pub fn set_enabled(&mut self, enabled: bool) {
        self.enabled = enabled;
    }

    /// Changes which frame the task acts on.
    pub fn set_frame(&mut self, frame: usize) {
        self.frame = frame;
    }

    /// The frame index the task acts on.
    pub fn frame(&self) -> usize {
        self.frame
    }
}

/// Rotation vector (axis × angle, rad) of a rotation matrix.
pub(crate) fn rotation_vector(rotation: &Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(*rotation).scaled_axis()
}

impl Task for FrameTask {
    fn name(&self) -> &str {
        &self.name
    }

    fn equality_rows(&self) -> usize {
        match self.part {
            FramePart::Position | FramePart::Orientation => 3,
            FramePart::Pose => 6,
        }
    }

    fn inequality_rows(&self) -> usize {
        0
    }

    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows) {
        let frame = &context.model.frames[self.frame];
        let mut row = 0;
        self.error = 0.0;
        if matches!(self.part, FramePart::Position | FramePart::Pose) {
            let reference = match self.target_override {
                Some(target) => super::Reference3::fixed(target),
                None => self.reference.sample(context.time),
            };
            let full_error = frame.position - reference.position;
            let norm = full_error.norm();
            let error = if norm > self.max_position_error { full_error * (self.max_position_error / norm) } else { full_error };
            let error_rate = frame.velocity.fixed_rows::<3>(0) - reference.velocity;
            let desired = reference.acceleration - self.gains.kp * error - self.gains.kv * error_rate;
            for axis in 0..3 {
                if self.enabled && self.position_mask[axis] {
                    let target = desired[axis] - frame.jdot_v[axis];
                    rows.set_equality(row, matrix_row(&frame.jacobian, axis), target);
                    self.error += full_error[axis] * full_error[axis];
                } else {
                    rows.clear_equality(row);
                }
                row += 1;
            }
        }
        if matches!(self.part, FramePart::Orientation | FramePart::Pose) {
            let error = rotation_vector(&(frame.rotation * self.orientation_reference.transpose()));
            let angular = frame.velocity.fixed_rows::<3>(3);
            let desired = -self.orientation_gains.kp * error - self.orientation_gains.kv * angular;
            for axis in 0..3 {
                if self.enabled && self.orientation_mask[axis] {
                    let target = desired[axis] - frame.jdot_v[3 + axis];
                    rows.set_equality(row, matrix_row(&frame.jacobian, 3 + axis), target);
                    self.error += error[axis] * error[axis];
                } else {
                    rows.clear_equality(row);
                }
                row += 1;
            }
        }
        self.error = self.error.sqrt();
    }

    fn error_norm(&self) -> f64 {
        self.error
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use nalgebra::UnitQuaternion;

    use super::*;
    use crate::balance::ConvexPolygon;
    use crate::hqp::Level;
    use crate::robot::{Robot, RobotData};
    use crate::tasks::Reference3;

    /// Model quantities of the shipped robot in its nominal posture, with
    /// the free flyer's orientation replaced by `root`.
    fn robot_data(root: UnitQuaternion<f64>) -> RobotData {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mjcf/hrp2_like.toml");
        let robot = Arc::new(Robot::from_description_file(path).expect("the shipped robot loads"));
        let mut data = RobotData::new(&robot).expect("its data");
        let mut qpos = robot.nominal_qpos.clone();
        let q = root.quaternion();
        qpos.as_mut_slice()[3..7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        let qvel = vec![0.0; robot.model.nv()];
        data.update(qpos.as_slice(), &qvel).expect("the state is finite");
        data
    }

    fn error_after_compute(task: &mut FrameTask, data: &RobotData) -> f64 {
        let square = ConvexPolygon::from_box(-0.1, 0.1, -0.1, 0.1).unwrap();
        // A frame task reads the model quantities only, not the positions.
        let context = TaskContext {
            time: 0.0,
            period: 0.001,
            model: data,
            qpos: data.robot().nominal_qpos.as_slice(),
            omega: 3.5,
            support_polygon: &square,
            extended_polygon: &square,
            swing: None,
        };
        let nv = data.robot().model.nv();
        let mut level = Level::new("test", nv, task.equality_rows(), 0);
        task.compute(&context, &mut TaskRows::new(&mut level, 0, 0, nv));
        task.error_norm()
    }

    /// An orientation task reports the angle it is off by: the trunk tilted
    /// 0.2 rad about world x (roll, a controlled axis) from its upright
    /// reference reports 0.2 rad; a yaw about the uncontrolled z axis
    /// reports nothing.
    #[test]
    fn an_orientation_task_reports_its_angle_on_the_controlled_axes() {
        let upright = robot_data(UnitQuaternion::identity());
        let trunk = upright.trunk_frame();
        let reference = upright.frames[trunk].rotation;
        let task = |data: &RobotData| {
            FrameTask::new("trunk", trunk, FramePart::Orientation, Gains { kp: 100.0, kv: 20.0 }, Box::new(Reference3::fixed(data.frames[trunk].position)))
                .with_orientation_reference(reference)
                .with_orientation_mask([true, true, false])
        };
        let rolled = robot_data(UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2));
        assert!((error_after_compute(&mut task(&rolled), &rolled) - 0.2).abs() < 1e-12);
        let yawed = robot_data(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2));
        assert!(error_after_compute(&mut task(&yawed), &yawed) < 1e-12);
    }
}
