//! Shared set-up for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::Arc;

use stepstack::plant::Simulation;
use stepstack::robot::{Robot, RobotData};
use stepstack::stacks::{self, default_ball, Mode, StackTuning};
use stepstack::{ControllerSettings, Measurement};

pub mod hqp;

/// The project's HRP-2-like robot description.
pub fn hrp2_description() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("mjcf").join("hrp2_like.toml")
}

pub fn hrp2() -> Arc<Robot> {
    Arc::new(Robot::from_description_file(hrp2_description()).expect("the shipped robot loads"))
}

/// The stack of the paper's reach in cp-step mode: the first hand toward
/// its default ball (ahead of where the hand starts, out of reach).
pub fn cp_step_reach_stack(robot: &Arc<Robot>) -> ControllerSettings {
    let probe = Simulation::new(robot).expect("the shipped robot loads");
    let ball = default_ball(nalgebra::Vector3::from(probe.data().site_position(robot.hands[0].site)));
    stacks::reach(robot, Mode::CpStep, &robot.hands[0].name, ball, &StackTuning::default(), None)
}

/// A small deterministic generator, so tests need no extra crate.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    /// Uniform in [−1, 1).
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }
}

/// A rigid joint-space PD hold at the nominal posture: a test helper, not a
/// controller. Each joint's damping is capped at half of what the 1 ms
/// explicit step can take for its inertia (M_jj / dt), since the light wrist
/// and gripper joints would otherwise oscillate.
pub struct PdHold {
    robot: Arc<Robot>,
    model_data: RobotData,
    kp: f64,
}

impl PdHold {
    pub fn new(robot: &Arc<Robot>, kp: f64) -> PdHold {
        PdHold { robot: Arc::clone(robot), model_data: RobotData::new(robot).expect("buffers"), kp }
    }

    pub fn control(&mut self, m: &Measurement, tau: &mut [f64]) -> Result<(), stepstack::SimError> {
        self.model_data.update(m.qpos, m.qvel)?;
        let dt = self.robot.model.timestep();
        for (k, joint) in self.robot.joints.iter().enumerate() {
            let inertia = self.model_data.mass_matrix[(joint.dof_index, joint.dof_index)];
            let kd = (2.0 * self.kp.sqrt()).min(0.5 * inertia / dt);
            let error = self.robot.nominal_qpos[joint.qpos_index] - m.qpos[joint.qpos_index];
            let t = self.kp * error - kd * m.qvel[joint.dof_index];
            tau[k] = t.clamp(-joint.torque_limit, joint.torque_limit);
        }
        Ok(())
    }
}
