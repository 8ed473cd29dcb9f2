//! The one-screen summary printed at the end of a run.

use std::fmt::Write;

use crate::app::experiment::ExperimentReport;
use crate::robot::Robot;
use crate::plant::RunEnd;
use crate::app::scenario::ReachSettings;

fn at(time: Option<f64>) -> String {
    time.map(|t| format!("{t:.3} s")).unwrap_or_else(|| "-".into())
}

/// The outcome, the timeline and the files written, as text.
pub fn reach_summary(robot: &Robot, settings: &ReachSettings, experiment: &ExperimentReport) -> String {
    let r = &experiment.report;
    let mut s = String::new();
    let _ = writeln!(s, "stepstack reach: {} on MuJoCo {}, mode {}, {} hand", robot.description.name, crate::sim::mujoco_version(), settings.mode.name(), settings.hand);
    let _ = writeln!(s, "ball at ({:.3}, {:.3}, {:.3}) m", r.ball.x, r.ball.y, r.ball.z);
    let stood = match &r.end {
        RunEnd::Completed => format!("stood the whole {:.2} s", r.time),
        end => end.to_string(),
    };
    let reached = if r.closest_hand_distance < 0.02 { "reached the ball" } else { "missed the ball" };
    let _ = writeln!(s, "outcome: {stood}; {reached} (closest {:.1} mm, final {:.1} mm)", r.closest_hand_distance * 1e3, r.final_hand_distance * 1e3);
    let _ = writeln!(s, "timeline:");
    let _ = writeln!(s, "  capture point leaves the support polygon  {}", at(r.timeline.capture_point_left_support));
    for (k, t) in r.timeline.lift_offs.iter().enumerate() {
        let _ = writeln!(s, "  step {} lift-off                          {}", k + 1, at(Some(*t)));
        if let Some(td) = r.timeline.touchdowns.get(k) {
            let _ = writeln!(s, "  step {} touchdown                         {}", k + 1, at(Some(*td)));
        }
    }
    let _ = writeln!(s, "  hand within 2 cm of the ball              {}", at(r.timeline.hand_within_2cm));
    let _ = writeln!(
        s,
        "final: |ξ − r_c| = {:.1} mm, CoM speed {:.1} mm/s{}",
        r.final_capture_point_offset * 1e3,
        r.final_com_speed * 1e3,
        r.worst_capture_point_excursion.map(|e| format!(", worst CP excursion outside its polygon {:.1} mm", e * 1e3)).unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "controller: median tick {:.0} µs, {} fallback ticks; wall time {:.1} s{}",
        experiment.median_tick.as_secs_f64() * 1e6,
        r.fallback_ticks,
        experiment.wall_time.as_secs_f64(),
        experiment.render_time_per_frame.map(|t| format!(", {} frames at {:.0} ms each", experiment.frames, t.as_secs_f64() * 1e3)).unwrap_or_default()
    );
    let _ = writeln!(s, "files:");
    for f in &experiment.files {
        let _ = writeln!(s, "  {}", f.display());
    }
    s
}
