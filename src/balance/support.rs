//! The support regions a tick's balance tasks are given: each sole's
//! footprint, the support polygon of the soles in contact (and that polygon
//! shrunk by a margin), the extended polygon a step can reach, the landing
//! polygon while a foot swings, and the settling after a touchdown.

use nalgebra::{Vector2, Vector3};

use super::{BalanceError, ConvexPolygon, MAX_HULL_POINTS};
use crate::constraints::{CORNERS, SOLES};
use crate::stepping::CapturePointHold;

/// Half the side of the square around the middle of the feet that ξ is
/// brought into when the robot recentres, m.
pub(crate) const CENTRE_HALF_SIDE: f64 = 0.005;

/// How far the extended polygon reaches past the support polygon's corners
/// (forward, backward and to each side, in world axes), m; or, with
/// `landing`, the extended polygon is where a step can land, set each tick
/// of double support by [`SupportRegions::set_landing_reach`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReach {
    pub forward: f64,
    pub backward: f64,
    pub lateral: f64,
    pub landing: bool,
}

/// When a robot that stepped counts as at rest again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettleRule {
    /// CoM speed below which it is at rest, m/s.
    pub speed: f64,
    /// Shortest settling after a touchdown, s.
    pub time: f64,
}

/// The regions, refilled every tick from the sole corners (world, m, four
/// per sole, sole-major) and the contact set. Holds no heap data.
#[derive(Clone, Debug)]
pub struct SupportRegions {
    reach: StepReach,
    margin: f64,
    settle: SettleRule,
    sole_polygons: [ConvexPolygon; SOLES],
    support: ConvexPolygon,
    task_support: ConvexPolygon,
    extended: ConvexPolygon,
    /// While a sole swings: the stance sole together with the footprint of
    /// every place the swing sole may land, clipped to the extended polygon
    /// (ξ must not go where no step can follow it).
    landing: Option<ConvexPolygon>,
    /// Since the last touchdown, until the CoM has come to rest, s.
    settling_since: Option<f64>,
    /// While the robot returns to its nominal stance: where ξ is held.
    hold: Option<ConvexPolygon>,
}

impl SupportRegions {
    /// Regions for both soles in contact at `corners`; `margin` (m) shrinks
    /// the support polygon the balance tasks see.
    ///
    /// # Errors
    /// A sole's corners or the feet together span no polygon (the error of
    /// [`ConvexPolygon::convex_hull`]).
    pub fn new(
        reach: StepReach,
        margin: f64,
        settle: SettleRule,
        corners: &[Vector3<f64>; SOLES * CORNERS],
    ) -> Result<SupportRegions, BalanceError> {
        let footprint = |s: usize| -> [Vector2<f64>; CORNERS] { std::array::from_fn(|c| corners[s * CORNERS + c].xy()) };
        let sole_polygons = [ConvexPolygon::convex_hull(&footprint(0))?, ConvexPolygon::convex_hull(&footprint(1))?];
        let all: [Vector2<f64>; SOLES * CORNERS] = std::array::from_fn(|k| corners[k].xy());
        let support = ConvexPolygon::convex_hull(&all)?;
        let mut regions = SupportRegions {
            reach,
            margin,
            settle,
            sole_polygons,
            support,
            task_support: support,
            extended: support,
            landing: None,
            settling_since: None,
            hold: None,
        };
        regions.update(corners, [true; SOLES]);
        Ok(regions)
    }

    /// Refills the footprints and the support polygon; the extended polygon
    /// follows the stance only in double support, and stays as it was during
    /// a step, so the CP bound does not jump. A degenerate hull keeps the
    /// previous polygon.
    pub fn update(&mut self, corners: &[Vector3<f64>; SOLES * CORNERS], in_contact: [bool; SOLES]) {
        for (s, polygon) in self.sole_polygons.iter_mut().enumerate() {
            let footprint: [Vector2<f64>; CORNERS] = std::array::from_fn(|c| corners[s * CORNERS + c].xy());
            if let Ok(hull) = ConvexPolygon::convex_hull(&footprint) {
                *polygon = hull;
            }
        }
        let mut points = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut count = 0;
        for s in (0..SOLES).filter(|&s| in_contact[s]) {
            for corner in &corners[s * CORNERS..(s + 1) * CORNERS] {
                points[count] = corner.xy();
                count += 1;
            }
        }
        if let Ok(polygon) = ConvexPolygon::convex_hull(&points[..count]) {
            self.task_support = polygon.expanded(-self.margin).unwrap_or(polygon);
            self.support = polygon;
        }
        if in_contact == [true; SOLES] && !self.reach.landing {
            self.extended = self.grown(corners).unwrap_or(self.extended);
        }
    }

    /// With a landing reach, in double support: the extended polygon becomes
    /// the hull of the support polygon and, for each sole, its footprint
    /// moved to every vertex of `regions[sole]` (where its frame origin may
    /// land around the other sole; `origins[sole]` is where it is now,
    /// world, m). Otherwise, or for a degenerate hull, nothing changes.
    pub fn set_landing_reach(&mut self, regions: [&[Vector2<f64>]; SOLES], corners: &[Vector3<f64>; SOLES * CORNERS], origins: [Vector2<f64>; SOLES]) {
        if !self.reach.landing {
            return;
        }
        let mut points = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut count = 0;
        for swing in 0..SOLES {
            let Some(reachable) = self.reachable(swing, regions[swing], corners, origins[swing]) else { return };
            for vertex in reachable.vertices() {
                let Some(slot) = points.get_mut(count) else { return };
                *slot = *vertex;
                count += 1;
            }
        }
        if let Ok(polygon) = ConvexPolygon::convex_hull(&points[..count]) {
            self.extended = polygon;
        }
    }

    /// Hull of every corner moved by the step reach in each of its four
    /// diagonal directions.
    fn grown(&self, corners: &[Vector3<f64>; SOLES * CORNERS]) -> Option<ConvexPolygon> {
        let StepReach { forward, backward, lateral, .. } = self.reach;
        let offsets = [
            Vector2::new(forward, lateral),
            Vector2::new(forward, -lateral),
            Vector2::new(-backward, lateral),
            Vector2::new(-backward, -lateral),
        ];
        let mut grown = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut k = 0;
        for corner in corners {
            for offset in offsets {
                grown[k] = corner.xy() + offset;
                k += 1;
            }
        }
        ConvexPolygon::convex_hull(&grown[..k]).ok()
    }

    /// The contact set changed at `time` (s): a touchdown (both soles in
    /// contact) starts the settling, a lift-off ends it; the regions are
    /// refilled for the new contact set.
    pub fn contacts_changed(&mut self, time: f64, corners: &[Vector3<f64>; SOLES * CORNERS], in_contact: [bool; SOLES]) {
        // After a touchdown ξ lies in the new support polygon; it is held
        // there until the CoM has come to rest (Section IV-C: "the CoM is
        // ensured to be able to come to a full stop").
        self.settling_since = if in_contact == [true; SOLES] { Some(time) } else { None };
        self.update(corners, in_contact);
    }

    /// Ends the settling once the CoM is slower than the rule's speed
    /// (`com_speed`, horizontal, m/s) and the rule's time has passed.
    pub fn update_settling(&mut self, time: f64, com_speed: f64) {
        if let Some(since) = self.settling_since {
            if com_speed < self.settle.speed && time - since >= self.settle.time {
                self.settling_since = None;
            }
        }
    }

    /// Sets the landing polygon for a step of sole `swing`: the hull of the
    /// stance sole's corners and the swing sole's footprint moved to every
    /// vertex of `region` (where its frame origin may land, world, m),
    /// clipped to the extended polygon. `None` (no step, or a degenerate
    /// hull) leaves the extended polygon in force.
    pub fn set_landing(&mut self, step: Option<(usize, &[Vector2<f64>])>, corners: &[Vector3<f64>; SOLES * CORNERS], swing_origin: Vector2<f64>) {
        self.landing = step.and_then(|(swing, region)| self.landing_polygon(swing, region, corners, swing_origin));
    }

    fn landing_polygon(
        &self,
        swing: usize,
        region: &[Vector2<f64>],
        corners: &[Vector3<f64>; SOLES * CORNERS],
        swing_origin: Vector2<f64>,
    ) -> Option<ConvexPolygon> {
        self.reachable(swing, region, corners, swing_origin)?.intersection(&self.extended).ok()
    }

    /// Hull of the stance sole's corners and the swing sole's footprint moved
    /// to every vertex of `region`.
    fn reachable(&self, swing: usize, region: &[Vector2<f64>], corners: &[Vector3<f64>; SOLES * CORNERS], swing_origin: Vector2<f64>) -> Option<ConvexPolygon> {
        let stance = 1 - swing;
        let mut points = [Vector2::zeros(); MAX_HULL_POINTS];
        let mut count = 0;
        for corner in &corners[stance * CORNERS..(stance + 1) * CORNERS] {
            points[count] = corner.xy();
            count += 1;
        }
        for vertex in region {
            for corner in &corners[swing * CORNERS..(swing + 1) * CORNERS] {
                *points.get_mut(count)? = vertex + (corner.xy() - swing_origin);
                count += 1;
            }
        }
        ConvexPolygon::convex_hull(&points[..count]).ok()
    }

    /// Holds ξ over a sole (its footprint shrunk by the margin) or between
    /// the feet (a square of half side `CENTRE_HALF_SIDE`, 5 mm, around the middle
    /// of the two footprints), or releases it (`None`). A degenerate
    /// polygon releases it.
    pub fn set_hold(&mut self, hold: Option<CapturePointHold>) {
        self.hold = hold.and_then(|hold| match hold {
            CapturePointHold::Sole(s) => {
                let sole = self.sole_polygons.get(s)?;
                sole.expanded(-self.margin).ok()
            }
            CapturePointHold::Centre => {
                let c = 0.5 * (self.sole_polygons[0].centroid() + self.sole_polygons[1].centroid());
                let h = CENTRE_HALF_SIDE;
                ConvexPolygon::from_box(c.x - h, c.x + h, c.y - h, c.y + h).ok()
            }
        });
    }

    /// The polygon balance tasks asking for the extended polygon get: the
    /// hold while the robot recentres, the shrunk support polygon while
    /// settling, the landing polygon while a foot swings, otherwise the
    /// extended polygon.
    pub fn for_extended_tasks(&self) -> &ConvexPolygon {
        if let Some(hold) = &self.hold {
            return hold;
        }
        if self.settling_since.is_some() {
            &self.task_support
        } else {
            self.landing.as_ref().unwrap_or(&self.extended)
        }
    }

    /// Convex hull of the soles in contact, world, m.
    pub fn support(&self) -> &ConvexPolygon {
        &self.support
    }

    /// The support polygon shrunk by the margin: what the balance tasks use.
    pub fn task_support(&self) -> &ConvexPolygon {
        &self.task_support
    }

    /// The region a step can reach, or while a foot swings, where it can land.
    pub fn extended(&self) -> &ConvexPolygon {
        self.landing.as_ref().unwrap_or(&self.extended)
    }

    /// Each sole's own footprint (in contact or not), world, m.
    pub fn sole_polygons(&self) -> &[ConvexPolygon; SOLES] {
        &self.sole_polygons
    }

    /// After a touchdown, until the CoM has come to rest.
    pub fn settling(&self) -> bool {
        self.settling_since.is_some()
    }
}
