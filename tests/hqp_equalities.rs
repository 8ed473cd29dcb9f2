//! Equality-only cascades with hand-computed lexicographic solutions, and a
//! randomised check that lower levels never disturb higher ones.

use nalgebra::DVector;
use stepstack::hqp::{HierarchicalQp, HqpSettings, HqpStatus, Level, LevelMethod, LevelStatus};

mod common;

use common::hqp::{add_squared_violations, assert_close, random_levels};
use common::Lcg;

fn equality_level(name: &str, n: usize, rows: &[&[f64]], targets: &[f64]) -> Level {
    let mut level = Level::new(name, n, rows.len(), 0);
    for (row, values) in rows.iter().enumerate() {
        for (column, value) in values.iter().enumerate() {
            level.equality_matrix[(row, column)] = *value;
        }
        level.equality_target[row] = targets[row];
    }
    level
}

#[test]
fn conflicting_equality_levels() {
    // Level A: x1 + x2 = 1. Level B: x1 = 2, x2 = 0 (conflicts with A).
    // B is solved on the line x1 + x2 = 1: the closest point to (2, 0) is
    // (2, 0) − ((2 + 0 − 1)/2)(1, 1) = (1.5, −0.5), slack ‖(−0.5, −0.5)‖ = √0.5.
    // x3 is left free by both and the final regularisation sets it to 0.
    let n = 3;
    let levels = vec![
        equality_level("A", n, &[&[1.0, 1.0, 0.0]], &[1.0]),
        equality_level("B", n, &[&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0]], &[2.0, 0.0]),
    ];
    let mut hqp = HierarchicalQp::new(n, levels, HqpSettings::default()).expect("valid problem");
    assert_eq!(hqp.solve(), HqpStatus::Solved);
    assert_close(hqp.solution(), &[1.5, -0.5, 0.0], 1e-9);
    let reports = hqp.reports();
    assert_eq!(reports.len(), 2);
    assert!(reports[0].slack_norm < 1e-12);
    assert!((reports[1].slack_norm - 0.5_f64.sqrt()).abs() < 1e-9);
    for report in reports {
        assert_eq!(report.status, LevelStatus::Optimal);
        assert_eq!(report.method, LevelMethod::LeastSquares);
        assert_eq!(report.iterations, 0);
    }
}

#[test]
fn rank_deficient_level() {
    // Level 0: x1 + x2 = 1 written twice (once scaled by 2) plus an all-zero
    // inactive row: rank 1. Level 1: x = (3, 0, 1).
    // Level 1 on the plane x1 + x2 = 1: x3 = 1 and (x1, x2) = (3, 0) −
    // ((3 + 0 − 1)/2)(1, 1) = (2, −1). So x = (2, −1, 1).
    let n = 3;
    let levels = vec![
        equality_level(
            "duplicate",
            n,
            &[&[1.0, 1.0, 0.0], &[2.0, 2.0, 0.0], &[0.0, 0.0, 0.0]],
            &[1.0, 2.0, 0.0],
        ),
        equality_level(
            "target",
            n,
            &[&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0]],
            &[3.0, 0.0, 1.0],
        ),
    ];
    let mut hqp = HierarchicalQp::new(n, levels, HqpSettings::default()).expect("valid problem");
    assert_eq!(hqp.solve(), HqpStatus::Solved);
    assert_close(hqp.solution(), &[2.0, -1.0, 1.0], 1e-9);
    assert!(hqp.reports()[0].slack_norm < 1e-12);
    // Level 1 slack: (2 − 3, −1 − 0, 0) → √2.
    assert!((hqp.reports()[1].slack_norm - 2.0_f64.sqrt()).abs() < 1e-9);
}

#[test]
fn inconsistent_level_gives_least_squares_compromise() {
    // Level 0: x3 = 5. Level 1 asks x1 = 1, x1 = 3 and x1 + x2 = 0, which
    // cannot all hold: minimise (x1 − 1)² + (x1 − 3)² + (x1 + x2)² → x2 = −x1,
    // x1 = 2. x = (2, −2, 5), level 1 slack √(1 + 1) = √2, status Optimal.
    let n = 3;
    let levels = vec![
        equality_level("hard", n, &[&[0.0, 0.0, 1.0]], &[5.0]),
        equality_level(
            "inconsistent",
            n,
            &[&[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], &[1.0, 1.0, 0.0]],
            &[1.0, 3.0, 0.0],
        ),
    ];
    let mut hqp = HierarchicalQp::new(n, levels, HqpSettings::default()).expect("valid problem");
    assert_eq!(hqp.solve(), HqpStatus::Solved);
    assert_close(hqp.solution(), &[2.0, -2.0, 5.0], 1e-9);
    assert_eq!(hqp.reports()[1].status, LevelStatus::Optimal);
    assert!((hqp.reports()[1].slack_norm - 2.0_f64.sqrt()).abs() < 1e-9);
}

#[test]
fn inconsistent_hard_level_is_hard_infeasible() {
    // Level 0: x1 = 1 and x1 = 3 → compromise x1 = 2 with slack √2: the hard
    // level is not met. Level 1: x2 = 4 still applies. x = (2, 4).
    let n = 2;
    let levels = vec![
        equality_level("hard", n, &[&[1.0, 0.0], &[1.0, 0.0]], &[1.0, 3.0]),
        equality_level("task", n, &[&[0.0, 1.0]], &[4.0]),
    ];
    let mut hqp = HierarchicalQp::new(n, levels, HqpSettings::default()).expect("valid problem");
    assert_eq!(hqp.solve(), HqpStatus::HardInfeasible);
    assert_close(hqp.solution(), &[2.0, 4.0], 1e-9);
}

fn equality_residual(level: &Level, x: &DVector<f64>) -> f64 {
    (&level.equality_matrix * x - &level.equality_target).norm()
}

fn inequality_violation(level: &Level, x: &DVector<f64>) -> f64 {
    add_squared_violations(level, x, 0.0).sqrt()
}

#[test]
fn lower_levels_never_change_higher_residuals() {
    // Levels (equality rows, inequality rows) over n = 8; the equality rows
    // add up to more than n, so lower levels conflict with higher ones.
    let n = 8;
    let layout = [(3, 4), (3, 0), (2, 3), (4, 0), (3, 2)];
    for seed in 0..25u64 {
        let mut random = Lcg(seed.wrapping_mul(7919).wrapping_add(17));
        let levels = random_levels(&mut random, n, &layout, 3.0, 0.0);
        let mut previous: Option<DVector<f64>> = None;
        for count in 1..=levels.len() {
            let mut hqp = HierarchicalQp::new(n, levels[..count].to_vec(), HqpSettings::default())
                .expect("valid problem");
            let status = hqp.solve();
            assert!(
                matches!(status, HqpStatus::Solved | HqpStatus::HardInfeasible),
                "seed {seed}, {count} levels: {status:?}"
            );
            let x = hqp.solution().clone();
            if let Some(before) = &previous {
                for level in &levels[..count - 1] {
                    let equality_before = equality_residual(level, before);
                    let equality_after = equality_residual(level, &x);
                    assert!(
                        (equality_before - equality_after).abs() < 1e-6,
                        "seed {seed}, {count} levels, {}: equality residual {equality_before} → {equality_after}",
                        level.name
                    );
                    let violation_before = inequality_violation(level, before);
                    let violation_after = inequality_violation(level, &x);
                    assert!(
                        (violation_before - violation_after).abs() < 1e-6,
                        "seed {seed}, {count} levels, {}: violation {violation_before} → {violation_after}",
                        level.name
                    );
                }
            }
            previous = Some(x);
        }
    }
}

/// How far x is from the lexicographic optimum of equality levels, by an
/// independent computation: with N the null space of the levels above
/// (eigenvectors of (A N)ᵀ(A N) with an eigenvalue below 1e-18 of the
/// largest, i.e. singular values below 1e-9), the largest of each level's
/// projected gradient ‖Nᵀ Aᵀ (A x − b)‖ and of ‖Nᵀ x‖ for what is left
/// (x is the minimum-norm optimum).
fn lexicographic_violation(n: usize, levels: &[Level], x: &DVector<f64>) -> f64 {
    use nalgebra::DMatrix;
    let mut null_space = DMatrix::identity(n, n);
    let mut worst: f64 = 0.0;
    for level in levels {
        let residual = &level.equality_matrix * x - &level.equality_target;
        let gradient: DVector<f64> = null_space.transpose() * level.equality_matrix.transpose() * residual;
        worst = worst.max(gradient.norm());
        let projected = &level.equality_matrix * &null_space;
        let eigen = (projected.transpose() * &projected).symmetric_eigen();
        let largest = eigen.eigenvalues.amax();
        let columns: Vec<DVector<f64>> = (0..eigen.eigenvalues.len())
            .filter(|&j| eigen.eigenvalues[j] <= 1e-18 * largest)
            .map(|j| eigen.eigenvectors.column(j).into_owned())
            .collect();
        if columns.is_empty() {
            return worst;
        }
        null_space = &null_space * DMatrix::from_columns(&columns);
    }
    worst.max((null_space.transpose() * x).norm())
}

/// Random entries in columns `..columns` of rows `rows` of the level's
/// equality matrix, and random targets (row by row, the entries first).
fn fill_random_rows(level: &mut Level, random: &mut Lcg, rows: std::ops::Range<usize>, columns: usize) {
    for row in rows {
        for column in 0..columns {
            level.equality_matrix[(row, column)] = random.symmetric();
        }
        level.equality_target[row] = random.symmetric();
    }
}

/// A robot-like first level over x = (v̇, f): 4 contact rows over v̇ only,
/// 2 dynamics rows over all of x, `lifted` rows fixing single force
/// components; then a 3-row task and a posture with a row per v̇, both over
/// v̇ only (the posture has more rows than the freedom left to it).
fn robot_like_levels(random: &mut Lcg, accelerations: usize, forces: usize, lifted: usize) -> Vec<Level> {
    let n = accelerations + forces;
    let mut first = Level::new("hard", n, 4 + 2 + lifted, 0);
    fill_random_rows(&mut first, random, 0..4, accelerations);
    fill_random_rows(&mut first, random, 4..6, n);
    for k in 0..lifted {
        first.equality_matrix[(6 + k, accelerations + k)] = 1.0;
    }
    let mut levels = vec![first];
    for (name, rows) in [("task", 3), ("posture", accelerations)] {
        let mut level = Level::new(name, n, rows, 0);
        fill_random_rows(&mut level, random, 0..rows, accelerations);
        levels.push(level);
    }
    levels
}

#[test]
fn robot_like_levels_give_the_lexicographic_optimum() {
    // The robot's structure: forces that only the first level's dynamics
    // rows (and the rows of a lifted sole) reach, lower levels over v̇
    // only, the last one rank-deficient in what is left. The cascade's
    // answer must be the lexicographic optimum (every optimality condition
    // within 1e-9), with the lifted forces exactly zero.
    for (seed, lifted) in (0..20u64).zip([0, 0, 3, 5].iter().cycle()) {
        let mut random = Lcg(seed.wrapping_mul(104_729).wrapping_add(3));
        let (accelerations, forces) = (10, 12);
        let levels = robot_like_levels(&mut random, accelerations, forces, *lifted);
        let n = accelerations + forces;
        let mut hqp = HierarchicalQp::new(n, levels.clone(), HqpSettings::default()).expect("valid problem");
        assert_eq!(hqp.solve(), HqpStatus::Solved, "seed {seed}");
        let violation = lexicographic_violation(n, &levels, hqp.solution());
        assert!(violation < 1e-9, "seed {seed}, {lifted} lifted: optimality off by {violation:e}");
        for k in 0..*lifted {
            assert_eq!(hqp.solution()[accelerations + k], 0.0, "seed {seed}: lifted force {k}");
        }
    }
}
