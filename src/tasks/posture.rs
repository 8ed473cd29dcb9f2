//! Joint posture task.

use nalgebra::DVector;

use super::{Gains, Task, TaskContext, TaskRows};
use crate::robot::Robot;

/// Drives chosen joints toward reference angles: v̇_j = −k_p (q_j − q_j*) − k_v q̇_j.
pub struct PostureTask {
    /// (qpos index, dof index) of each controlled joint.
    joints: Vec<(usize, usize)>,
    /// Reference angle per controlled joint, rad.
    reference: DVector<f64>,
    gains: Gains,
    error: f64,
}

impl PostureTask {
    /// All actuated joints, toward the robot's nominal posture.
    pub fn nominal(robot: &Robot, gains: Gains) -> PostureTask {
        let joints: Vec<(usize, usize)> = robot.joints.iter().map(|j| (j.qpos_index, j.dof_index)).collect();
        let reference = DVector::from_iterator(joints.len(), joints.iter().map(|(q, _)| robot.nominal_qpos[*q]));
        PostureTask { joints, reference, gains, error: 0.0 }
    }

    /// Only the named subset of actuated joints (indices into `robot.joints`).
    pub fn subset(robot: &Robot, joint_indices: &[usize], gains: Gains) -> PostureTask {
        let joints: Vec<(usize, usize)> =
            joint_indices.iter().map(|&k| (robot.joints[k].qpos_index, robot.joints[k].dof_index)).collect();
        let reference = DVector::from_iterator(joints.len(), joints.iter().map(|(q, _)| robot.nominal_qpos[*q]));
        PostureTask { joints, reference, gains, error: 0.0 }
    }
}

impl Task for PostureTask {
    fn name(&self) -> &str {
        "posture"
    }
    fn equality_rows(&self) -> usize {
        self.joints.len()
    }
    fn inequality_rows(&self) -> usize {
        0
    }
    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows) {
        self.error = 0.0;
        for (i, &(q_index, dof)) in self.joints.iter().enumerate() {
            let error = context.qpos[q_index] - self.reference[i];
            let target = -self.gains.kp * error - self.gains.kv * context.model.velocity[dof];
            rows.set_unit_equality(i, dof, target);
            self.error += error * error;
        }
        self.error = self.error.sqrt();
    }
    fn error_norm(&self) -> f64 {
        self.error
    }
}
