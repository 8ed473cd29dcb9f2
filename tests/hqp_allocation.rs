//! The active-set path of the cascade allocates nothing per solve: every
//! buffer is sized at construction. A counting global allocator (this test
//! binary only) checks it on problems whose levels need every kind of QP
//! (dual feasibility QP, primal least-squares QP, elastic QP, minimum-norm
//! QP) and freeze binding rows into the basis.

use std::sync::atomic::Ordering;

use nalgebra::{DMatrix, DVector};
use stepstack::hqp::{HierarchicalQp, HqpSettings, Level, LevelMethod, QpSolver};

mod common;
#[path = "common/counting_allocator.rs"]
mod counting_allocator;

use common::Lcg;
use counting_allocator::{Counting, ALLOCATIONS, COUNTING};

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Hard level: 10 equalities, a box |x| ≤ 0.3 and 20 random rows cut
/// through the least-squares point; a task with inequalities that cannot
/// all hold (elastic); an equality task against the box; rows left free
/// for the minimum-norm QP.
fn problem(n: usize, seed: u64) -> Vec<Level> {
    let mut random = Lcg(seed);
    let mut hard = Level::new("hard", n, 10, 20 + n);
    hard.equality_matrix = DMatrix::from_fn(10, n, |_, _| random.symmetric());
    hard.equality_target = DVector::from_fn(10, |_, _| 0.2 * random.symmetric());
    for row in 0..20 {
        for column in 0..n {
            hard.inequality_matrix[(row, column)] = random.symmetric();
        }
        hard.inequality_upper[row] = 0.1 * random.symmetric();
    }
    for column in 0..n {
        hard.inequality_matrix[(20 + column, column)] = 1.0;
        hard.inequality_lower[20 + column] = -0.3;
        hard.inequality_upper[20 + column] = 0.3;
    }
    let mut conflict = Level::new("conflict", n, 0, 6);
    for row in 0..6 {
        for column in 0..n {
            conflict.inequality_matrix[(row, column)] = random.symmetric();
        }
        conflict.inequality_lower[row] = 5.0;
    }
    let mut task = Level::new("task", n, 3, 0);
    task.equality_matrix = DMatrix::from_fn(3, n, |_, _| random.symmetric());
    task.equality_target = DVector::from_fn(3, |_, _| 10.0 * random.symmetric());
    vec![hard, conflict, task]
}

/// One solve with the allocation counter on; returns the allocations.
fn counted_solve(hqp: &mut HierarchicalQp) -> usize {
    ALLOCATIONS.store(0, Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    hqp.solve();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::Relaxed)
}

#[test]
fn active_set_solves_do_not_allocate() {
    let n = 20;
    let mut hqp = HierarchicalQp::new(n, problem(n, 3), HqpSettings::default()).expect("valid");
    // The hard level alone: its feasibility QP's answer is the closest
    // feasible point to the minimum-norm one, which the final level starts
    // from, so the final level needs its own (minimum-norm) QP.
    let mut hard_only =
        HierarchicalQp::new(n, vec![problem(n, 3).swap_remove(0)], HqpSettings::default()).expect("valid");
    let mut minimum_norm_qps = 0;
    let mut level_qps = [0; 3];
    for seed in 3..13 {
        let levels = problem(n, seed);
        for (index, level) in levels.iter().enumerate() {
            hqp.level_mut(index).clone_from(level);
        }
        let allocations = counted_solve(&mut hqp);
        // The hard and conflict levels always need a QP; the task level
        // does unless the conflict level's binding rows, frozen into the
        // basis, leave it no violated row or no freedom.
        for (index, report) in hqp.reports().iter().enumerate() {
            if index < 2 {
                assert_eq!(report.method, LevelMethod::QuadraticProgram, "seed {seed}, level {index}");
            }
            if report.method == LevelMethod::QuadraticProgram {
                assert_eq!(report.solver, QpSolver::ActiveSet, "seed {seed}, level {index}");
                level_qps[index] += 1;
            }
        }
        assert_eq!(allocations, 0, "seed {seed}: {allocations} allocations in one solve");
        hard_only.level_mut(0).clone_from(&levels[0]);
        let allocations = counted_solve(&mut hard_only);
        assert_eq!(allocations, 0, "seed {seed}, hard level alone: {allocations} allocations");
        for report in [hqp.regularization_report(), hard_only.regularization_report()] {
            if report.method == LevelMethod::QuadraticProgram {
                assert_eq!(report.solver, QpSolver::ActiveSet, "seed {seed}");
                minimum_norm_qps += 1;
            }
        }
    }
    assert!(minimum_norm_qps > 0, "no minimum-norm QP exercised");
    assert!(level_qps[2] > 0, "no task-level QP exercised: {level_qps:?}");
}
