//! Per-tick records of a run, and their CSV form.

use std::io::Write;
use std::path::Path;

use nalgebra::{Vector2, Vector3};

use crate::controller::TickOutcome;
use crate::hqp::LevelStatus;
use crate::app::scenario::TickView;
use crate::stepping::StepPhase;

/// One logged control tick.
#[derive(Clone, Debug)]
pub struct LogRow {
    /// s.
    pub time: f64,
    /// m.
    pub com: Vector3<f64>,
    /// m/s.
    pub com_velocity: Vector3<f64>,
    /// m.
    pub capture_point: Vector2<f64>,
    /// Bounding box of the support polygon (min, max), m.
    pub support_bounds: (Vector2<f64>, Vector2<f64>),
    /// Bounding box of the extended polygon (min, max), m.
    pub extended_bounds: (Vector2<f64>, Vector2<f64>),
    /// Sole frame origins, m.
    pub soles: [Vector3<f64>; 2],
    /// Front edge (largest x of the corners) of each sole, m.
    pub sole_front: [f64; 2],
    /// Sole corners (world xy), m, 4 per sole.
    pub sole_corners: [[Vector2<f64>; 4]; 2],
    pub in_contact: [bool; 2],
    pub phase: StepPhase,
    /// Hand to ball, m.
    pub hand_error: f64,
    /// m.
    pub hand: Vector3<f64>,
    pub outcome: TickOutcome,
    /// Status of each HQP level (hard first).
    pub level_status: Vec<LevelStatus>,
    /// External force on the robot (a push), world x and y, N.
    pub push_force: Vector2<f64>,
    /// Whole controller tick, s.
    pub tick_time: f64,
    /// HQP solve alone, s.
    pub solve_time: f64,
}

impl LogRow {
    /// Records the tick a scenario observer sees.
    pub fn from_view(view: &TickView) -> LogRow {
        let controller = view.controller;
        let balance = controller.balance();
        let corners = &controller.hard().corner_positions;
        let mut sole_corners = [[Vector2::zeros(); 4]; 2];
        let mut sole_front = [f64::NEG_INFINITY; 2];
        for s in 0..2 {
            for c in 0..4 {
                sole_corners[s][c] = corners[4 * s + c].xy();
                sole_front[s] = sole_front[s].max(corners[4 * s + c].x);
            }
        }
        let timings = controller.timings();
        LogRow {
            time: view.time,
            com: balance.com,
            com_velocity: balance.com_velocity,
            capture_point: balance.capture_point,
            support_bounds: balance.support_polygon.bounds(),
            extended_bounds: balance.extended_polygon.bounds(),
            soles: balance.sole_positions,
            sole_front,
            sole_corners,
            in_contact: balance.in_contact,
            phase: balance.phase,
            hand_error: (view.hand_position - view.ball).norm(),
            hand: view.hand_position,
            outcome: controller.outcome(),
            level_status: controller.hqp().reports().iter().map(|r| r.status).collect(),
            push_force: view.push_force.xy(),
            tick_time: timings.total.as_secs_f64(),
            solve_time: timings.solve.as_secs_f64(),
        }
    }
}

fn phase_name(phase: StepPhase) -> (&'static str, i64) {
    match phase {
        StepPhase::DoubleSupport => ("double-support", -1),
        StepPhase::Lifting { swing, .. } => ("lifting", swing as i64),
        StepPhase::Landing { swing, .. } => ("landing", swing as i64),
    }
}

fn outcome_name(outcome: TickOutcome) -> String {
    match outcome {
        TickOutcome::Solved => "solved".into(),
        TickOutcome::Inaccurate => "inaccurate".into(),
        TickOutcome::Degraded { level } => format!("degraded-level{level}"),
        TickOutcome::HardRelaxed { .. } => "hard-relaxed".into(),
        TickOutcome::Fallback(status) => format!("fallback-{status:?}").to_lowercase(),
        TickOutcome::NonFiniteState => "non-finite-state".into(),
    }
}

/// Writes rows as CSV with a header naming every column and its unit.
/// `level_names` labels the per-level status columns.
pub fn write_csv(path: &Path, rows: &[LogRow], level_names: &[String]) -> std::io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut out = std::io::BufWriter::new(file);
    let mut header = vec![
        "time_s", "com_x_m", "com_y_m", "com_z_m", "com_vx_m_per_s", "com_vy_m_per_s", "com_vz_m_per_s", "cp_x_m", "cp_y_m",
        "support_x_min_m", "support_x_max_m", "support_y_min_m", "support_y_max_m", "extended_x_min_m", "extended_x_max_m",
        "extended_y_min_m", "extended_y_max_m", "sole0_x_m", "sole0_y_m", "sole0_z_m", "sole1_x_m", "sole1_y_m", "sole1_z_m",
        "sole0_front_x_m", "sole1_front_x_m", "sole0_contact", "sole1_contact", "step_phase", "swing_sole", "hand_x_m",
        "hand_y_m", "hand_z_m", "hand_error_m", "push_force_x_N", "push_force_y_N", "outcome", "tick_time_us", "solve_time_us",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    header.extend(level_names.iter().enumerate().map(|(k, name)| format!("level{k}_{name}_status")));
    writeln!(out, "{}", header.join(","))?;
    for r in rows {
        let (phase, swing) = phase_name(r.phase);
        let numbers = [
            r.time, r.com.x, r.com.y, r.com.z, r.com_velocity.x, r.com_velocity.y, r.com_velocity.z, r.capture_point.x,
            r.capture_point.y, r.support_bounds.0.x, r.support_bounds.1.x, r.support_bounds.0.y, r.support_bounds.1.y,
            r.extended_bounds.0.x, r.extended_bounds.1.x, r.extended_bounds.0.y, r.extended_bounds.1.y, r.soles[0].x,
            r.soles[0].y, r.soles[0].z, r.soles[1].x, r.soles[1].y, r.soles[1].z, r.sole_front[0], r.sole_front[1],
        ];
        let mut fields: Vec<String> = numbers.iter().map(|v| format!("{v:.6}")).collect();
        fields.push(u8::from(r.in_contact[0]).to_string());
        fields.push(u8::from(r.in_contact[1]).to_string());
        fields.push(phase.to_string());
        fields.push(swing.to_string());
        for v in [r.hand.x, r.hand.y, r.hand.z, r.hand_error] {
            fields.push(format!("{v:.6}"));
        }
        for v in [r.push_force.x, r.push_force.y] {
            fields.push(format!("{v:.3}"));
        }
        fields.push(outcome_name(r.outcome));
        fields.push(format!("{:.1}", r.tick_time * 1e6));
        fields.push(format!("{:.1}", r.solve_time * 1e6));
        for k in 0..level_names.len() {
            fields.push(r.level_status.get(k).map(|s| format!("{s:?}").to_lowercase()).unwrap_or_default());
        }
        writeln!(out, "{}", fields.join(","))?;
    }
    out.flush()
}
