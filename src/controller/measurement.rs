//! What the controller reads each tick: what a real robot measures.

use crate::sim::Data;

/// The measured state of one tick, in MuJoCo's conventions. The controller
/// reads nothing else: not the simulator's contacts, nor its constraint
/// forces.
#[derive(Clone, Copy, Debug)]
pub struct Measurement<'a> {
    /// Time, s.
    pub time: f64,
    /// Base and joint positions (nq): base position (m), base quaternion
    /// (w, x, y, z), then the joints (rad or m).
    pub qpos: &'a [f64],
    /// Base and joint velocities (nv): base linear (world, m/s), base angular
    /// (local, rad/s), then the joints.
    pub qvel: &'a [f64],
    /// Sensor outputs (nsensordata): the soles' force, torque and touch sensors.
    pub sensordata: &'a [f64],
}

impl<'a> Measurement<'a> {
    /// The state held in a MuJoCo data (after `mj_step1` or `mj_forward`).
    pub fn of(data: &'a Data) -> Measurement<'a> {
        Measurement { time: data.time(), qpos: data.qpos(), qvel: data.qvel(), sensordata: data.sensordata() }
    }
}
