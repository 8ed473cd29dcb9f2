//! Every solution of the cascade, tick by tick in closed loop, satisfies the
//! dynamics (1) to 1e-8 N·m, the unilateral condition and the friction pyramid
//! to 1e-6 N, and the torque limits — including the far reach with a step,
//! where inequalities are active and the contact set changes.

use stepstack::constraints::{HardSettings, CORNERS};
use stepstack::TickOutcome;
use stepstack::app::scenario::{run_reach, Mode, ReachSettings};

mod common;

#[test]
fn solutions_meet_dynamics_contacts_friction_and_torque_limits() {
    let robot = common::hrp2();
    let settings = ReachSettings { mode: Mode::CpStep, ..Default::default() };
    let mu = HardSettings::default().friction_coefficient / std::f64::consts::SQRT_2;
    let mut checked = 0;
    let mut worst_dynamics: f64 = 0.0;
    let mut worst_friction: f64 = 0.0;
    let mut worst_clamp: f64 = 0.0;
    run_reach(&robot, &settings, |view| {
        let controller = view.controller;
        if !matches!(controller.outcome(), TickOutcome::Solved | TickOutcome::Inaccurate | TickOutcome::Degraded { .. }) {
            return;
        }
        checked += 1;
        // The solution's τ must already be inside the limits (clamping it would
        // break the dynamics); where nothing was clamped the dynamics hold exactly.
        worst_clamp = worst_clamp.max(controller.torque_clamp());
        if controller.torque_clamp() == 0.0 {
            worst_dynamics = worst_dynamics.max(controller.dynamics_residual());
        }
        let x = controller.solution();
        let contact = controller.balance().in_contact;
        for (s, &sole_in_contact) in contact.iter().enumerate() {
            for c in 0..CORNERS {
                let f = controller.hard().corner_force(x, s * CORNERS + c);
                if sole_in_contact {
                    // Unilateral: f_z ≥ 0; pyramid: |f_x|, |f_y| ≤ μ' f_z.
                    worst_friction = worst_friction.max(-f.z).max(f.x.abs() - mu * f.z).max(f.y.abs() - mu * f.z);
                } else {
                    worst_friction = worst_friction.max(f.norm());
                }
            }
        }
    })
    .unwrap();
    println!("{checked} ticks: worst dynamics residual {worst_dynamics:.2e} N·m, worst friction/unilateral violation {worst_friction:.2e} N, worst torque over its limit {worst_clamp:.2e} N·m");
    // The solver meets inequality rows to its feasibility tolerance, 1e-7
    // relative to the bound (limits are 10 to 280 N·m): 1e-4 N·m at most.
    assert!(worst_clamp < 1e-4, "a solution asked for {worst_clamp:e} N·m beyond a torque limit");
    assert!(checked > 3000, "most ticks must solve, {checked} did");
    assert!(worst_dynamics < 1e-8, "dynamics residual {worst_dynamics:e} N·m");
    assert!(worst_friction < 1e-6, "friction or unilateral violated by {worst_friction:e} N");
}
