//! The control tick allocates nothing after the first: a counting global
//! allocator watches every tick of closed-loop runs (standing, the in-range
//! reach, and the far reach with a step). This file holds a single test so that no other test
//! thread allocates while it counts. The same runs check that every QP was
//! solved on the active-set path: a Clarabel fallback would allocate, and
//! would mean the dense solvers gave up on a problem of the real robot.

use std::path::Path;
use std::sync::atomic::Ordering;

use stepstack::hqp::QpSolver;
use stepstack::plant::Simulation;
use stepstack::{Controller, ControllerSettings, Measurement};

mod common;
#[path = "common/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::{Counting, ALLOCATIONS, COUNTING};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// (worst tick's allocations, total allocations, Clarabel fallbacks), all
/// after the first tick.
fn count_allocations_per_tick(stack: &str, ticks: usize) -> (usize, usize, usize) {
    let robot = common::hrp2();
    let settings = if stack == "cp-step" {
        common::cp_step_reach_stack(&robot)
    } else {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/stacks").join(stack);
        ControllerSettings::from_file(path).unwrap()
    };
    let mut simulation = Simulation::new(&robot).unwrap();
    let mut controller = Controller::new(&robot, settings, &simulation.measurement()).unwrap();
    let nu = robot.model.nu();
    let mut tau = vec![0.0; nu];
    let mut worst = 0;
    let mut total = 0;
    let mut fallbacks = 0;
    for tick in 0..ticks {
        simulation.data_mut().step1().unwrap();
        let d = simulation.data();
        let qpos = d.qpos().to_vec();
        let qvel = d.qvel().to_vec();
        let sensordata = d.sensordata().to_vec();
        let measurement = Measurement { time: d.time(), qpos: &qpos, qvel: &qvel, sensordata: &sensordata };
        ALLOCATIONS.store(0, Ordering::SeqCst);
        COUNTING.with(|c| c.set(true));
        let outcome = controller.tick(&measurement, &mut tau);
        COUNTING.with(|c| c.set(false));
        let count = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(outcome.is_ok());
        if tick > 0 {
            worst = worst.max(count);
            total += count;
            let hqp = controller.hqp();
            fallbacks += hqp
                .reports()
                .iter()
                .chain(std::iter::once(hqp.regularization_report()))
                .filter(|report| report.solver == QpSolver::ClarabelFallback)
                .count();
        }
        simulation.data_mut().ctrl_mut().copy_from_slice(&tau);
        simulation.data_mut().step2().unwrap();
    }
    (worst, total, fallbacks)
}

#[test]
fn the_tick_allocates_nothing_after_the_first() {
    // cp-step: the paper's reach with a step, where inequalities are active
    // for hundreds of ticks and the contact set changes.
    for (stack, ticks) in [("standing.toml", 1000), ("reaching.toml", 1500), ("cp-step", 3000)] {
        let (worst, total, fallbacks) = count_allocations_per_tick(stack, ticks);
        println!("{stack}: {total} allocations in {} ticks after the first (worst tick {worst})", ticks - 1);
        assert_eq!(fallbacks, 0, "{stack}: {fallbacks} QPs fell back to Clarabel");
        assert_eq!(total, 0, "{stack}: the tick allocated {total} times after the first (worst tick: {worst})");
    }
}
