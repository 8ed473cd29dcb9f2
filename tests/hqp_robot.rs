//! The cascade on the robot's own problems: the first ticks of the cp-step
//! reach are each solved by the active-set path, and the answer meets the
//! hard level. (The comparison with Clarabel, level by level, is on random
//! problems in hqp_active_set.rs: here the vertices are so ill-conditioned
//! that the two paths, each holding a level to its own round-off, trade
//! 1e-6 on one level for 1e-3 on the next.)
//!
//! The run uses joint speed bounds over 50 ms (`hard.joint_speed_horizon`).
//! On tick 1 that makes the final min-norm QP an ill-conditioned vertex
//! (as many active rows as free columns, multipliers near 1e7) where the
//! dual active-set method calls the QP infeasible from round-off; the
//! primal method must answer instead, from the feasible start x₀ (without
//! it, Clarabel answers that tick and this test fails).

use stepstack::hqp::QpSolver;
use stepstack::plant::Simulation;
use stepstack::{Controller, Measurement};

mod common;

#[test]
fn the_first_ticks_of_the_reach_are_solved_on_the_active_set_path_and_meet_the_hard_level() {
    let robot = common::hrp2();
    let mut settings = common::cp_step_reach_stack(&robot);
    settings.hard.joint_speed_horizon = 0.05;
    let mut simulation = Simulation::new(&robot).unwrap();
    let mut controller = Controller::new(&robot, settings, &simulation.measurement()).unwrap();
    let mut tau = vec![0.0; robot.model.nu()];
    for tick in 0..20 {
        simulation.data_mut().step1().unwrap();
        let d = simulation.data();
        let (qpos, qvel, sensordata) = (d.qpos().to_vec(), d.qvel().to_vec(), d.sensordata().to_vec());
        let measurement = Measurement { time: d.time(), qpos: &qpos, qvel: &qvel, sensordata: &sensordata };
        controller.tick(&measurement, &mut tau).unwrap();
        let hqp = controller.hqp();
        for (index, report) in hqp.reports().iter().enumerate().chain(std::iter::once((hqp.level_count(), hqp.regularization_report()))) {
            assert_ne!(report.solver, QpSolver::ClarabelFallback, "tick {tick}, level {index}: {report:?}");
        }
        // The answer meets the hard level: its equalities (dynamics,
        // contacts) to 1e-6 (N·m, N, m/s²) and its inequalities (friction,
        // torque and joint limits) within 1e-6 relative to their bounds.
        let hard = hqp.level(0);
        let x = hqp.solution();
        let residual = (&hard.equality_matrix * x - &hard.equality_target).amax();
        assert!(residual < 1e-6, "tick {tick}: hard equality residual {residual:e}");
        let values = &hard.inequality_matrix * x;
        for row in 0..values.len() {
            let (lower, upper) = (hard.inequality_lower[row], hard.inequality_upper[row]);
            let allowance = 1e-6 * lower.abs().max(upper.abs()).max(1.0);
            let value = values[row];
            assert!(value >= lower - allowance && value <= upper + allowance, "tick {tick}: hard row {row} = {value} outside [{lower}, {upper}]");
        }
        simulation.data_mut().ctrl_mut().copy_from_slice(&tau);
        simulation.data_mut().step2().unwrap();
    }
}
