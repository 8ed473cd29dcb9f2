//! Inequality rows on the horizontal CoM acceleration r̈_c that keep the
//! capture point (paper eq. 13–16) or the CoM itself inside a convex polygon.
//!
//! Both builders write one row per polygon edge `i` in the form
//! `nᵢ·r̈_c ≤ uᵢ`, with `nᵢ` the edge's outward unit normal and `uᵢ` in
//! m/s². The caller turns each row into a constraint on the decision
//! variables with r̈_c = J_com,xy v̇ + J̇_com,xy v, i.e.
//! `nᵢᵀ J_com,xy v̇ ≤ uᵢ − nᵢᵀ J̇_com,xy v`. They write into caller-provided
//! slices and never allocate.

use nalgebra::Vector2;

use super::{BalanceError, ConvexPolygon};

/// The gain k_a = 2ω / ((ωΔt + 2) Δt) of the CP task (paper eq. 16), in 1/s².
///
/// It is the inverse of the coefficient of r̈_c in the next-tick capture
/// point r_c + ṙ_c (Δt + 1/ω) + r̈_c (Δt²/2 + Δt/ω) obtained from the
/// second-order predictions (14) and (15). `omega` in 1/s, `dt` (the control
/// period Δt) in s; both should be > 0 (use [`capture_point_bounds`] for a
/// checked version).
pub fn capture_point_gain(omega: f64, dt: f64) -> f64 {
    2.0 * omega / ((omega * dt + 2.0) * dt)
}

/// Next-tick capture point predicted with (14)–(15):
/// ξ⁺ = r_c + ṙ_cΔt + r̈_cΔt²/2 + (ṙ_c + r̈_cΔt)/ω (m). `com` in m,
/// `com_velocity` in m/s, `com_acceleration` in m/s², `omega` in 1/s, `dt` in s.
pub fn next_tick_capture_point(
    com: Vector2<f64>,
    com_velocity: Vector2<f64>,
    com_acceleration: Vector2<f64>,
    omega: f64,
    dt: f64,
) -> Vector2<f64> {
    let (position, velocity) = next_tick_com(com, com_velocity, com_acceleration, dt);
    position + velocity / omega
}

/// Next-tick CoM position and velocity with constant acceleration over one
/// period (paper eq. 14 and 15): `(r_c + ṙ_cΔt + r̈_cΔt²/2, ṙ_c + r̈_cΔt)` in
/// (m, m/s).
pub fn next_tick_com(
    com: Vector2<f64>,
    com_velocity: Vector2<f64>,
    com_acceleration: Vector2<f64>,
    dt: f64,
) -> (Vector2<f64>, Vector2<f64>) {
    (
        com + com_velocity * dt + com_acceleration * (0.5 * dt * dt),
        com_velocity + com_acceleration * dt,
    )
}

fn check_positive(name: &'static str, value: f64) -> Result<(), BalanceError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(BalanceError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

fn check_state(com: Vector2<f64>, com_velocity: Vector2<f64>) -> Result<(), BalanceError> {
    if com.iter().chain(com_velocity.iter()).all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(BalanceError::NonFinite)
    }
}

/// Makes sure both output slices can hold one row per edge.
fn check_outputs(
    polygon: &ConvexPolygon,
    normals_out: &[Vector2<f64>],
    upper_out: &[f64],
) -> Result<usize, BalanceError> {
    let needed = polygon.edge_count();
    let got = normals_out.len().min(upper_out.len());
    if got < needed {
        // Writing only some rows would silently drop balance constraints.
        return Err(BalanceError::OutputTooSmall { needed, got });
    }
    Ok(needed)
}

/// Capture point task rows (paper eq. 13–16 generalised from a box to the
/// half-planes of a convex polygon): for every edge `i`, writes
/// `normals_out[i] = nᵢ` and
/// `upper_out[i] = k_a (dᵢ − nᵢ·r_c − nᵢ·ṙ_c (Δt + 1/ω))` (m/s²), so that
/// `nᵢ·r̈_c ≤ upper_out[i]` for all `i` ⇔ the next-tick capture point
/// [`next_tick_capture_point`] lies in `polygon`.
///
/// `polygon`: the (extended) polygon ξ must stay in, m; `com` (m) and
/// `com_velocity` (m/s): horizontal CoM state; `omega`: LIP eigenfrequency,
/// 1/s; `dt`: control period Δt, s. Returns the number of rows written
/// (= `polygon.edge_count()`).
///
/// # Errors
/// - [`BalanceError::InvalidParameter`] unless `omega` and `dt` are finite
///   and positive;
/// - [`BalanceError::NonFinite`] for a non-finite state;
/// - [`BalanceError::OutputTooSmall`] when either slice is shorter than the
///   edge count (nothing is written then).
pub fn capture_point_bounds(
    polygon: &ConvexPolygon,
    com: Vector2<f64>,
    com_velocity: Vector2<f64>,
    omega: f64,
    dt: f64,
    normals_out: &mut [Vector2<f64>],
    upper_out: &mut [f64],
) -> Result<usize, BalanceError> {
    check_positive("omega", omega)?;
    check_positive("dt", dt)?;
    check_state(com, com_velocity)?;
    let rows = check_outputs(polygon, normals_out, upper_out)?;
    let k_a = capture_point_gain(omega, dt);
    let horizon = dt + 1.0 / omega;
    for i in 0..rows {
        let (n, d) = polygon.half_plane(i);
        normals_out[i] = n;
        upper_out[i] = k_a * (d - n.dot(&com) - n.dot(&com_velocity) * horizon);
    }
    Ok(rows)
}

/// [`capture_point_bounds`] with the capture point closing on each edge at a
/// bounded rate: with the margin `eᵢ = dᵢ − nᵢ·ξ` (m, ξ = r_c + ṙ_c/ω), the
/// rows ask for a next-tick margin `eᵢ⁺ ≥ (1 − λΔt) eᵢ`, λ =
/// `approach_rate` (1/s), a discrete first-order barrier `nᵢ·ξ̇ ≤ λ eᵢ`.
/// Inside the polygon the rows are tighter than (13)–(16) and still keep
/// ξ⁺ inside; outside (eᵢ < 0) they ask ξ to come back at the rate λ
/// instead of within one tick. `approach_rate ≥ 1/Δt` (or +∞) gives
/// [`capture_point_bounds`] exactly.
///
/// # Errors
/// Those of [`capture_point_bounds`], and
/// [`BalanceError::InvalidParameter`] unless `approach_rate > 0` (+∞
/// allowed).
#[allow(clippy::too_many_arguments)]
pub fn capture_point_bounds_approaching(
    polygon: &ConvexPolygon,
    com: Vector2<f64>,
    com_velocity: Vector2<f64>,
    omega: f64,
    dt: f64,
    approach_rate: f64,
    normals_out: &mut [Vector2<f64>],
    upper_out: &mut [f64],
) -> Result<usize, BalanceError> {
    if approach_rate.is_nan() || approach_rate <= 0.0 {
        return Err(BalanceError::InvalidParameter { name: "approach_rate", value: approach_rate, reason: "must be > 0 (+inf allowed)" });
    }
    let rows = capture_point_bounds(polygon, com, com_velocity, omega, dt, normals_out, upper_out)?;
    let keep = (1.0 - approach_rate * dt).max(0.0);
    if keep > 0.0 {
        let k_a = capture_point_gain(omega, dt);
        let xi = com + com_velocity / omega;
        for (i, upper) in upper_out.iter_mut().enumerate().take(rows) {
            let (n, d) = polygon.half_plane(i);
            *upper -= k_a * keep * (d - n.dot(&xi));
        }
    }
    Ok(rows)
}

/// CoM-in-polygon rows: a one-step-predicted, critically damped "wall" on
/// each edge.
///
/// With the slack to edge `i`, `sᵢ = dᵢ − nᵢ·r_c` (m, ≥ 0 inside), and its
/// one-step predictions (14)–(15) `sᵢ⁺ = sᵢ + ṡᵢΔt + s̈ᵢΔt²/2`,
/// `ṡᵢ⁺ = ṡᵢ + s̈ᵢΔt` (where `ṡᵢ = −nᵢ·ṙ_c`, `s̈ᵢ = −nᵢ·r̈_c`), the row asks
///
/// `s̈ᵢ + k_v ṡᵢ⁺ + k_p sᵢ⁺ ≥ 0`,
///
/// i.e. the edge acts as a spring–damper the CoM may approach but is pushed
/// back from, evaluated at the next tick like the CP task. Solved for
/// `nᵢ·r̈_c` this gives the row written here:
///
/// `nᵢ·r̈_c ≤ [k_p (dᵢ − nᵢ·r_c − nᵢ·ṙ_cΔt) − k_v nᵢ·ṙ_c] / (1 + k_vΔt + k_pΔt²/2)`.
///
/// Why this law: in continuous time (Δt → 0) it is `s̈ + k_v ṡ + k_p s ≥ 0`;
/// with `k_v ≥ 2√k_p` the impulse response of that operator is non-negative,
/// so `s(t)` stays above the free critically damped motion and never goes
/// negative when the approach speed satisfies `nᵢ·ṙ_c ≤ √k_p sᵢ` — the CoM
/// brakes before the edge instead of banging into it. For very stiff gains
/// (`k_p → ∞`, `k_v/k_p → 0`) the row tends to "the next-tick CoM stays
/// inside", `nᵢ·(r_c + ṙ_cΔt + r̈_cΔt²/2) ≤ dᵢ`.
///
/// `polygon` in m; `com` (m), `com_velocity` (m/s); `kp` (1/s², > 0) and
/// `kv` (1/s, ≥ 0; use `2√kp` for critical damping); `dt` the control
/// period, s. Returns the number of rows (= `polygon.edge_count()`).
///
/// # Errors
/// As [`capture_point_bounds`], with `kp` > 0 and `kv` ≥ 0 checked.
#[allow(clippy::too_many_arguments)]
pub fn com_position_bounds(
    polygon: &ConvexPolygon,
    com: Vector2<f64>,
    com_velocity: Vector2<f64>,
    kp: f64,
    kv: f64,
    dt: f64,
    normals_out: &mut [Vector2<f64>],
    upper_out: &mut [f64],
) -> Result<usize, BalanceError> {
    check_positive("kp", kp)?;
    if !(kv.is_finite() && kv >= 0.0) {
        return Err(BalanceError::InvalidParameter {
            name: "kv",
            value: kv,
            reason: "must be finite and >= 0",
        });
    }
    check_positive("dt", dt)?;
    check_state(com, com_velocity)?;
    let rows = check_outputs(polygon, normals_out, upper_out)?;
    let scale = 1.0 / (1.0 + kv * dt + 0.5 * kp * dt * dt);
    for i in 0..rows {
        let (n, d) = polygon.half_plane(i);
        let approach_speed = n.dot(&com_velocity);
        normals_out[i] = n;
        upper_out[i] = scale * (kp * (d - n.dot(&com) - approach_speed * dt) - kv * approach_speed);
    }
    Ok(rows)
}
