//! Capture point and CoM rows against brute-force next-tick predictions.

use nalgebra::Vector2;
use stepstack::balance::{
    capture_point_bounds, capture_point_bounds_approaching, capture_point_gain, com_position_bounds, next_tick_capture_point,
    next_tick_com, BalanceError, ConvexPolygon, LinearInvertedPendulum, MAX_VERTICES,
};

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// Deterministic uniform numbers in [−0.5, 0.5).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }
}

/// An "extended" hexagon in front of two HRP-2-like feet, m.
fn extended_polygon() -> ConvexPolygon {
    ConvexPolygon::convex_hull(&[
        v(-0.12, -0.19),
        v(0.45, -0.25),
        v(0.55, 0.0),
        v(0.45, 0.25),
        v(-0.12, 0.19),
        v(-0.18, 0.0),
    ])
    .expect("hull")
}

/// k_a for Δt = 1 ms and z_c = 0.81 m: 2ω/((ωΔt+2)Δt) = 3474.057... 1/s² (≈ ω/Δt),
/// checked against the inverse of the r̈ coefficient Δt²/2 + Δt/ω of the
/// next-tick CP to 1e-9 relative.
#[test]
fn gain_for_one_millisecond() {
    let lip = LinearInvertedPendulum::new(9.81, 0.81).expect("lip");
    let dt = 1e-3;
    let k_a = capture_point_gain(lip.omega, dt);
    let direct = 2.0 * lip.omega / ((lip.omega * dt + 2.0) * dt);
    assert_eq!(k_a, direct);
    let coefficient = dt * dt / 2.0 + dt / lip.omega;
    assert!((k_a * coefficient - 1.0).abs() < 1e-12);
    assert!((k_a - 3_474.057_13).abs() < 1e-5, "k_a = {k_a}");
}

/// For random CoM states and accelerations: all rows hold ⇔ the next-tick
/// CP r_c + ṙ_cΔt + r̈_cΔt²/2 + (ṙ_c + r̈_cΔt)/ω lies in the polygon.
/// Samples whose next-tick CP is within 1e-9 m of the boundary are skipped
/// (rounding could decide either way there); both outcomes are required to
/// occur often, so both directions of the equivalence are exercised.
#[test]
fn capture_point_rows_match_brute_force() {
    let poly = extended_polygon();
    let mut rng = Lcg(42);
    let mut normals = [Vector2::zeros(); MAX_VERTICES];
    let mut upper = [0.0; MAX_VERTICES];
    let (mut inside, mut outside) = (0, 0);
    for &(z_c, dt) in &[(0.81, 1e-3), (0.81, 5e-3), (0.6, 2e-3)] {
        let omega = LinearInvertedPendulum::new(9.81, z_c).expect("lip").omega;
        for _ in 0..20_000 {
            let com = v(0.6 * rng.next() + 0.15, 0.5 * rng.next());
            let vel = v(1.0 * rng.next(), 1.0 * rng.next());
            // Accelerations large enough to move ξ⁺ by ~±0.05 m within a tick.
            let scale = 0.1 * capture_point_gain(omega, dt);
            let acc = v(scale * rng.next(), scale * rng.next());
            let rows = capture_point_bounds(&poly, com, vel, omega, dt, &mut normals, &mut upper)
                .expect("rows");
            assert_eq!(rows, poly.edge_count());
            let rows_hold = (0..rows).all(|i| normals[i].dot(&acc) <= upper[i]);
            let xi_next = next_tick_capture_point(com, vel, acc, omega, dt);
            let sd = poly.signed_distance(xi_next);
            if sd.abs() < 1e-9 {
                continue;
            }
            assert_eq!(
                rows_hold,
                sd < 0.0,
                "com {com} vel {vel} acc {acc}: sd {sd}"
            );
            // Row by row: the scaled row value is the edge's signed distance.
            let k_a = capture_point_gain(omega, dt);
            for i in 0..rows {
                let (n, d) = poly.half_plane(i);
                let lhs = (normals[i].dot(&acc) - upper[i]) / k_a;
                assert!((lhs - (n.dot(&xi_next) - d)).abs() < 1e-9);
            }
            if sd < 0.0 {
                inside += 1;
            } else {
                outside += 1;
            }
        }
    }
    assert!(
        inside > 5_000 && outside > 5_000,
        "inside {inside}, outside {outside}"
    );
}

/// CoM rows: all rows hold ⇔ s̈ + k_v ṡ⁺ + k_p s⁺ ≥ 0 on every edge, with
/// s = d − n·r_c and its one-step predictions (brute force, skipping samples
/// within 1e-9 m/s² of equality).
#[test]
fn com_rows_match_brute_force() {
    let poly = extended_polygon();
    let mut rng = Lcg(7);
    let mut normals = [Vector2::zeros(); MAX_VERTICES];
    let mut upper = [0.0; MAX_VERTICES];
    let (kp, dt) = (100.0_f64, 1e-3);
    let kv = 2.0 * kp.sqrt();
    let (mut hold, mut fail) = (0, 0);
    for _ in 0..20_000 {
        let com = v(0.6 * rng.next() + 0.15, 0.4 * rng.next());
        let vel = v(rng.next(), rng.next());
        let acc = v(40.0 * rng.next(), 40.0 * rng.next());
        let rows = com_position_bounds(&poly, com, vel, kp, kv, dt, &mut normals, &mut upper)
            .expect("rows");
        let rows_hold = (0..rows).all(|i| normals[i].dot(&acc) <= upper[i]);
        let (r1, v1) = next_tick_com(com, vel, acc, dt);
        let mut worst = f64::INFINITY;
        for i in 0..rows {
            let (n, d) = poly.half_plane(i);
            let wall = -n.dot(&acc) + kv * (-n.dot(&v1)) + kp * (d - n.dot(&r1));
            worst = worst.min(wall);
        }
        if worst.abs() < 1e-9 {
            continue;
        }
        assert_eq!(rows_hold, worst > 0.0);
        if rows_hold {
            hold += 1;
        } else {
            fail += 1;
        }
    }
    assert!(hold > 2_000 && fail > 2_000, "hold {hold}, fail {fail}");
}

/// Braking: a CoM at 0.5 m/s toward the front edge (0.4 m away), with the
/// most forward acceleration the row allows (a "greedy" task pushing
/// forward), simulated exactly per 1 ms tick for 3 s, never crosses the edge
/// (by more than 1e-12 m) and ends up nearly at rest (< 1 mm/s).
#[test]
fn com_rows_brake_before_the_edge() {
    let poly = ConvexPolygon::from_box(-0.1, 0.4, -0.2, 0.2).expect("box");
    let mut normals = [Vector2::zeros(); MAX_VERTICES];
    let mut upper = [0.0; MAX_VERTICES];
    let (kp, dt) = (20.0, 1e-3);
    let kv = 2.0 * f64::sqrt(kp);
    let (mut r, mut vel) = (v(0.0, 0.0), v(0.5, 0.0));
    for _ in 0..3000 {
        let rows =
            com_position_bounds(&poly, r, vel, kp, kv, dt, &mut normals, &mut upper).expect("rows");
        // Front edge has normal +x; the acceleration is the bound there.
        let front = (0..rows)
            .find(|&i| normals[i].x > 0.99)
            .expect("front edge");
        let acc = v(upper[front] / normals[front].x, 0.0);
        let (r1, v1) = next_tick_com(r, vel, acc, dt);
        r = r1;
        vel = v1;
        assert!(poly.signed_distance(r) <= 1e-12, "crossed: {r}");
    }
    assert!(vel.norm() < 1e-3, "still moving at {vel}");
}

/// Bad parameters and short buffers are errors and write nothing.
#[test]
fn row_errors() {
    let poly = extended_polygon();
    let mut normals = [Vector2::zeros(); 3];
    let mut upper = [7.0; 3];
    assert_eq!(
        capture_point_bounds(
            &poly,
            v(0.0, 0.0),
            v(0.0, 0.0),
            3.48,
            1e-3,
            &mut normals,
            &mut upper
        ),
        Err(BalanceError::OutputTooSmall { needed: 6, got: 3 })
    );
    assert_eq!(upper, [7.0; 3]);
    let mut normals = [Vector2::zeros(); 8];
    let mut upper = [0.0; 8];
    assert!(matches!(
        capture_point_bounds(
            &poly,
            v(0.0, 0.0),
            v(0.0, 0.0),
            0.0,
            1e-3,
            &mut normals,
            &mut upper
        ),
        Err(BalanceError::InvalidParameter { name: "omega", .. })
    ));
    assert!(matches!(
        capture_point_bounds(
            &poly,
            v(0.0, 0.0),
            v(0.0, 0.0),
            3.48,
            -1.0,
            &mut normals,
            &mut upper
        ),
        Err(BalanceError::InvalidParameter { name: "dt", .. })
    ));
    assert_eq!(
        capture_point_bounds(
            &poly,
            v(f64::NAN, 0.0),
            v(0.0, 0.0),
            3.48,
            1e-3,
            &mut normals,
            &mut upper
        ),
        Err(BalanceError::NonFinite)
    );
    assert!(matches!(
        com_position_bounds(
            &poly,
            v(0.0, 0.0),
            v(0.0, 0.0),
            10.0,
            -1.0,
            1e-3,
            &mut normals,
            &mut upper
        ),
        Err(BalanceError::InvalidParameter { name: "kv", .. })
    ));
    // A larger buffer is fine: only edge_count rows are written.
    assert_eq!(
        com_position_bounds(
            &poly,
            v(0.0, 0.0),
            v(0.0, 0.0),
            10.0,
            6.3,
            1e-3,
            &mut normals,
            &mut upper
        ),
        Ok(6)
    );
}

/// With an approach rate λ, each row holds ⇔ the next-tick margin of its
/// edge, d − n·ξ⁺, is at least (1 − λΔt) times the current one (checked row
/// by row on random states inside and outside the polygon, to 1e-9 m);
/// λ ≥ 1/Δt gives the rows of (13)–(16) exactly.
#[test]
fn approaching_rows_keep_a_fraction_of_the_margin() {
    let poly = extended_polygon();
    let mut rng = Lcg(7);
    let mut normals = [Vector2::zeros(); MAX_VERTICES];
    let mut upper = [0.0; MAX_VERTICES];
    let (mut held, mut broken) = (0, 0);
    let (omega, dt) = (LinearInvertedPendulum::new(9.81, 0.81).expect("lip").omega, 1e-3);
    for rate in [omega, 10.0, 100.0] {
        for _ in 0..5_000 {
            let com = v(0.8 * rng.next() + 0.15, 0.7 * rng.next());
            let vel = v(1.0 * rng.next(), 1.0 * rng.next());
            let scale = 0.1 * capture_point_gain(omega, dt);
            let acc = v(scale * rng.next(), scale * rng.next());
            let rows = capture_point_bounds_approaching(&poly, com, vel, omega, dt, rate, &mut normals, &mut upper).expect("rows");
            let xi = com + vel / omega;
            let xi_next = next_tick_capture_point(com, vel, acc, omega, dt);
            for i in 0..rows {
                let (n, d) = poly.half_plane(i);
                let required = (1.0 - rate * dt) * (d - n.dot(&xi));
                let kept = d - n.dot(&xi_next);
                if (kept - required).abs() < 1e-9 {
                    continue;
                }
                let row_holds = normals[i].dot(&acc) <= upper[i];
                assert_eq!(row_holds, kept > required, "rate {rate}, edge {i}: kept {kept}, required {required}");
                if row_holds { held += 1 } else { broken += 1 }
            }
        }
    }
    assert!(held > 1000 && broken > 1000, "both outcomes must occur: {held} held, {broken} broken");

    let (com, vel) = (v(0.3, 0.1), v(0.4, -0.2));
    let mut paper = [0.0; MAX_VERTICES];
    capture_point_bounds(&poly, com, vel, omega, dt, &mut normals, &mut paper).expect("rows");
    for rate in [1.0 / dt, f64::INFINITY] {
        capture_point_bounds_approaching(&poly, com, vel, omega, dt, rate, &mut normals, &mut upper).expect("rows");
        assert_eq!(&upper[..poly.edge_count()], &paper[..poly.edge_count()]);
    }
    for rate in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            capture_point_bounds_approaching(&poly, com, vel, omega, dt, rate, &mut normals, &mut upper),
            Err(BalanceError::InvalidParameter { .. })
        ));
    }
}
