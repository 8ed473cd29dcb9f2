//! The largest push the linear inverted pendulum says one step (or a few)
//! can capture, for the robot description's geometry: mass, CoM height,
//! soles, step reach. Prints the numbers the README's bound is derived from.
//!
//! ```text
//! cargo run --release --example capture_bound               # swing 0.2 s
//! cargo run --release --example capture_bound -- 0.25       # another swing time, s
//! ```

use std::error::Error;
use std::sync::Arc;

use stepstack::robot::{Robot, RobotData};
use stepstack::stepping::CaptureModel;

fn main() -> Result<(), Box<dyn Error>> {
    let swing_time: f64 = std::env::args().nth(1).map(|a| a.parse()).transpose()?.unwrap_or(0.2);
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf/hrp2_like.toml");
    let robot = Arc::new(Robot::from_description_file(file)?);
    let mut data = RobotData::new(&robot)?;
    data.update(robot.nominal_qpos.as_slice(), &vec![0.0; robot.model.nv()])?;
    let com = data.com;
    let sole = |s: usize| data.frames[data.sole_frame(s)].position;
    let (right, left) = (sole(0), sole(1));
    let [g_x, g_y, g_z] = robot.model.gravity();
    let gravity = (g_x * g_x + g_y * g_y + g_z * g_z).sqrt();
    let omega = (gravity / (com.z - right.z)).sqrt();
    let reach = &robot.description.stepping;
    let (r, l) = (&robot.description.soles[0], &robot.description.soles[1]);
    let spacing = left.y - right.y;
    // A forward step keeps the feet apart by their spacing: it lands at most
    // √(L² − w²) ahead of the stance sole.
    let advance = (reach.max_step_length.powi(2) - spacing.powi(2)).sqrt();
    println!("{}: mass {:.1} kg, CoM height {:.3} m, ω = {omega:.3} 1/s", robot.description.name, robot.mass, com.z);
    println!("soles at y = {:.3} and {:.3} m (spacing {spacing:.3} m); step length {:.2} m, forward advance {advance:.3} m; swing {swing_time} s\n", right.y, left.y, reach.max_step_length);
    let toe = right.x + r.x_max - com.x;
    let heel = com.x - (right.x + r.x_min);
    let left_edge = left.y + l.y_max - com.y;
    let right_inner = (right.y + r.y_max) - com.y;
    let cases = [
        ("forward (0°)", toe, toe, toe + advance, advance),
        ("backward (180°)", heel, heel, heel + advance, advance),
        // Sideways the push-side foot steps: the ZMP jumps to the other
        // foot's inner edge, and the step lands at most a step length from it.
        ("to the left (90°)", left_edge, right_inner, (right.y - com.y) + reach.max_step_length + l.y_max, 0.0),
        // A crossing step instead (not made by the machine): the far foot
        // crosses in front of the loaded one, whose edge keeps the ZMP,
        // and lands 10 cm past it (a 20° hip adduction).
        ("left, crossing", left_edge, left_edge, (left.y - com.y) + 0.10 + r.y_max, 0.0),
    ];
    println!("{:<18} {:>11} {:>12} {:>13} {:>10} {:>10} {:>10}", "push", "support m", "stance m", "landing m", "0 steps", "1 step", "3 steps");
    for (name, support_edge, stance_edge, landing_edge, step_advance) in cases {
        let model = CaptureModel {
            mass: robot.mass,
            omega,
            push_duration: 0.1,
            support_edge,
            stance_edge,
            landing_edge,
            swing_time,
            step_advance,
            double_support_time: 0.2,
        };
        let bound = |steps| model.largest_capturable(steps, 300.0);
        println!(
            "{name:<18} {support_edge:>11.3} {stance_edge:>12.3} {landing_edge:>13.3} {:>8.1} N·s {:>6.1} N·s {:>6.1} N·s",
            bound(0),
            bound(1),
            bound(3)
        );
    }
    println!("\nthe push taken at the CoM, for 0.1 s, the ZMP at the edge toward the push; no angular momentum (hip strategy)");
    Ok(())
}
