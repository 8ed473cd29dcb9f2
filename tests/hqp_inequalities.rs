//! Cascades with inequality rows, hand-computed lexicographic solutions, and
//! invalid input handling.

use nalgebra::DVector;
use stepstack::hqp::{
    HierarchicalQp, HqpSettings, HqpStatus, InputIssueKind, Level, LevelField, LevelMethod,
    LevelStatus,
};

mod common;

use common::hqp::{assert_close, level};

const INFINITY: f64 = f64::INFINITY;

fn solve(n: usize, levels: Vec<Level>) -> (HqpStatus, HierarchicalQp) {
    let mut hqp = HierarchicalQp::new(n, levels, HqpSettings::default()).expect("valid problem");
    let status = hqp.solve();
    (status, hqp)
}

#[test]
fn active_and_inactive_top_level_inequalities() {
    // Level 0: x1 ≤ 1 (becomes active) and x2 ≥ −5 (stays inactive).
    // Level 1 pulls towards (3, 2): x1 stops at 1, x2 reaches 2. x = (1, 2),
    // level 1 slack |1 − 3| = 2.
    let n = 2;
    let (status, hqp) = solve(
        n,
        vec![
            level(
                "limits",
                n,
                &[],
                &[(&[1.0, 0.0], -INFINITY, 1.0), (&[0.0, 1.0], -5.0, INFINITY)],
            ),
            level("pull", n, &[(&[1.0, 0.0], 3.0), (&[0.0, 1.0], 2.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[1.0, 2.0], 1e-6);
    let reports = hqp.reports();
    // x = 0 already meets the limits: no work at level 0.
    assert_eq!(reports[0].method, LevelMethod::Trivial);
    assert_eq!(reports[1].method, LevelMethod::QuadraticProgram);
    assert!(reports[0].slack_norm < 1e-6);
    assert!((reports[1].slack_norm - 2.0).abs() < 1e-6);
    assert!(hqp.solution()[0] <= 1.0 + 2e-7);
}

#[test]
fn middle_level_inequality_against_lower_equality() {
    // Level 0: x1 + x2 = 1. Level 1: x1 ≥ 0.8. Level 2: x1 = 0, x2 = 0.
    // On the line x2 = 1 − x1, level 2 wants x1 = 0.5, but level 1 keeps
    // x1 ≥ 0.8: x = (0.8, 0.2).
    let n = 2;
    let (status, hqp) = solve(
        n,
        vec![
            level("line", n, &[(&[1.0, 1.0], 1.0)], &[]),
            level("floor", n, &[], &[(&[1.0, 0.0], 0.8, INFINITY)]),
            level("origin", n, &[(&[1.0, 0.0], 0.0), (&[0.0, 1.0], 0.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[0.8, 0.2], 1e-6);
    assert!(hqp.reports()[1].slack_norm < 1e-6);
}

#[test]
fn infeasible_hard_level_mixed() {
    // Level 0: x1 = 0 and x1 ≥ 3 together: minimise x1² + w² with x1 + w ≥ 3
    // → x1 = w = 1.5, slack √(1.5² + 1.5²). Level 1: x2 = 1.
    let n = 2;
    let (status, hqp) = solve(
        n,
        vec![
            level(
                "hard",
                n,
                &[(&[1.0, 0.0], 0.0)],
                &[(&[1.0, 0.0], 3.0, INFINITY)],
            ),
            level("task", n, &[(&[0.0, 1.0], 1.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::HardInfeasible);
    assert_close(hqp.solution(), &[1.5, 1.0], 1e-6);
    assert!((hqp.reports()[0].slack_norm - 4.5_f64.sqrt()).abs() < 1e-6);
    assert_eq!(hqp.reports()[1].status, LevelStatus::Optimal);
}

#[test]
fn infeasible_hard_level_inequalities_only() {
    // Level 0: x1 ≤ 0 and x1 ≥ 2: the slacks split the gap, x1 = 1, slack √2.
    // Level 1: x1 = 5 cannot move x1 (it would grow level 0's slack); x2 = 3.
    let n = 2;
    let (status, hqp) = solve(
        n,
        vec![
            level(
                "hard",
                n,
                &[],
                &[(&[1.0, 0.0], -INFINITY, 0.0), (&[1.0, 0.0], 2.0, INFINITY)],
            ),
            level("task", n, &[(&[1.0, 0.0], 5.0), (&[0.0, 1.0], 3.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::HardInfeasible);
    assert_close(hqp.solution(), &[1.0, 3.0], 1e-6);
    assert!((hqp.reports()[0].slack_norm - 2.0_f64.sqrt()).abs() < 1e-6);
}

#[test]
fn non_finite_and_invalid_inputs_do_not_panic() {
    let n = 2;
    let make = || {
        vec![
            level(
                "hard",
                n,
                &[(&[1.0, 0.0], 1.0)],
                &[(&[0.0, 1.0], -1.0, 1.0)],
            ),
            level("task", n, &[(&[0.0, 1.0], 3.0)], &[]),
        ]
    };
    let mut hqp = HierarchicalQp::new(n, make(), HqpSettings::default()).expect("valid problem");
    assert_eq!(hqp.solve(), HqpStatus::Solved);
    assert_close(hqp.solution(), &[1.0, 1.0], 1e-6);

    hqp.level_mut(1).equality_matrix[(0, 1)] = f64::NAN;
    assert_eq!(hqp.solve(), HqpStatus::NonFinite);
    assert_close(hqp.solution(), &[0.0, 0.0], 0.0);
    let issue = hqp.input_issue().expect("issue reported");
    assert_eq!(
        (issue.level, issue.field, issue.row, issue.column),
        (1, LevelField::EqualityMatrix, 0, 1)
    );
    assert_eq!(issue.kind, InputIssueKind::NonFinite);
    assert!(hqp
        .reports()
        .iter()
        .all(|report| report.status == LevelStatus::NotSolved));

    hqp.level_mut(1).equality_matrix[(0, 1)] = 1.0;
    hqp.level_mut(0).equality_target[0] = f64::INFINITY;
    assert_eq!(hqp.solve(), HqpStatus::NonFinite);
    assert_eq!(
        hqp.input_issue().map(|issue| issue.field),
        Some(LevelField::EqualityTarget)
    );

    hqp.level_mut(0).equality_target[0] = 1.0;
    hqp.level_mut(0).inequality_lower[0] = 2.0; // above the upper bound 1
    assert_eq!(hqp.solve(), HqpStatus::Invalid);
    assert_eq!(
        hqp.input_issue().map(|issue| issue.kind),
        Some(InputIssueKind::InvalidBounds)
    );

    hqp.level_mut(0).inequality_lower[0] = -1.0;
    hqp.level_mut(1).equality_target = DVector::zeros(3); // shape change
    assert_eq!(hqp.solve(), HqpStatus::ShapeChanged);
    assert_eq!(
        hqp.input_issue().map(|issue| issue.kind),
        Some(InputIssueKind::ShapeChanged)
    );

    hqp.level_mut(1).equality_target = DVector::from_element(1, 3.0);
    assert_eq!(hqp.solve(), HqpStatus::Solved);
    assert!(hqp.input_issue().is_none());
    assert_close(hqp.solution(), &[1.0, 1.0], 1e-6);
}

#[test]
fn mixed_equality_and_inequality_level() {
    // Level 0: x3 = 0. Level 1: x1 + x2 = 2 and x1 ≤ 0.5 (compatible: slack
    // 0). Level 2: x1 = 2, x2 = 2. On the line the closest point to (2, 2) is
    // (1, 1), cut by x1 ≤ 0.5 → x = (0.5, 1.5, 0).
    let n = 3;
    let (status, hqp) = solve(
        n,
        vec![
            level("hard", n, &[(&[0.0, 0.0, 1.0], 0.0)], &[]),
            level(
                "mixed",
                n,
                &[(&[1.0, 1.0, 0.0], 2.0)],
                &[(&[1.0, 0.0, 0.0], -INFINITY, 0.5)],
            ),
            level(
                "pull",
                n,
                &[(&[1.0, 0.0, 0.0], 2.0), (&[0.0, 1.0, 0.0], 2.0)],
                &[],
            ),
        ],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[0.5, 1.5, 0.0], 1e-6);
    assert!(hqp.reports()[1].slack_norm < 1e-6);
}

#[test]
fn mixed_level_with_internal_conflict() {
    // Level 1: x1 = 2 and x1 ≤ 0 in the same level: minimise (x1 − 2)² + w²
    // with x1 + w ≤ 0 → x1 = 1, w = −1, slack √2. Level 2: x1 = 0, x2 = 7
    // cannot move x1 any more; x2 = 7. x = (1, 7).
    let n = 2;
    let (status, hqp) = solve(
        n,
        vec![
            level("hard", n, &[], &[(&[0.0, 1.0], -10.0, 10.0)]),
            level(
                "mixed",
                n,
                &[(&[1.0, 0.0], 2.0)],
                &[(&[1.0, 0.0], -INFINITY, 0.0)],
            ),
            level("pull", n, &[(&[1.0, 0.0], 0.0), (&[0.0, 1.0], 7.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[1.0, 7.0], 1e-6);
    assert_eq!(hqp.reports()[1].status, LevelStatus::Optimal);
    assert!((hqp.reports()[1].slack_norm - 2.0_f64.sqrt()).abs() < 1e-6);
}

#[test]
fn one_and_two_sided_bounds() {
    // Level 0: −1 ≤ x1 ≤ 1, x2 ≥ 0.5, x3 ≤ −0.25, −2 ≤ x4 ≤ 2 (inactive).
    // Level 1: x = (−3, 0, 0, 1) → clipped to (−1, 0.5, −0.25, 1).
    let n = 4;
    let (status, hqp) = solve(
        n,
        vec![
            level(
                "bounds",
                n,
                &[],
                &[
                    (&[1.0, 0.0, 0.0, 0.0], -1.0, 1.0),
                    (&[0.0, 1.0, 0.0, 0.0], 0.5, INFINITY),
                    (&[0.0, 0.0, 1.0, 0.0], -INFINITY, -0.25),
                    (&[0.0, 0.0, 0.0, 1.0], -2.0, 2.0),
                ],
            ),
            level(
                "pull",
                n,
                &[
                    (&[1.0, 0.0, 0.0, 0.0], -3.0),
                    (&[0.0, 1.0, 0.0, 0.0], 0.0),
                    (&[0.0, 0.0, 1.0, 0.0], 0.0),
                    (&[0.0, 0.0, 0.0, 1.0], 1.0),
                ],
                &[],
            ),
        ],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[-1.0, 0.5, -0.25, 1.0], 1e-6);
    // Level 0 needed a QP: x = 0 violates x2 ≥ 0.5 and x3 ≤ −0.25.
    assert_eq!(hqp.reports()[0].method, LevelMethod::QuadraticProgram);
}

#[test]
fn regularisation_picks_minimum_norm() {
    // Only x1 + x2 + x3 = 3: the minimum-norm solution is (1, 1, 1).
    let n = 3;
    let (status, hqp) = solve(n, vec![level("plane", n, &[(&[1.0, 1.0, 1.0], 3.0)], &[])]);
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[1.0, 1.0, 1.0], 1e-9);

    // With x1 ≥ 2 as well: minimise ‖x‖ on the plane with x1 ≥ 2 → x1 = 2,
    // x2 = x3 = 0.5 (the final regularisation needs a QP here).
    let (status, hqp) = solve(
        n,
        vec![level(
            "plane",
            n,
            &[(&[1.0, 1.0, 1.0], 3.0)],
            &[(&[1.0, 0.0, 0.0], 2.0, INFINITY)],
        )],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[2.0, 0.5, 0.5], 1e-6);

    // No rows at all: x = 0.
    let (status, hqp) = solve(n, vec![Level::new("empty", n, 2, 2)]);
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[0.0, 0.0, 0.0], 0.0);
}

/// Clarabel-only solves limited to one interior-point iteration: every QP
/// stops at its iteration limit, so a level that needs one fails.
fn solve_with_failing_qps(n: usize, levels: Vec<Level>) -> (HqpStatus, HierarchicalQp) {
    let settings = HqpSettings { max_iterations: 1, ..HqpSettings::default() };
    let mut hqp = HierarchicalQp::new(n, levels, settings).expect("valid problem");
    hqp.set_use_clarabel(true);
    let status = hqp.solve();
    (status, hqp)
}

#[test]
fn numerical_failures_name_the_failed_level() {
    // Level 0: x1 ≤ 1, met at x = 0 without a QP. Level 1 pulls to (2, 0)
    // and needs a QP (its least-squares point breaks x1 ≤ 1), which fails:
    // the level is skipped and x stays at the hard level's point, 0.
    let n = 2;
    let (status, hqp) = solve_with_failing_qps(
        n,
        vec![
            level("limit", n, &[], &[(&[1.0, 0.0], -INFINITY, 1.0)]),
            level("pull", n, &[(&[1.0, 0.0], 2.0), (&[0.0, 1.0], 0.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::LevelFailed { level: 1 });
    assert_eq!(hqp.reports()[0].status, LevelStatus::Optimal);
    assert_eq!(hqp.reports()[1].status, LevelStatus::MaxIterations);
    // A zero x is a valid answer here: it meets the hard level.
    assert_close(hqp.solution(), &[0.0, 0.0], 0.0);

    // The hard level itself needs a QP: x1 + x2 = 2 with x1 ≤ 0.5 (its
    // least-squares point (1, 1) breaks the bound). Its failure makes x
    // unusable, whatever the levels below do.
    let (status, hqp) = solve_with_failing_qps(
        n,
        vec![
            level("hard", n, &[(&[1.0, 1.0], 2.0)], &[(&[1.0, 0.0], -INFINITY, 0.5)]),
            level("pull", n, &[(&[1.0, -1.0], 0.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::HardFailed);
    assert_eq!(hqp.reports()[0].status, LevelStatus::MaxIterations);
    assert_close(hqp.solution(), &[0.0, 0.0], 0.0);

    // With the default iteration limit both problems solve.
    let (status, hqp) = solve(
        n,
        vec![
            level("hard", n, &[(&[1.0, 1.0], 2.0)], &[(&[1.0, 0.0], -INFINITY, 0.5)]),
            level("pull", n, &[(&[1.0, -1.0], 0.0)], &[]),
        ],
    );
    assert_eq!(status, HqpStatus::Solved);
    assert_close(hqp.solution(), &[0.5, 1.5], 1e-6);
}
