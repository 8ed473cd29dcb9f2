//! What a tick reports: its outcome, its timings and the balance state.

use std::time::{Duration, Instant};

use nalgebra::{Vector2, Vector3};

use crate::balance::{ConvexPolygon, SupportRegions};
use crate::hqp::HqpStatus;
use crate::stepping::StepPhase;

/// What happened in one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TickOutcome {
    /// The cascade solved; τ realises it.
    Solved,
    /// Solved, but some level was only solved inaccurately.
    Inaccurate,
    /// The hard level and the levels above `level` solved; `level` (an HQP
    /// level index, 1 = first task level) failed numerically and was skipped,
    /// so τ still meets every hard constraint.
    Degraded { level: usize },
    /// The hard level could not be met exactly, but its least-squares slack
    /// (`slack`, mixed units of its rows) is within `hard.max_hard_slack`:
    /// τ realises that compromise.
    HardRelaxed { slack: f64 },
    /// The hard level could not be met, or the solver failed: τ is the fallback.
    Fallback(HqpStatus),
    /// The measurement held a NaN or an infinity: τ is the fallback.
    NonFiniteState,
}

impl TickOutcome {
    /// τ realises a solution of the hard level (exactly, or within its
    /// allowed slack), not the fallback.
    pub fn is_solved(self) -> bool {
        !matches!(self, TickOutcome::Fallback(_) | TickOutcome::NonFiniteState)
    }
}

/// Time spent in each part of the last tick.
#[derive(Clone, Copy, Debug, Default)]
pub struct TickTimings {
    pub model_update: Duration,
    pub rows: Duration,
    pub solve: Duration,
    pub torque_recovery: Duration,
    pub total: Duration,
}

/// Marks the ends of a tick's parts.
pub(super) struct TickClock {
    start: Instant,
    model: Instant,
    rows: Instant,
    solve: Instant,
}

impl TickClock {
    pub(super) fn start() -> TickClock {
        let now = Instant::now();
        TickClock { start: now, model: now, rows: now, solve: now }
    }
    pub(super) fn model_done(&mut self) {
        self.model = Instant::now();
    }
    pub(super) fn rows_done(&mut self) {
        self.rows = Instant::now();
    }
    pub(super) fn solve_done(&mut self) {
        self.solve = Instant::now();
    }
    pub(super) fn finish(&self) -> TickTimings {
        let end = Instant::now();
        TickTimings {
            model_update: self.model - self.start,
            rows: self.rows - self.model,
            solve: self.solve - self.rows,
            torque_recovery: end - self.solve,
            total: end - self.start,
        }
    }
}

/// The controller's view of balance after a tick, for logs, plots and hosts.
#[derive(Clone, Debug)]
pub struct BalanceState {
    /// Whole-robot CoM, world, m.
    pub com: Vector3<f64>,
    /// CoM velocity, m/s.
    pub com_velocity: Vector3<f64>,
    /// ξ = r_c + ṙ_c/ω (horizontal), m.
    pub capture_point: Vector2<f64>,
    /// LIP frequency ω = √(g / z_c), 1/s, z_c over the stance soles.
    pub omega: f64,
    pub support_polygon: ConvexPolygon,
    /// The support polygon shrunk by the margin: what the balance tasks use.
    pub task_support_polygon: ConvexPolygon,
    /// The region a step can reach; while a foot swings, where it can land.
    pub extended_polygon: ConvexPolygon,
    /// After a touchdown, until the CoM has come to rest: tasks given the
    /// extended polygon then use the support polygon.
    pub settling: bool,
    pub in_contact: [bool; 2],
    pub phase: StepPhase,
    /// Sole frame origins, m.
    pub sole_positions: [Vector3<f64>; 2],
    /// Sole normal forces measured by the sensors, N.
    pub sole_forces: [f64; 2],
}

impl BalanceState {
    pub(super) fn new(regions: &SupportRegions) -> BalanceState {
        BalanceState {
            com: Vector3::zeros(),
            com_velocity: Vector3::zeros(),
            capture_point: Vector2::zeros(),
            omega: 0.0,
            support_polygon: *regions.support(),
            task_support_polygon: *regions.task_support(),
            extended_polygon: *regions.extended(),
            settling: false,
            in_contact: [true; 2],
            phase: StepPhase::DoubleSupport,
            sole_positions: [Vector3::zeros(); 2],
            sole_forces: [0.0; 2],
        }
    }

    /// The polygon the capture point's task was given this tick, when the
    /// task asked for `polygon`.
    pub fn capture_point_polygon(&self, polygon: crate::tasks::PolygonChoice) -> &ConvexPolygon {
        match polygon {
            crate::tasks::PolygonChoice::Support => &self.task_support_polygon,
            crate::tasks::PolygonChoice::Extended if self.settling => &self.task_support_polygon,
            crate::tasks::PolygonChoice::Extended => &self.extended_polygon,
        }
    }
}
