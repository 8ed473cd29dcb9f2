//! What the linear inverted pendulum says a step can capture: the largest
//! push (impulse) after which one step, or a few, brings the capture point
//! inside the new support (Koolen et al., IJRR 2012, in one dimension along
//! the push).
//!
//! Along the push, with ξ = c + ċ/ω and the ZMP r held at the edge of the
//! support toward the push: ξ̇ = ω (ξ − r) + F/(m ω) while the force F acts
//! (the push is taken to act at the CoM). In double support r is the support
//! polygon's edge; ξ leaves it at lift-off and r moves to the stance sole's
//! edge; the step lands `swing_time` later with its far edge `landing_edge`
//! ahead. It captures when ξ is then no further than that edge. A next step
//! starts `double_support_time` after a touchdown that did not capture, with
//! r at the new stance sole's edge, and lands a step length ahead again.

/// The geometry and timing of a push and the steps that answer it, along
/// the push's direction; distances from the CoM's rest position, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureModel {
    /// Robot mass, kg.
    pub mass: f64,
    /// LIP frequency √(g / z_c), 1/s.
    pub omega: f64,
    /// Duration of the push (a constant force), s.
    pub push_duration: f64,
    /// The support polygon's edge toward the push (where the ZMP is held in
    /// double support), m.
    pub support_edge: f64,
    /// The stance sole's edge toward the push once the other foot lifts, m:
    /// the support edge for a push forward (the toes are side by side),
    /// behind it for a push to the side (the stance foot is the far one).
    pub stance_edge: f64,
    /// The far edge of the first step's footprint at its longest, m.
    pub landing_edge: f64,
    /// Lift-off to touchdown, s.
    pub swing_time: f64,
    /// Each later step lands this much further along the push, m.
    pub step_advance: f64,
    /// Double support before a later step lifts off, s.
    pub double_support_time: f64,
}

/// ξ after `t` s with the ZMP at `r` and the push's share of ξ̇, `f` (m/s):
/// the closed form of ξ̇ = ω (ξ − r) + f.
fn advance(xi: f64, r: f64, f: f64, omega: f64, t: f64) -> f64 {
    (xi - r + f / omega) * (omega * t).exp() + r - f / omega
}

/// Time for ξ to reach `target` from `xi` with the ZMP at `r` and push
/// share `f`, if it gets there (diverging away from r).
fn time_to(xi: f64, target: f64, r: f64, f: f64, omega: f64) -> Option<f64> {
    let (from, to) = (xi - r + f / omega, target - r + f / omega);
    (from > 0.0 && to >= from).then(|| (to / from).ln() / omega)
}

/// ξ's history through the segments of constant ZMP and force, up to `end`.
struct Run<'a> {
    model: &'a CaptureModel,
    time: f64,
    xi: f64,
    /// ξ̇'s share from the push, m/s, while it acts.
    push: f64,
}

impl Run<'_> {
    /// Advances to time `end` with the ZMP at `r`.
    fn until(&mut self, end: f64, r: f64) {
        let omega = self.model.omega;
        let tau = self.model.push_duration;
        if self.time < tau && end > tau {
            self.xi = advance(self.xi, r, self.push, omega, tau - self.time);
            self.time = tau;
        }
        let f = if self.time < tau { self.push } else { 0.0 };
        self.xi = advance(self.xi, r, f, omega, end - self.time);
        self.time = end;
    }
}

impl CaptureModel {
    /// Touchdowns needed to capture a push of `impulse` N·s, up to `steps`:
    /// `Some(0)` when the ZMP at the support's edge holds ξ in the support,
    /// `None` when `steps` steps do not capture it.
    pub fn steps_to_capture(&self, impulse: f64, steps: usize) -> Option<usize> {
        let omega = self.omega;
        let mut run = Run { model: self, time: 0.0, xi: 0.0, push: impulse / (self.push_duration * self.mass * omega) };
        // Double support until ξ leaves the support (during the push, or not at all).
        let lift = time_to(0.0, self.support_edge, self.support_edge, run.push, omega).filter(|&t| t <= self.push_duration);
        let Some(lift) = lift else {
            run.until(self.push_duration, self.support_edge);
            return (run.xi <= self.support_edge).then_some(0);
        };
        run.until(lift, self.support_edge);
        let (mut stance, mut landing) = (self.stance_edge, self.landing_edge);
        for step in 1..=steps {
            run.until(run.time + self.swing_time, stance);
            if run.xi <= landing {
                return Some(step);
            }
            // The step fell short: the new stance sole's edge holds the ZMP
            // through the double support, and the next step lands further.
            stance = landing;
            landing += self.step_advance;
            run.until(run.time + self.double_support_time, stance);
        }
        None
    }

    /// The largest impulse (N·s) that `steps` steps capture, to 0.01 N·s
    /// (bisection up to `ceiling`).
    pub fn largest_capturable(&self, steps: usize, ceiling: f64) -> f64 {
        let (mut low, mut high) = (0.0, ceiling);
        if self.steps_to_capture(high, steps).is_some() {
            return high;
        }
        while high - low > 0.01 {
            let middle = 0.5 * (low + high);
            if self.steps_to_capture(middle, steps).is_some() {
                low = middle;
            } else {
                high = middle;
            }
        }
        low
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forward() -> CaptureModel {
        CaptureModel {
            mass: 58.0,
            omega: (9.81f64 / 0.811).sqrt(),
            push_duration: 0.1,
            support_edge: 0.1215,
            stance_edge: 0.1215,
            landing_edge: 0.1215 + 0.352,
            swing_time: 0.2,
            step_advance: 0.352,
            double_support_time: 0.2,
        }
    }

    /// ξ̇ = ω (ξ − r) + f integrated by small Euler steps, the ZMP and the
    /// steps as in `steps_to_capture`.
    fn integrated(model: &CaptureModel, impulse: f64) -> Option<usize> {
        let dt = 1e-6;
        let f = impulse / (model.push_duration * model.mass * model.omega);
        let (mut t, mut xi) = (0.0, 0.0);
        let mut lift = None;
        while t < model.push_duration + 3.0 {
            let push = if t < model.push_duration { f } else { 0.0 };
            match lift {
                None => {
                    if xi > model.support_edge {
                        lift = Some(t);
                    } else if t >= model.push_duration && xi <= model.support_edge {
                        return Some(0);
                    }
                    xi += dt * (model.omega * (xi - model.support_edge) + push);
                }
                Some(lifted) => {
                    if t - lifted >= model.swing_time {
                        return (xi <= model.landing_edge).then_some(1);
                    }
                    xi += dt * (model.omega * (xi - model.stance_edge) + push);
                }
            }
            t += dt;
        }
        None
    }

    #[test]
    fn the_closed_form_matches_a_fine_integration() {
        let model = forward();
        for impulse in [10.0, 20.0, 40.0, 55.0, 60.0, 70.0] {
            assert_eq!(model.steps_to_capture(impulse, 1), integrated(&model, impulse), "{impulse} N·s");
        }
        let bound = model.largest_capturable(1, 200.0);
        assert_eq!(integrated(&model, bound - 0.05), Some(1));
        assert_eq!(integrated(&model, bound + 0.05), None);
    }

    #[test]
    fn more_steps_capture_more_and_no_step_captures_least() {
        let model = forward();
        let (none, one, three) = (model.largest_capturable(0, 200.0), model.largest_capturable(1, 200.0), model.largest_capturable(3, 200.0));
        assert!(none < one && one < three, "{none} {one} {three}");
    }
}
