//! The dense active-set path of the cascade against the Clarabel path
//! (`set_use_clarabel(true)`), on small and large random problems, with warm
//! starts, degenerate working sets and infeasible levels.
//!
//! Tolerances: the random data are O(1) (entries in [−1, 1], targets and
//! bounds O(1)), so x and the slacks are O(1) to O(10). Both paths solve to
//! the same lexicographic optimum up to their round-off allowances: with
//! `feasibility_tolerance = 1e-10` a held row may move by 2·10⁻¹⁰, which
//! moves x by that times the conditioning of the active rows (10² to 10⁴
//! here), and Clarabel stops at a 10⁻¹⁰ gap. A difference of 10⁻⁶ relative
//! to max(1, ‖x‖∞) is far below anything physical (x holds accelerations
//! of order 1 to 100 rad/s² and forces of order 10 to 1000 N in the
//! controller) and far above both solvers' round-off.

use nalgebra::{DMatrix, DVector};
use stepstack::hqp::{
    HierarchicalQp, HqpSettings, HqpStatus, Level, LevelMethod, LevelStatus, QpSolver,
};

mod common;

use common::hqp::{assert_entries_close, level, slack_norm, small_random_problem};
use common::Lcg;

const INFINITY: f64 = f64::INFINITY;

fn tight_settings() -> HqpSettings {
    HqpSettings {
        feasibility_tolerance: 1e-10,
        solver_tolerance: 1e-10,
        max_iterations: 200,
        ..HqpSettings::default()
    }
}

/// Solves with the active-set path and with Clarabel.
fn both(n: usize, levels: &[Level], settings: &HqpSettings) -> (HierarchicalQp, HierarchicalQp) {
    let mut active = HierarchicalQp::new(n, levels.to_vec(), settings.clone()).expect("valid");
    let mut clarabel = HierarchicalQp::new(n, levels.to_vec(), settings.clone()).expect("valid");
    clarabel.set_use_clarabel(true);
    let first = active.solve();
    let second = clarabel.solve();
    // Clarabel sometimes stops at reduced accuracy at these tolerances; the
    // active-set path has no such state.
    let normalise = |status| match status {
        HqpStatus::Inaccurate => HqpStatus::Solved,
        other => other,
    };
    assert!(
        matches!(first, HqpStatus::Solved | HqpStatus::HardInfeasible),
        "active set: {first:?}"
    );
    assert_eq!(first, normalise(second), "statuses differ");
    (active, clarabel)
}

/// Every QP of the active-set solve ran on the active-set path.
fn assert_no_fallback(hqp: &HierarchicalQp, label: &str) {
    for (index, report) in hqp.reports().iter().enumerate() {
        assert_ne!(
            report.solver,
            QpSolver::ClarabelFallback,
            "{label}: level {index} fell back to Clarabel: {report:?}"
        );
        assert_ne!(report.solver, QpSolver::Clarabel, "{label}: level {index}");
        if report.method == LevelMethod::QuadraticProgram {
            assert_eq!(report.solver, QpSolver::ActiveSet, "{label}: level {index}");
            assert_eq!(report.clarabel_iterations, 0, "{label}: level {index}");
            assert!(report.active_set_iterations > 0, "{label}: level {index}");
        } else {
            assert_eq!(report.solver, QpSolver::None, "{label}: level {index}");
        }
    }
    assert_ne!(
        hqp.regularization_report().solver,
        QpSolver::ClarabelFallback,
        "{label}: regularisation fell back"
    );
}

/// Compares the two solves: every level's slack relative to max(1, slack),
/// and x relative to max(1, ‖x‖∞), when Clarabel reports every level solved
/// to full accuracy. An `Inaccurate` Clarabel level moves its answer, and
/// every lower level's, by more than the tolerance: the slacks must then
/// agree down to the first level where they differ, and there the active
/// set's must be the smaller. Returns whether x was compared.
fn assert_same(
    active: &HierarchicalQp,
    clarabel: &HierarchicalQp,
    levels: &[Level],
    tolerance: f64,
    label: &str,
) -> bool {
    let x = active.solution();
    let reference = clarabel.solution();
    let accurate = clarabel
        .reports()
        .iter()
        .chain(std::iter::once(clarabel.regularization_report()))
        .all(|report| report.status != LevelStatus::Inaccurate);
    for (index, level) in levels.iter().enumerate() {
        let ours = slack_norm(level, x);
        let theirs = slack_norm(level, reference);
        let close = (ours - theirs).abs() <= tolerance * theirs.max(1.0);
        if !accurate && !close && ours < theirs {
            // Clarabel stopped early somewhere: the active-set answer must
            // then be lexicographically at least as good (here: strictly
            // better at the first level where they differ).
            return false;
        }
        assert!(close, "{label}: level {index} slack {ours} vs {theirs}");
    }
    if !accurate {
        return false;
    }
    let scale = reference.amax().max(1.0);
    let difference = (x - reference).amax();
    assert!(
        difference <= tolerance * scale,
        "{label}: x differs by {difference:e} (scale {scale:e})\nactive {:?}\nclarabel {:?}",
        active.reports(),
        clarabel.reports()
    );
    true
}

/// One random problem solved both ways: no QP fell back, and the solves
/// agree to 10⁻⁶. Returns whether x was compared and how many levels the
/// active-set solve ran as QPs.
fn compare_random(
    n: usize,
    levels: &[Level],
    settings: &HqpSettings,
    label: &str,
) -> (bool, usize) {
    let (active, clarabel) = both(n, levels, settings);
    assert_no_fallback(&active, label);
    let compared = assert_same(&active, &clarabel, levels, 1e-6, label);
    let qps = active
        .reports()
        .iter()
        .filter(|r| r.method == LevelMethod::QuadraticProgram)
        .count();
    (compared, qps)
}

// ----------------------------------------------------------------------
// Small random problems (the brute-force generator of hqp_brute_force.rs).

fn small_problem(seed: u64) -> (usize, Vec<Level>) {
    let layouts: [&[(usize, usize)]; 6] = [
        &[(1, 3), (2, 0)],
        &[(2, 2), (1, 2), (1, 0)],
        &[(0, 4), (2, 1), (2, 0)],
        &[(1, 2), (0, 3), (2, 0)],
        &[(0, 6), (1, 3), (3, 2)],
        &[(2, 5), (2, 4), (2, 0)],
    ];
    small_random_problem(seed, &layouts)
}

#[test]
fn small_random_problems_match_clarabel() {
    let settings = tight_settings();
    let mut qps = 0;
    let mut compared = 0;
    for seed in 0..120u64 {
        let (n, levels) = small_problem(seed);
        let (x_compared, level_qps) = compare_random(n, &levels, &settings, &format!("seed {seed}"));
        compared += usize::from(x_compared);
        qps += level_qps;
    }
    assert!(qps > 100, "only {qps} QPs exercised");
    assert!(compared > 100, "x compared on {compared} problems only");
}

// ----------------------------------------------------------------------
// Large random problems shaped like the controller's: n = 60, a hard level
// with 42 equalities and 100 inequalities of which `violated` are violated
// at the least-squares point, then task levels.

/// Minimum-norm solution of the full-row-rank system A x = b.
fn minimum_norm(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let gram = a * a.transpose();
    let y = gram.lu().solve(b).expect("full row rank");
    a.transpose() * y
}

struct Shape {
    n: usize,
    hard_equalities: usize,
    hard_inequalities: usize,
    violated: usize,
    /// (equality rows, inequality rows) of each task level.
    tasks: Vec<(usize, usize)>,
}

fn large_problem(seed: u64, shape: &Shape) -> Vec<Level> {
    let n = shape.n;
    let mut random = Lcg(seed.wrapping_mul(7919).wrapping_add(17));
    let mut hard = Level::new("hard", n, shape.hard_equalities, shape.hard_inequalities);
    hard.equality_matrix = DMatrix::from_fn(shape.hard_equalities, n, |_, _| random.symmetric());
    let feasible = DVector::from_fn(n, |_, _| random.symmetric());
    hard.equality_target = &hard.equality_matrix * &feasible;
    let least_squares = minimum_norm(&hard.equality_matrix, &hard.equality_target);
    hard.inequality_matrix =
        DMatrix::from_fn(shape.hard_inequalities, n, |_, _| random.symmetric());
    let at_feasible = &hard.inequality_matrix * &feasible;
    let at_least_squares = &hard.inequality_matrix * &least_squares;
    for row in 0..shape.hard_inequalities {
        let (f, l) = (at_feasible[row], at_least_squares[row]);
        let margin = 0.05 + 0.5 * random.next();
        let two_sided = row % 3 == 2;
        if row < shape.violated {
            // Between the feasible point and the least-squares point.
            let cut = f + (0.2 + 0.6 * random.next()) * (l - f);
            if l > f {
                hard.inequality_upper[row] = cut;
                if two_sided {
                    hard.inequality_lower[row] = f.min(l) - margin;
                }
            } else {
                hard.inequality_lower[row] = cut;
                if two_sided {
                    hard.inequality_upper[row] = f.max(l) + margin;
                }
            }
        } else {
            let (low, high) = (f.min(l) - margin, f.max(l) + margin);
            match row % 3 {
                0 => hard.inequality_upper[row] = high,
                1 => hard.inequality_lower[row] = low,
                _ => {
                    hard.inequality_lower[row] = low;
                    hard.inequality_upper[row] = high;
                }
            }
        }
    }
    let mut levels = vec![hard];
    for (index, &(equalities, inequalities)) in shape.tasks.iter().enumerate() {
        let mut level = Level::new(format!("task {index}"), n, equalities, inequalities);
        level.equality_matrix = DMatrix::from_fn(equalities, n, |_, _| random.symmetric());
        level.equality_target = DVector::from_fn(equalities, |_, _| 3.0 * random.symmetric());
        level.inequality_matrix = DMatrix::from_fn(inequalities, n, |_, _| random.symmetric());
        for row in 0..inequalities {
            let centre = 0.5 * random.symmetric();
            if row % 2 == 0 {
                level.inequality_upper[row] = centre;
            } else {
                level.inequality_lower[row] = centre;
            }
        }
        levels.push(level);
    }
    levels
}

fn controller_shape(violated: usize) -> Shape {
    Shape {
        n: 60,
        hard_equalities: 42,
        hard_inequalities: 100,
        violated,
        tasks: vec![(6, 0), (36, 0), (12, 0)],
    }
}

#[test]
fn large_random_problems_match_clarabel() {
    let settings = tight_settings();
    let shapes = [
        controller_shape(10),
        controller_shape(65),
        Shape {
            n: 40,
            hard_equalities: 20,
            hard_inequalities: 100,
            violated: 30,
            tasks: vec![(5, 0), (10, 0), (30, 0)],
        },
        Shape {
            n: 50,
            hard_equalities: 30,
            hard_inequalities: 90,
            violated: 20,
            // The second task has inequalities of its own (elastic or
            // feasibility QP at a task level).
            tasks: vec![(4, 0), (6, 10), (40, 0)],
        },
        Shape {
            n: 60,
            hard_equalities: 24,
            hard_inequalities: 100,
            violated: 40,
            tasks: vec![(3, 0), (6, 0), (30, 0)],
        },
    ];
    let mut qps = 0;
    let mut compared = 0;
    for (shape_index, shape) in shapes.iter().enumerate() {
        for seed in 0..6u64 {
            let levels = large_problem(seed + 100 * shape_index as u64, shape);
            let label = format!("shape {shape_index}, seed {seed}");
            let (x_compared, level_qps) = compare_random(shape.n, &levels, &settings, &label);
            compared += usize::from(x_compared);
            qps += level_qps;
        }
    }
    assert!(qps >= 60, "only {qps} QPs exercised");
    assert!(compared >= 20, "x compared on {compared} problems only");
}

#[test]
fn warm_started_resolves_equal_cold_solves() {
    // One solver object re-solves a slowly drifting problem (warm start from
    // the previous working sets); a fresh object solves each problem cold.
    let settings = tight_settings();
    let shape = controller_shape(30);
    let base = large_problem(7, &shape);
    let mut random = Lcg(99);
    let mut warm = HierarchicalQp::new(shape.n, base.clone(), settings.clone()).expect("valid");
    let mut warm_iterations = 0;
    let mut cold_iterations = 0;
    for tick in 0..40 {
        let mut levels = base.clone();
        let phase = 0.05 * tick as f64;
        for level in &mut levels {
            for value in level.equality_target.iter_mut() {
                *value += 0.02 * phase.sin() + 0.002 * random.symmetric();
            }
            for row in 0..level.inequality_rows() {
                let shift = 0.01 * (phase + row as f64).cos();
                level.inequality_lower[row] += shift;
                level.inequality_upper[row] += shift;
            }
        }
        for (index, level) in levels.iter().enumerate() {
            *warm.level_mut(index) = level.clone();
        }
        let warm_status = warm.solve();
        let mut cold = HierarchicalQp::new(shape.n, levels.clone(), settings.clone()).expect("valid");
        let cold_status = cold.solve();
        assert_eq!(warm_status, cold_status, "tick {tick}");
        let label = format!("tick {tick}");
        assert_no_fallback(&warm, &label);
        assert_no_fallback(&cold, &label);
        let scale = cold.solution().amax().max(1.0);
        let difference = (warm.solution() - cold.solution()).amax();
        assert!(
            difference <= 1e-8 * scale,
            "tick {tick}: warm and cold differ by {difference:e}"
        );
        if tick > 0 {
            warm_iterations += warm
                .reports()
                .iter()
                .map(|r| r.active_set_iterations)
                .sum::<u32>();
            cold_iterations += cold
                .reports()
                .iter()
                .map(|r| r.active_set_iterations)
                .sum::<u32>();
        }
    }
    assert!(
        warm_iterations < cold_iterations,
        "warm start should save iterations: {warm_iterations} vs {cold_iterations}"
    );
}

#[test]
fn degenerate_working_sets_solve() {
    // Level 0: x1 ≤ 1 three times (duplicates), x1 + x2 ≤ 2, 2 x1 + 2 x2 ≤ 4
    // (a multiple), x1 + x2 + 0·x3 ≤ 2 (same again) and x2 ≤ 1: at the
    // optimum of level 1 (pull to (3, 3, 0)) five rows are active but only
    // two are independent. Level 2 pulls x3 to 5.
    let n = 3;
    let limits: Vec<(&[f64], f64, f64)> = vec![
        (&[1.0, 0.0, 0.0], -INFINITY, 1.0),
        (&[1.0, 0.0, 0.0], -INFINITY, 1.0),
        (&[1.0, 0.0, 0.0], -INFINITY, 1.0),
        (&[1.0, 1.0, 0.0], -INFINITY, 2.0),
        (&[2.0, 2.0, 0.0], -INFINITY, 4.0),
        (&[1.0, 1.0, 0.0], -INFINITY, 2.0),
        (&[0.0, 1.0, 0.0], -INFINITY, 1.0),
    ];
    let levels = vec![
        level("limits", n, &[], &limits),
        level("pull", n, &[(&[1.0, 0.0, 0.0], 3.0), (&[0.0, 1.0, 0.0], 3.0)], &[]),
        level("third", n, &[(&[0.0, 0.0, 1.0], 5.0)], &[]),
    ];
    let (active, clarabel) = both(n, &levels, &tight_settings());
    assert_no_fallback(&active, "degenerate");
    assert_entries_close(active.solution(), &[1.0, 1.0, 5.0], 1e-9);
    assert!(assert_same(&active, &clarabel, &levels, 1e-7, "degenerate"));

    // The same rows as the hard level's own rows, violated at x = 0
    // (lower bounds), so the dual solver meets them all at once: x1 ≥ 1
    // twice, x1 + x2 ≥ 2, 3 x1 + 3 x2 ≥ 6, x2 ≥ 1.
    let rows: Vec<(&[f64], f64, f64)> = vec![
        (&[1.0, 0.0, 0.0], 1.0, INFINITY),
        (&[1.0, 0.0, 0.0], 1.0, INFINITY),
        (&[1.0, 1.0, 0.0], 2.0, INFINITY),
        (&[3.0, 3.0, 0.0], 6.0, INFINITY),
        (&[0.0, 1.0, 0.0], 1.0, INFINITY),
    ];
    let levels = vec![
        level("floor", n, &[], &rows),
        level("origin", n, &[(&[1.0, 0.0, 0.0], 0.0), (&[0.0, 1.0, 0.0], 0.0)], &[]),
    ];
    let (active, clarabel) = both(n, &levels, &tight_settings());
    assert_no_fallback(&active, "degenerate floor");
    assert_entries_close(active.solution(), &[1.0, 1.0, 0.0], 1e-9);
    assert!(assert_same(&active, &clarabel, &levels, 1e-7, "degenerate floor"));

    // Rank-deficient active set in a task level's least-squares QP: the
    // task x1 + x2 = 10 against the duplicated held rows above.
    let levels = vec![
        level("limits", n, &[], &limits),
        level("sum", n, &[(&[1.0, 1.0, 0.0], 10.0), (&[2.0, 2.0, 0.0], 20.0)], &[]),
        level("spread", n, &[(&[1.0, -1.0, 0.0], 4.0)], &[]),
    ];
    let (active, clarabel) = both(n, &levels, &tight_settings());
    assert_no_fallback(&active, "rank-deficient task");
    // x1 + x2 stops at 2; then x1 − x2 = 4 is cut by x1 ≤ 1 → (1, 1).
    assert_entries_close(active.solution(), &[1.0, 1.0, 0.0], 1e-9);
    assert!(assert_same(&active, &clarabel, &levels, 1e-7, "rank-deficient task"));
}

/// The large elastic problems: n = 40, a hard level with 20 equalities and
/// 60 inequalities (15 violated at the least-squares point), then `tasks`.
fn elastic_shape(tasks: Vec<(usize, usize)>) -> Shape {
    Shape {
        n: 40,
        hard_equalities: 20,
        hard_inequalities: 60,
        violated: 15,
        tasks,
    }
}

/// Rows `row` and `row + 1` of `level` become c·x ≥ 1 and c·x ≤ `upper`,
/// with c row `row`'s coefficients.
fn contradicting_pair(level: &mut Level, row: usize, upper: f64) {
    let coefficients = level.inequality_matrix.row(row).into_owned();
    level.inequality_matrix.row_mut(row + 1).copy_from(&coefficients);
    level.inequality_lower[row] = 1.0;
    level.inequality_upper[row] = INFINITY;
    level.inequality_lower[row + 1] = -INFINITY;
    level.inequality_upper[row + 1] = upper;
}

/// Solves `levels` both ways; checks that no QP fell back, that level
/// `index` (described as `what`) is infeasible, its slack above
/// `minimum_slack`, and that the two solves agree to `tolerance`.
fn check_elastic(
    n: usize,
    levels: &[Level],
    label: &str,
    index: usize,
    minimum_slack: f64,
    what: &str,
    tolerance: f64,
) {
    let (active, clarabel) = both(n, levels, &tight_settings());
    assert_no_fallback(&active, label);
    assert!(
        active.reports()[index].slack_norm > minimum_slack,
        "{label}: {what} is infeasible"
    );
    assert_same(&active, &clarabel, levels, tolerance, label);
}

#[test]
fn infeasible_levels_use_the_elastic_problem() {
    let n = 3;
    // Level 1 asks x1 ≥ 2, x1 + x2 ≤ 0 and x2 ≥ 1 while level 0 keeps
    // |x1|, |x2| ≤ 0.5: min (2 − x1)² + (x1 + x2)² + (1 − x2)² over the box.
    // Unconstrained the optimum is (1, 0); the box stops x1 at 0.5, and then
    // (0.5 + x2)² + (1 − x2)² gives x2 = 0.25 (the x1 derivative −1.5 < 0
    // confirms the bound is active). Slack² = 1.5² + 0.75² + 0.75².
    let box_rows: Vec<(&[f64], f64, f64)> = vec![
        (&[1.0, 0.0, 0.0], -0.5, 0.5),
        (&[0.0, 1.0, 0.0], -0.5, 0.5),
        (&[0.0, 0.0, 1.0], -1.5, 1.5),
    ];
    let levels = vec![
        level("box", n, &[], &box_rows),
        level(
            "conflict",
            n,
            &[],
            &[
                (&[1.0, 0.0, 0.0], 2.0, INFINITY),
                (&[1.0, 1.0, 0.0], -INFINITY, 0.0),
                (&[0.0, 1.0, 0.0], 1.0, INFINITY),
            ],
        ),
        level("x3", n, &[(&[0.0, 0.0, 1.0], 1.0)], &[]),
    ];
    let (active, clarabel) = both(n, &levels, &tight_settings());
    assert_no_fallback(&active, "elastic");
    assert_entries_close(active.solution(), &[0.5, 0.25, 1.0], 1e-9);
    let expected_slack = (1.5_f64.powi(2) + 2.0 * 0.75_f64.powi(2)).sqrt();
    assert!((active.reports()[1].slack_norm - expected_slack).abs() < 1e-9);
    assert_eq!(active.reports()[1].status, LevelStatus::Optimal);
    assert!(assert_same(&active, &clarabel, &levels, 1e-7, "elastic"));

    // A hard level that is infeasible in itself, with equalities: x1 + x2 =
    // 4 and x1 ≤ 1, x2 ≤ 1 → the compromise minimises (x1 + x2 − 4)² +
    // (x1 − 1)² + (x2 − 1)² → x1 = x2 = 5/3. The task x3 = 2 still holds.
    let levels = vec![
        level(
            "hard",
            n,
            &[(&[1.0, 1.0, 0.0], 4.0)],
            &[
                (&[1.0, 0.0, 0.0], -INFINITY, 1.0),
                (&[0.0, 1.0, 0.0], -INFINITY, 1.0),
            ],
        ),
        level("x3", n, &[(&[0.0, 0.0, 1.0], 2.0)], &[]),
    ];
    let (mut active, clarabel) = both(n, &levels, &tight_settings());
    assert_eq!(active.solve(), HqpStatus::HardInfeasible);
    assert_no_fallback(&active, "hard infeasible");
    assert_entries_close(active.solution(), &[5.0 / 3.0, 5.0 / 3.0, 2.0], 1e-9);
    assert!(assert_same(&active, &clarabel, &levels, 1e-7, "hard infeasible"));

    // Large: a task level whose own inequalities contradict the hard level.
    let shape = elastic_shape(vec![(3, 0), (0, 30), (20, 0)]);
    for seed in 0..6 {
        let mut levels = large_problem(seed + 500, &shape);
        // Make the inequality task infeasible: pairs of rows x·c ≥ 1, x·c ≤ −1.
        let task = &mut levels[2];
        for row in (0..task.inequality_rows()).step_by(2) {
            if row + 1 < task.inequality_rows() {
                contradicting_pair(task, row, -1.0);
            }
        }
        let label = format!("elastic seed {seed}");
        check_elastic(shape.n, &levels, &label, 2, 1.0, "level", 1e-6);
    }

    // Large: a hard level that contradicts itself (four pairs c·x ≥ 1,
    // c·x ≤ 0.5), so the elastic QP runs at level 0 over all 40 coordinates.
    // Clarabel's elastic answers converge slowly in the near-zero slacks of
    // the rows that do hold (the reason the cascade tries the feasibility QP
    // first): 10⁻⁵ relative here.
    let shape = elastic_shape(vec![(3, 0), (6, 4), (20, 0)]);
    for seed in 0..6 {
        let mut levels = large_problem(seed + 700, &shape);
        let hard = &mut levels[0];
        for pair in 0..4 {
            contradicting_pair(hard, 2 * pair, 0.5);
        }
        let label = format!("hard elastic seed {seed}");
        check_elastic(shape.n, &levels, &label, 0, 0.1, "hard level", 1e-5);
    }
}

#[test]
fn a_last_level_blind_to_some_directions_keeps_its_optimum_over_warm_solves() {
    // The last level asks for x₀ = x₁ = 2 and sees nothing else; the hard
    // rows cut that off (x₀ + x₁ ≤ 1, x₁ + x₃ ≤ e) and bound the directions
    // it ignores with bounds that move from solve to solve. Its QP answers
    // are warm started and then moved inside the rows that do not bind;
    // every solve must still give the lexicographic optimum Clarabel gives
    // (the final level makes x unique), with no fallback.
    let n = 6;
    let settings = tight_settings();
    let e = |v: &[(usize, f64)]| {
        let mut row = vec![0.0; n];
        for &(column, value) in v {
            row[column] = value;
        }
        row
    };
    let mut warm: Option<HierarchicalQp> = None;
    let mut qp_solves = 0;
    for tick in 0..40 {
        let phase = 0.3 * tick as f64;
        let (c, d, limit) = (0.5 + 0.4 * phase.sin(), 0.2 * phase.cos(), 0.6 + 0.3 * (0.7 * phase).sin());
        let rows = [
            (e(&[(0, 1.0), (1, 1.0)]), -INFINITY, 1.0),
            (e(&[(1, 1.0), (3, 1.0)]), -INFINITY, limit),
            (e(&[(2, 1.0)]), c, 3.0),
            (e(&[(3, 1.0), (4, -1.0)]), d, INFINITY),
            (e(&[(3, 1.0), (4, 1.0)]), -4.0, 4.0),
            (e(&[(5, 1.0), (2, 0.5)]), -1.0, 1.0 + c),
        ];
        let inequalities: Vec<(&[f64], f64, f64)> = rows.iter().map(|(r, l, u)| (r.as_slice(), *l, *u)).collect();
        let hard = level("hard", n, &[], &inequalities);
        let (x0, x1) = (e(&[(0, 1.0)]), e(&[(1, 1.0)]));
        let task = level("task", n, &[(&x0, 2.0), (&x1, 2.0)], &[]);
        let levels = vec![hard, task];
        let solver = warm.get_or_insert_with(|| HierarchicalQp::new(n, levels.clone(), settings.clone()).expect("valid"));
        for (index, level) in levels.iter().enumerate() {
            *solver.level_mut(index) = level.clone();
        }
        assert_eq!(solver.solve(), HqpStatus::Solved, "tick {tick}");
        let label = format!("tick {tick}");
        assert_no_fallback(solver, &label);
        if solver.reports()[1].method == LevelMethod::QuadraticProgram {
            qp_solves += 1;
        }
        let mut clarabel = HierarchicalQp::new(n, levels.clone(), settings.clone()).expect("valid");
        clarabel.set_use_clarabel(true);
        clarabel.solve();
        assert_same(solver, &clarabel, &levels, 1e-6, &label);
    }
    assert!(qp_solves >= 30, "the last level needed a QP in {qp_solves} of 40 solves");
}
