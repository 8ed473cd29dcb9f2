//! Fixed-capacity convex polygons (support polygons, extended CP polygons).
//!
//! A polygon stores its counter-clockwise vertices together with the
//! half-plane form of every edge, so that the per-tick queries
//! ([`ConvexPolygon::signed_distance`], the task rows) need no square roots
//! and no allocation.

use nalgebra::Vector2;

use super::BalanceError;

/// Maximum number of vertices of a [`ConvexPolygon`]. Two rectangular soles
/// give at most 8; 16 leaves room for rounded or extended polygons.
pub const MAX_VERTICES: usize = 16;

/// Maximum number of input points to [`ConvexPolygon::convex_hull`] (the
/// corners of four rectangles, or a sampled outline).
pub const MAX_HULL_POINTS: usize = 32;

/// Relative tolerance on cross products (scaled by the squared extent of the
/// points): turns flatter than this count as collinear, so nearly collinear
/// points do not create edges whose normal is dominated by rounding error.
const COLLINEAR_TOLERANCE: f64 = 1e-10;

/// z-component of (a − o) × (b − o): > 0 for a counter-clockwise turn.
fn cross(o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// A convex polygon with at most [`MAX_VERTICES`] counter-clockwise vertices
/// (metres), stored without heap allocation.
///
/// Edge `i` goes from vertex `i` to vertex `(i + 1) % n`; its half-plane is
/// `nᵢ·p ≤ dᵢ` with `nᵢ` the outward unit normal. Every constructor
/// guarantees at least 3 vertices, strictly convex turns and finite values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvexPolygon {
    vertices: [Vector2<f64>; MAX_VERTICES],
    normals: [Vector2<f64>; MAX_VERTICES],
    offsets: [f64; MAX_VERTICES],
    len: usize,
}

impl ConvexPolygon {
    /// Convex hull of `points` (metres) by Andrew's monotone chain, using only
    /// fixed arrays. Collinear and duplicate points are dropped, so the
    /// result has strictly convex corners, counter-clockwise, starting at the
    /// point with the smallest `x` (then smallest `y`).
    ///
    /// # Errors
    /// - [`BalanceError::TooManyPoints`] for more than [`MAX_HULL_POINTS`] points;
    /// - [`BalanceError::NonFinite`] if any coordinate is NaN or infinite;
    /// - [`BalanceError::DegeneratePolygon`] for fewer than 3 non-collinear points;
    /// - [`BalanceError::TooManyVertices`] if the hull has more than [`MAX_VERTICES`] corners.
    pub fn convex_hull(points: &[Vector2<f64>]) -> Result<Self, BalanceError> {
        let n = points.len();
        if n > MAX_HULL_POINTS {
            return Err(BalanceError::TooManyPoints {
                count: n,
                max: MAX_HULL_POINTS,
            });
        }
        if points.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(BalanceError::NonFinite);
        }
        if n < 3 {
            return Err(BalanceError::DegeneratePolygon);
        }
        let mut sorted = [Vector2::zeros(); MAX_HULL_POINTS];
        sorted[..n].copy_from_slice(points);
        let sorted = &mut sorted[..n];
        // In-place unstable sort: no allocation (a stable sort may allocate).
        sorted.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));

        let (lo, hi) = bounds_of(sorted);
        let extent = (hi - lo).amax();
        if extent <= 0.0 {
            return Err(BalanceError::DegeneratePolygon);
        }
        let eps = COLLINEAR_TOLERANCE * extent * extent;

        // The chain never holds more than n + 1 points.
        let mut hull = [Vector2::zeros(); MAX_HULL_POINTS + 1];
        let mut k = 0usize;
        for &p in sorted.iter() {
            while k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= eps {
                k -= 1;
            }
            hull[k] = p;
            k += 1;
        }
        let lower_len = k + 1;
        for &p in sorted.iter().rev().skip(1) {
            while k >= lower_len && cross(hull[k - 2], hull[k - 1], p) <= eps {
                k -= 1;
            }
            hull[k] = p;
            k += 1;
        }
        // The last point repeats the first.
        let count = k.saturating_sub(1);
        if count < 3 {
            return Err(BalanceError::DegeneratePolygon);
        }
        if count > MAX_VERTICES {
            return Err(BalanceError::TooManyVertices {
                count,
                max: MAX_VERTICES,
            });
        }
        Self::from_ccw_vertices(&hull[..count])
    }

    /// Polygon from vertices already in counter-clockwise order (metres).
    ///
    /// # Errors
    /// [`BalanceError::NotConvex`] unless every corner turns strictly left
    /// (a tolerance relative to the polygon's extent applies) and the loop
    /// winds once; also the errors of [`ConvexPolygon::convex_hull`] for
    /// sizes and non-finite values.
    pub fn from_ccw_vertices(vertices: &[Vector2<f64>]) -> Result<Self, BalanceError> {
        let n = vertices.len();
        if n < 3 {
            return Err(BalanceError::DegeneratePolygon);
        }
        if n > MAX_VERTICES {
            return Err(BalanceError::TooManyVertices {
                count: n,
                max: MAX_VERTICES,
            });
        }
        if vertices
            .iter()
            .any(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(BalanceError::NonFinite);
        }
        let (lo, hi) = bounds_of(vertices);
        let extent = (hi - lo).amax();
        if extent <= 0.0 {
            return Err(BalanceError::DegeneratePolygon);
        }
        let eps = COLLINEAR_TOLERANCE * extent * extent;
        // Strict left turns at every corner, and a total turning of exactly
        // one revolution (twice the area positive and the edge angles summing
        // to 2π) rule out star-shaped self-intersecting loops.
        let mut angle_sum = 0.0;
        for i in 0..n {
            let a = vertices[(i + n - 1) % n];
            let b = vertices[i];
            let c = vertices[(i + 1) % n];
            if cross(a, b, c) <= eps {
                return Err(BalanceError::NotConvex);
            }
            let e0 = b - a;
            let e1 = c - b;
            angle_sum += (e0.x * e1.y - e0.y * e1.x).atan2(e0.dot(&e1));
        }
        if (angle_sum - std::f64::consts::TAU).abs() > 1e-6 {
            return Err(BalanceError::NotConvex);
        }
        let mut poly = Self {
            vertices: [Vector2::zeros(); MAX_VERTICES],
            normals: [Vector2::zeros(); MAX_VERTICES],
            offsets: [0.0; MAX_VERTICES],
            len: n,
        };
        poly.vertices[..n].copy_from_slice(vertices);
        poly.refresh_half_planes();
        Ok(poly)
    }

    /// Axis-aligned box `[x_min, x_max] × [y_min, y_max]` (metres), vertices
    /// counter-clockwise from `(x_min, y_min)` (the same order as
    /// [`ConvexPolygon::convex_hull`] of its corners).
    ///
    /// # Errors
    /// [`BalanceError::NonFinite`] or [`BalanceError::DegeneratePolygon`]
    /// unless `x_min < x_max` and `y_min < y_max`, all finite.
    pub fn from_box(x_min: f64, x_max: f64, y_min: f64, y_max: f64) -> Result<Self, BalanceError> {
        if !(x_min.is_finite() && x_max.is_finite() && y_min.is_finite() && y_max.is_finite()) {
            return Err(BalanceError::NonFinite);
        }
        if !(x_min < x_max && y_min < y_max) {
            return Err(BalanceError::DegeneratePolygon);
        }
        Self::from_ccw_vertices(&[
            Vector2::new(x_min, y_min),
            Vector2::new(x_max, y_min),
            Vector2::new(x_max, y_max),
            Vector2::new(x_min, y_max),
        ])
    }

    /// Recomputes the outward unit normals and offsets from the vertices.
    /// Constructors guarantee non-zero edges, so the division is safe.
    fn refresh_half_planes(&mut self) {
        let n = self.len;
        for i in 0..n {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            let e = b - a;
            // For a counter-clockwise loop the outside is on the right of
            // each edge: rotate the edge by −90°.
            let normal = Vector2::new(e.y, -e.x) / e.norm();
            self.normals[i] = normal;
            self.offsets[i] = normal.dot(&a);
        }
    }

    /// The counter-clockwise vertices, metres (3 to [`MAX_VERTICES`]).
    pub fn vertices(&self) -> &[Vector2<f64>] {
        &self.vertices[..self.len]
    }

    /// Number of edges (= number of vertices).
    pub fn edge_count(&self) -> usize {
        self.len
    }

    /// Half-plane of edge `i` (from vertex `i` to vertex `i + 1`): returns
    /// `(nᵢ, dᵢ)` with `nᵢ` the outward unit normal and `dᵢ` (m) such that a
    /// point `p` is inside the polygon ⇔ `nᵢ·p ≤ dᵢ` for every edge.
    ///
    /// # Panics
    /// If `i >= self.edge_count()`, like slice indexing.
    pub fn half_plane(&self, i: usize) -> (Vector2<f64>, f64) {
        assert!(
            i < self.len,
            "edge index {i} out of range (edge count {})",
            self.len
        );
        (self.normals[i], self.offsets[i])
    }

    /// Outward unit normals of all edges, in edge order (see
    /// [`ConvexPolygon::half_plane`]).
    pub fn normals(&self) -> &[Vector2<f64>] {
        &self.normals[..self.len]
    }

    /// Offsets `dᵢ` (m) of all edges, in edge order (see
    /// [`ConvexPolygon::half_plane`]).
    pub fn offsets(&self) -> &[f64] {
        &self.offsets[..self.len]
    }

    /// Signed distance-like measure, metres: `max_i (nᵢ·p − dᵢ)`.
    ///
    /// Negative inside, zero on the boundary, positive outside. Inside a
    /// convex polygon it is exactly minus the Euclidean distance to the
    /// boundary. Outside it is the distance to the farthest-violated edge
    /// *line*, which never exceeds the true distance and can underestimate it
    /// near corners (use [`ConvexPolygon::nearest_point`] for the exact
    /// outside distance). It is the quantity the half-plane rows see.
    pub fn signed_distance(&self, p: Vector2<f64>) -> f64 {
        let mut worst = f64::NEG_INFINITY;
        for i in 0..self.len {
            worst = worst.max(self.normals[i].dot(&p) - self.offsets[i]);
        }
        worst
    }

    /// True when `p` is inside with at least `margin` metres to every edge
    /// line (`signed_distance(p) ≤ −margin`). A negative margin accepts
    /// points up to `|margin|` outside.
    pub fn contains(&self, p: Vector2<f64>, margin: f64) -> bool {
        self.signed_distance(p) <= -margin
    }

    /// Axis-aligned bounds `(min, max)` of the vertices, metres.
    pub fn bounds(&self) -> (Vector2<f64>, Vector2<f64>) {
        bounds_of(self.vertices())
    }

    /// Area, m² (> 0 for the counter-clockwise vertices).
    pub fn area(&self) -> f64 {
        let v = self.vertices();
        let n = v.len();
        let mut twice = 0.0;
        for i in 0..n {
            let a = v[i];
            let b = v[(i + 1) % n];
            twice += a.x * b.y - b.x * a.y;
        }
        0.5 * twice
    }

    /// Area centroid, metres (the centre of a uniform plate of this shape,
    /// not the vertex average).
    pub fn centroid(&self) -> Vector2<f64> {
        let v = self.vertices();
        let n = v.len();
        // Shoelace relative to the first vertex to limit cancellation when
        // the polygon is far from the origin.
        let o = v[0];
        let mut twice_area = 0.0;
        let mut acc = Vector2::zeros();
        for i in 0..n {
            let a = v[i] - o;
            let b = v[(i + 1) % n] - o;
            let c = a.x * b.y - b.x * a.y;
            twice_area += c;
            acc += (a + b) * c;
        }
        o + acc / (3.0 * twice_area)
    }

    /// Nearest point of the (closed) polygon to `p`, metres: `p` itself when
    /// inside or on the boundary, otherwise its projection on the closest
    /// edge segment.
    pub fn nearest_point(&self, p: Vector2<f64>) -> Vector2<f64> {
        if self.signed_distance(p) <= 0.0 {
            return p;
        }
        let v = self.vertices();
        let n = v.len();
        let mut best = v[0];
        let mut best_d2 = f64::INFINITY;
        for i in 0..n {
            let a = v[i];
            let e = v[(i + 1) % n] - a;
            let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
            let q = a + e * t;
            let d2 = (p - q).norm_squared();
            if d2 < best_d2 {
                best_d2 = d2;
                best = q;
            }
        }
        best
    }

    /// The same polygon moved by `offset` (metres).
    pub fn translated(&self, offset: Vector2<f64>) -> Self {
        let mut out = *self;
        for i in 0..self.len {
            out.vertices[i] += offset;
            out.offsets[i] += self.normals[i].dot(&offset);
        }
        out
    }

    /// The intersection of two convex polygons (Sutherland–Hodgman, fixed
    /// arrays, no allocation).
    ///
    /// # Errors
    /// [`BalanceError::DegeneratePolygon`] when they do not overlap (or only
    /// touch); [`BalanceError::TooManyVertices`] if the intersection has more
    /// than [`MAX_VERTICES`] corners.
    pub fn intersection(&self, other: &ConvexPolygon) -> Result<Self, BalanceError> {
        let mut current = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut next = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut len = self.len;
        current[..len].copy_from_slice(self.vertices());
        for edge in 0..other.len {
            let (n, d) = other.half_plane(edge);
            let mut out = 0;
            for i in 0..len {
                let a = current[i];
                let b = current[(i + 1) % len];
                let (da, db) = (n.dot(&a) - d, n.dot(&b) - d);
                if da <= 0.0 {
                    if out == MAX_HULL_POINTS {
                        return Err(BalanceError::TooManyVertices { count: out + 1, max: MAX_VERTICES });
                    }
                    next[out] = a;
                    out += 1;
                }
                if (da < 0.0) != (db < 0.0) && da != db {
                    if out == MAX_HULL_POINTS {
                        return Err(BalanceError::TooManyVertices { count: out + 1, max: MAX_VERTICES });
                    }
                    next[out] = a + (b - a) * (da / (da - db));
                    out += 1;
                }
            }
            if out < 3 {
                return Err(BalanceError::DegeneratePolygon);
            }
            current[..out].copy_from_slice(&next[..out]);
            len = out;
        }
        // The hull drops the duplicate and collinear points clipping leaves.
        ConvexPolygon::convex_hull(&current[..len])
    }

    /// Every edge moved outward along its normal by `margin` metres (inward
    /// for a negative margin); the vertices are recomputed as intersections
    /// of adjacent edge lines, so normals are unchanged and every offset
    /// grows by exactly `margin`. Corners stay sharp (this is a Minkowski
    /// sum with a polygon, not with a disk).
    ///
    /// # Errors
    /// [`BalanceError::NonFinite`] for a non-finite margin;
    /// [`BalanceError::DegeneratePolygon`] when shrinking would make an edge
    /// vanish or reverse (the polygon would lose an edge or become empty).
    pub fn expanded(&self, margin: f64) -> Result<Self, BalanceError> {
        if !margin.is_finite() {
            return Err(BalanceError::NonFinite);
        }
        let n = self.len;
        let mut out = *self;
        for i in 0..n {
            out.offsets[i] = self.offsets[i] + margin;
        }
        for i in 0..n {
            // Vertex i is shared by edge i − 1 and edge i.
            let prev = (i + n - 1) % n;
            let (na, da) = (self.normals[prev], out.offsets[prev]);
            let (nb, db) = (self.normals[i], out.offsets[i]);
            let det = na.x * nb.y - na.y * nb.x;
            // Strictly convex corners have det > 0 (normals turn left).
            if det <= 0.0 {
                return Err(BalanceError::DegeneratePolygon);
            }
            out.vertices[i] =
                Vector2::new((da * nb.y - db * na.y) / det, (na.x * db - nb.x * da) / det);
        }
        for i in 0..n {
            let old = self.vertices[(i + 1) % n] - self.vertices[i];
            let new = out.vertices[(i + 1) % n] - out.vertices[i];
            // An edge that shrank to nothing or flipped direction means the
            // offset polygon is no longer described by these n edges.
            if new.dot(&old) <= COLLINEAR_TOLERANCE * old.norm_squared() {
                return Err(BalanceError::DegeneratePolygon);
            }
        }
        if out
            .vertices()
            .iter()
            .any(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(BalanceError::NonFinite);
        }
        Ok(out)
    }
}

/// Axis-aligned bounds of a non-empty point set.
fn bounds_of(points: &[Vector2<f64>]) -> (Vector2<f64>, Vector2<f64>) {
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}
