//! The swing foot: the sole that left the ground driven to the stepping
//! target, kept flat at the step's heading.

use nalgebra::{Rotation3, Vector3};

use super::{FramePart, FrameTask, Gains, Reference3, Task, TaskContext, TaskRows};
use crate::robot::RobotData;

/// Drives the swinging sole to the stepping target ([`TaskContext::swing`]),
/// flat at the step's heading: 6 rows per sole (position, orientation), only
/// the swinging sole's rows active.
pub struct SwingFootTask {
    soles: [FrameTask; 2],
}

impl SwingFootTask {
    /// Position errors longer than `max_error` (m) are shortened to it.
    pub fn new(model: &RobotData, gains: Gains, max_error: f64) -> SwingFootTask {
        // Target and heading come with each tick's swing target; a disabled
        // sole's rows are cleared, so its references are never read.
        let make = |s: usize| {
            let frame = &model.frames[model.sole_frame(s)];
            let mut task = FrameTask::new("swing-foot", model.sole_frame(s), FramePart::Pose, gains, Box::new(Reference3::fixed(frame.position)))
                .with_position_error_limit(max_error);
            task.set_enabled(false);
            task
        };
        SwingFootTask { soles: [make(0), make(1)] }
    }
}

impl Task for SwingFootTask {
    fn name(&self) -> &str {
        "swing-foot"
    }
    fn equality_rows(&self) -> usize {
        12
    }
    fn inequality_rows(&self) -> usize {
        0
    }
    fn compute(&mut self, context: &TaskContext, rows: &mut TaskRows) {
        for (s, task) in self.soles.iter_mut().enumerate() {
            match context.swing {
                Some(target) if target.sole == s => {
                    task.set_enabled(true);
                    task.set_target(target.position);
                    task.set_orientation_reference(*Rotation3::from_axis_angle(&Vector3::z_axis(), target.yaw).matrix());
                }
                _ => task.set_enabled(false),
            }
            let mut sub = rows.sub_rows(6 * s, 0);
            task.compute(context, &mut sub);
        }
    }
    fn error_norm(&self) -> f64 {
        self.soles.iter().map(|t| t.error_norm()).fold(0.0, f64::max)
    }
}
