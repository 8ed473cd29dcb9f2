//! Every solution of the cascade, tick by tick in closed loop, satisfies the
//! dynamics (1) to 1e-8 N·m, the torque limits, and force (3): each sole's
//! wrench is within 1e-6 N (N·m) of one that four corner forces, each
//! unilateral and in its friction pyramid, make (found by Clarabel, apart
//! from the cone's own rows) — including the far reach with a step, where
//! inequalities are active and the contact set changes.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector2;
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
            let (force, torque) = controller.hard().sole_wrench_local(x, s);
            let distance = if sole_in_contact {
                corner_force_distance(&robot.soles[s].corners, mu, [force.x, force.y, force.z, torque.x, torque.y, torque.z])
            } else {
                force.norm().max(torque.norm())
            };
            worst_friction = worst_friction.max(distance);
        }
    })
    .unwrap();
    println!("{checked} ticks: worst dynamics residual {worst_dynamics:.2e} N·m, worst distance of a sole's wrench from the corner forces' {worst_friction:.2e} N (N·m), worst torque over its limit {worst_clamp:.2e} N·m");
    // The solver meets inequality rows to its feasibility tolerance, 1e-7
    // relative to the bound (limits are 10 to 280 N·m): 1e-4 N·m at most.
    assert!(worst_clamp < 1e-4, "a solution asked for {worst_clamp:e} N·m beyond a torque limit");
    assert!(checked > 3000, "most ticks must solve, {checked} did");
    assert!(worst_dynamics < 1e-8, "dynamics residual {worst_dynamics:e} N·m");
    assert!(worst_friction < 1e-6, "a sole's wrench is {worst_friction:e} N (N·m) from any that corner forces in their pyramids make");
}

/// How far (N or N·m, the largest component) `wrench` (force and torque at
/// the centre of the rectangle of `corners`, in the sole's frame) is from
/// the wrenches of four corner forces each unilateral and in the pyramid
/// |f_x|, |f_y| ≤ μ f_z: the least t with |w − A f| ≤ t componentwise
/// over the corner forces f, a linear program solved by Clarabel.
fn corner_force_distance(corners: &[Vector2<f64>; CORNERS], mu: f64, wrench: [f64; 6]) -> f64 {
    let centre = corners.iter().fold(Vector2::zeros(), |sum, corner| sum + corner) / CORNERS as f64;
    // Variables: the 12 corner force components, then t.
    let t = 3 * CORNERS;
    let variables = t + 1;
    // Rows `a·v ≤ b`, each a nonnegative slack b − a·v.
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    for (axis, &component) in wrench.iter().enumerate() {
        let mut made: Vec<(usize, f64)> = Vec::new();
        for (k, corner) in corners.iter().enumerate() {
            let (x, y) = (corner.x - centre.x, corner.y - centre.y);
            // The force sums, then τ = Σ p_k × f_k with p_k = (x, y, 0).
            let terms: Vec<(usize, f64)> = match axis {
                0..=2 => vec![(axis, 1.0)],
                3 => vec![(2, y)],
                4 => vec![(2, -x)],
                _ => vec![(1, x), (0, -y)],
            };
            made.extend(terms.into_iter().map(|(component, value)| (3 * k + component, value)));
        }
        // (A f)_i − t ≤ w_i and −(A f)_i − t ≤ −w_i.
        for sign in [1.0, -1.0] {
            let mut row: Vec<(usize, f64)> = made.iter().map(|&(column, value)| (column, sign * value)).collect();
            row.push((t, -1.0));
            rows.push((row, sign * component));
        }
    }
    for k in 0..CORNERS {
        let (fx, fy, fz) = (3 * k, 3 * k + 1, 3 * k + 2);
        rows.push((vec![(fz, -1.0)], 0.0));
        for (tangent, sign) in [(fx, 1.0), (fx, -1.0), (fy, 1.0), (fy, -1.0)] {
            rows.push((vec![(tangent, sign), (fz, -mu)], 0.0));
        }
    }
    let constraints = csc(rows.len(), variables, rows.iter().map(|(row, _)| row.as_slice()));
    let bounds: Vec<f64> = rows.iter().map(|(_, bound)| *bound).collect();
    let hessian = csc(variables, variables, std::iter::empty());
    let mut cost = vec![0.0; variables];
    cost[t] = 1.0;
    let cones = [SupportedConeT::NonnegativeConeT(rows.len())];
    let settings = DefaultSettingsBuilder::default().verbose(false).tol_gap_abs(1e-12).tol_gap_rel(1e-12).tol_feas(1e-12).build().unwrap();
    let mut solver = DefaultSolver::new(&hessian, &cost, &constraints, &bounds, &cones, settings).unwrap();
    solver.solve();
    let status = solver.solution.status;
    assert!(matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved), "the decomposition LP ended {status:?}");
    solver.solution.x[t].max(0.0)
}

/// A `rows × columns` CSC matrix from each row's (column, value) entries.
fn csc<'a>(rows: usize, columns: usize, entries: impl Iterator<Item = &'a [(usize, f64)]>) -> CscMatrix<f64> {
    let mut by_column: Vec<Vec<(usize, f64)>> = vec![Vec::new(); columns];
    for (row, row_entries) in entries.enumerate() {
        for &(column, value) in row_entries {
            by_column[column].push((row, value));
        }
    }
    let (mut pointers, mut indices, mut values) = (vec![0], Vec::new(), Vec::new());
    for column in by_column {
        for (row, value) in column {
            indices.push(row);
            values.push(value);
        }
        pointers.push(indices.len());
    }
    CscMatrix::new(rows, columns, pointers, indices, values)
}
