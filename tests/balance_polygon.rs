//! Convex polygons: hull, queries, offsets, errors.

use nalgebra::Vector2;
use stepstack::balance::{BalanceError, ConvexPolygon, MAX_HULL_POINTS};

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// HRP-2-like sole rectangle in the sole frame (right foot: x −0.100..0.130,
/// y −0.075 outer .. +0.056 inner; the left foot mirrors y), placed with its
/// sole frame at `origin`.
fn sole_corners(origin: Vector2<f64>, right: bool) -> [Vector2<f64>; 4] {
    let (y_lo, y_hi) = if right {
        (-0.075, 0.056)
    } else {
        (-0.056, 0.075)
    };
    [
        origin + v(-0.100, y_lo),
        origin + v(0.130, y_lo),
        origin + v(0.130, y_hi),
        origin + v(-0.100, y_hi),
    ]
}

fn shoelace(p: &[Vector2<f64>]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| p[i].x * p[(i + 1) % n].y - p[(i + 1) % n].x * p[i].y)
        .sum::<f64>()
        / 2.0
}

fn double_support(left_forward: f64) -> ConvexPolygon {
    let mut pts = [Vector2::zeros(); 8];
    pts[..4].copy_from_slice(&sole_corners(v(0.0, -0.095), true));
    pts[4..].copy_from_slice(&sole_corners(v(left_forward, 0.095), false));
    ConvexPolygon::convex_hull(&pts).expect("valid hull")
}

/// Feet side by side 0.19 m apart: the hull is the 0.230 m × 0.340 m box
/// (4 vertices, 0.0782 m²). Areas to 1e-12 m² (rounding).
#[test]
fn hull_of_two_feet_side_by_side() {
    let hull = double_support(0.0);
    assert_eq!(hull.edge_count(), 4);
    assert!(
        (hull.area() - 0.230 * 0.340).abs() < 1e-12,
        "area {}",
        hull.area()
    );
    let b = ConvexPolygon::from_box(-0.100, 0.130, -0.170, 0.170).expect("box");
    for (a, b) in hull.vertices().iter().zip(b.vertices()) {
        assert!((a - b).amax() < 1e-12, "{a} vs {b}");
    }
    // Centroid of the box: (0.015, 0).
    assert!((hull.centroid() - v(0.015, 0.0)).amax() < 1e-12);
    let (lo, hi) = hull.bounds();
    assert!((lo - v(-0.1, -0.17)).amax() < 1e-15 && (hi - v(0.13, 0.17)).amax() < 1e-15);
}

/// Left foot 0.20 m ahead: a hexagon whose vertices are the six outer
/// corners, area by the shoelace formula on those corners, to 1e-12 m².
#[test]
fn hull_of_two_feet_one_ahead() {
    let hull = double_support(0.20);
    assert_eq!(hull.edge_count(), 6);
    let expected = [
        v(-0.100, -0.170),
        v(0.130, -0.170),
        v(0.330, 0.039),
        v(0.330, 0.170),
        v(0.100, 0.170),
        v(-0.100, -0.039),
    ];
    for (a, b) in hull.vertices().iter().zip(expected.iter()) {
        assert!((a - b).amax() < 1e-12, "{a} vs {b}");
    }
    assert!((hull.area() - shoelace(&expected)).abs() < 1e-12);
    // Every input corner is inside or on the hull (1e-12 m).
    for p in sole_corners(v(0.0, -0.095), true)
        .iter()
        .chain(sole_corners(v(0.2, 0.095), false).iter())
    {
        assert!(hull.signed_distance(*p) <= 1e-12);
    }
}

/// Known points against the 0.23 × 0.34 m box: distances are exact (1e-12 m).
#[test]
fn contains_signed_distance_nearest_point() {
    let b = ConvexPolygon::from_box(-0.100, 0.130, -0.170, 0.170).expect("box");
    // Inside: 0.03 m from the front edge (closest), so −0.03.
    let p = v(0.100, 0.0);
    assert!((b.signed_distance(p) - (-0.030)).abs() < 1e-12);
    assert!(b.contains(p, 0.0) && b.contains(p, 0.029) && !b.contains(p, 0.031));
    assert_eq!(b.nearest_point(p), p);
    // Outside in front by 0.05 m: projection on the front edge.
    let q = v(0.180, 0.05);
    assert!((b.signed_distance(q) - 0.05).abs() < 1e-12);
    assert!(!b.contains(q, 0.0) && b.contains(q, -0.051));
    assert!((b.nearest_point(q) - v(0.130, 0.05)).amax() < 1e-12);
    // Outside past a corner: nearest point is the corner; the signed
    // distance is the larger edge-line distance (0.04 m), below the true
    // Euclidean distance 0.05 m.
    let r = v(0.130 + 0.03, 0.170 + 0.04);
    assert!((b.nearest_point(r) - v(0.130, 0.170)).amax() < 1e-12);
    assert!((b.signed_distance(r) - 0.04).abs() < 1e-12);
    assert!(((r - b.nearest_point(r)).norm() - 0.05).abs() < 1e-12);
    // On the boundary.
    assert!(b.signed_distance(v(-0.1, 0.0)).abs() < 1e-12);
}

/// half_plane(i): unit outward normals, inside ⇔ n·p ≤ d for all edges.
#[test]
fn half_planes_describe_the_polygon() {
    let hull = double_support(0.20);
    for i in 0..hull.edge_count() {
        let (n, d) = hull.half_plane(i);
        assert!((n.norm() - 1.0).abs() < 1e-15);
        // Both endpoints of edge i lie on its line (1e-15 m).
        let a = hull.vertices()[i];
        let b = hull.vertices()[(i + 1) % hull.edge_count()];
        assert!((n.dot(&a) - d).abs() < 1e-15 && (n.dot(&b) - d).abs() < 1e-15);
        // Outward: the centroid is on the inside.
        assert!(n.dot(&hull.centroid()) < d);
    }
    assert_eq!(hull.normals().len(), hull.edge_count());
    assert_eq!(hull.offsets().len(), hull.edge_count());
}

/// expanded(m) moves every edge line by exactly m along its normal (1e-12 m),
/// keeps the normals, and shrinking too far is an error.
#[test]
fn expanded_moves_edges_by_margin() {
    let hull = double_support(0.20);
    for margin in [0.05, 0.01, -0.01] {
        let e = hull.expanded(margin).expect("valid offset");
        assert_eq!(e.edge_count(), hull.edge_count());
        for i in 0..hull.edge_count() {
            let (n0, d0) = hull.half_plane(i);
            let (n1, d1) = e.half_plane(i);
            assert!((n0 - n1).amax() < 1e-12, "normal changed on edge {i}");
            assert!(
                (d1 - d0 - margin).abs() < 1e-12,
                "edge {i} moved by {} not {margin}",
                d1 - d0
            );
            // A point of the old edge moved by margin along n lies on the new edge.
            let mid = (hull.vertices()[i] + hull.vertices()[(i + 1) % hull.edge_count()]) * 0.5;
            assert!(e.signed_distance(mid + n0 * margin).abs() < 1e-12);
        }
    }
    // The box expanded by 0.02 is the box 0.02 larger on every side.
    let b = ConvexPolygon::from_box(-0.1, 0.13, -0.17, 0.17).expect("box");
    let big = b.expanded(0.02).expect("valid");
    let expect = ConvexPolygon::from_box(-0.12, 0.15, -0.19, 0.19).expect("box");
    for (a, c) in big.vertices().iter().zip(expect.vertices()) {
        assert!((a - c).amax() < 1e-12);
    }
    // Shrinking the 0.23 m wide box by 0.2 m makes its edges flip.
    assert_eq!(b.expanded(-0.2), Err(BalanceError::DegeneratePolygon));
    assert_eq!(b.expanded(f64::NAN), Err(BalanceError::NonFinite));
}

/// translated(o) moves vertices and half-planes consistently (1e-15 m).
#[test]
fn translated_polygon() {
    let hull = double_support(0.20);
    let o = v(0.3, -0.2);
    let t = hull.translated(o);
    for i in 0..hull.edge_count() {
        assert!((t.vertices()[i] - hull.vertices()[i] - o).amax() < 1e-15);
        let p = hull.centroid() + v(0.05, 0.01);
        assert!((t.signed_distance(p + o) - hull.signed_distance(p)).abs() < 1e-14);
    }
}

/// The hull of the four corners of a box equals from_box, vertex for vertex.
#[test]
fn hull_of_box_corners_equals_from_box() {
    let pts = [
        v(0.2, 0.1),
        v(-0.1, 0.1),
        v(0.2, -0.3),
        v(-0.1, -0.3),
        v(0.05, 0.0),
    ];
    let hull = ConvexPolygon::convex_hull(&pts).expect("hull");
    let b = ConvexPolygon::from_box(-0.1, 0.2, -0.3, 0.1).expect("box");
    assert_eq!(hull, b);
}

/// Random point clouds: the hull holds every point (1e-12 m), its vertices
/// are input points, and it is strictly convex and counter-clockwise.
#[test]
fn hull_of_random_points() {
    let mut seed = 0x1234_5678_9abc_def0_u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    };
    for _ in 0..200 {
        let mut pts = [Vector2::zeros(); 12];
        for p in pts.iter_mut() {
            *p = v(rnd(), rnd());
        }
        let hull = ConvexPolygon::convex_hull(&pts).expect("hull");
        assert!(hull.area() > 0.0);
        for p in &pts {
            assert!(hull.signed_distance(*p) <= 1e-12);
        }
        for q in hull.vertices() {
            assert!(pts.iter().any(|p| p == q));
        }
        let n = hull.edge_count();
        for i in 0..n {
            let a = hull.vertices()[i];
            let b = hull.vertices()[(i + 1) % n];
            let c = hull.vertices()[(i + 2) % n];
            assert!((b - a).perp(&(c - b)) > 0.0);
        }
    }
}

/// Degenerate inputs are errors, never panics.
#[test]
fn degenerate_inputs_are_errors() {
    use BalanceError::*;
    assert_eq!(ConvexPolygon::convex_hull(&[]), Err(DegeneratePolygon));
    assert_eq!(
        ConvexPolygon::convex_hull(&[v(0.0, 0.0), v(1.0, 0.0)]),
        Err(DegeneratePolygon)
    );
    // Collinear points, duplicates.
    assert_eq!(
        ConvexPolygon::convex_hull(&[v(0.0, 0.0), v(0.1, 0.1), v(0.2, 0.2), v(0.3, 0.3)]),
        Err(DegeneratePolygon)
    );
    assert_eq!(
        ConvexPolygon::convex_hull(&[v(0.1, 0.1); 5]),
        Err(DegeneratePolygon)
    );
    assert_eq!(
        ConvexPolygon::convex_hull(&[v(0.0, 0.0), v(1.0, 0.0), v(f64::NAN, 1.0)]),
        Err(NonFinite)
    );
    let many = [v(0.0, 0.0); MAX_HULL_POINTS + 1];
    assert!(matches!(
        ConvexPolygon::convex_hull(&many),
        Err(TooManyPoints { .. })
    ));
    // 20 points on a circle: more hull vertices than the capacity.
    let mut circle = [Vector2::zeros(); 20];
    for (k, p) in circle.iter_mut().enumerate() {
        let a = k as f64 * std::f64::consts::TAU / 20.0;
        *p = v(a.cos(), a.sin());
    }
    assert!(matches!(
        ConvexPolygon::convex_hull(&circle),
        Err(TooManyVertices { .. })
    ));
    assert_eq!(
        ConvexPolygon::from_box(0.1, 0.1, 0.0, 1.0),
        Err(DegeneratePolygon)
    );
    assert_eq!(
        ConvexPolygon::from_box(0.2, 0.1, 0.0, 1.0),
        Err(DegeneratePolygon)
    );
    assert_eq!(
        ConvexPolygon::from_box(0.0, f64::INFINITY, 0.0, 1.0),
        Err(NonFinite)
    );
    // Clockwise or non-convex vertex loops.
    assert_eq!(
        ConvexPolygon::from_ccw_vertices(&[v(0.0, 0.0), v(0.0, 1.0), v(1.0, 1.0), v(1.0, 0.0)]),
        Err(NotConvex)
    );
    assert_eq!(
        ConvexPolygon::from_ccw_vertices(&[v(0.0, 0.0), v(1.0, 0.0), v(0.2, 0.2), v(0.0, 1.0)]),
        Err(NotConvex)
    );
}

#[test]
fn intersection_of_overlapping_boxes_is_their_common_box() {
    let a = ConvexPolygon::from_box(0.0, 2.0, 0.0, 1.0).unwrap();
    let b = ConvexPolygon::from_box(1.0, 3.0, -1.0, 0.5).unwrap();
    let both = a.intersection(&b).unwrap();
    let (lo, hi) = both.bounds();
    assert!((lo - Vector2::new(1.0, 0.0)).norm() < 1e-12 && (hi - Vector2::new(2.0, 0.5)).norm() < 1e-12, "{lo} {hi}");
    assert_eq!(both.edge_count(), 4);
    assert!((both.area() - 0.5).abs() < 1e-12);
    // Order does not matter, and a polygon inside another is its own
    // intersection with it.
    assert!((b.intersection(&a).unwrap().area() - 0.5).abs() < 1e-12);
    let inner = ConvexPolygon::from_box(0.5, 1.5, 0.25, 0.75).unwrap();
    assert!((a.intersection(&inner).unwrap().area() - inner.area()).abs() < 1e-12);
}

#[test]
fn intersection_of_a_triangle_and_a_box_cuts_the_corner() {
    // The triangle (0,0), (2,0), (0,2) clipped by x ≤ 1: a quadrilateral of
    // area 2 − 0.5 = 1.5.
    let triangle = ConvexPolygon::convex_hull(&[Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0), Vector2::new(0.0, 2.0)]).unwrap();
    let band = ConvexPolygon::from_box(-1.0, 1.0, -1.0, 3.0).unwrap();
    let cut = triangle.intersection(&band).unwrap();
    assert_eq!(cut.edge_count(), 4);
    assert!((cut.area() - 1.5).abs() < 1e-12);
}

#[test]
fn disjoint_polygons_have_no_intersection() {
    let a = ConvexPolygon::from_box(0.0, 1.0, 0.0, 1.0).unwrap();
    let b = ConvexPolygon::from_box(2.0, 3.0, 0.0, 1.0).unwrap();
    assert!(matches!(a.intersection(&b), Err(BalanceError::DegeneratePolygon)));
}
