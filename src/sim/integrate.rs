//! One-step position and speed updates. Both never reverse a vehicle.

use serde::{Deserialize, Serialize};

/// Which update rule advances the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum UpdateRule {
    /// Eq. 15-16: `x += v dt + a dt^2/2`, `v += a dt`, with exact stopping
    /// inside the step when the speed would turn negative.
    #[default]
    Ballistic,
    /// SUMO's default: `v' = max(0, v + a dt)`, `x += v' dt`.
    Euler,
}

/// Ballistic step (docs/model.md, "Update rule"). Returns `(x', v')`.
#[inline(always)]
pub fn ballistic(x: f64, v: f64, a: f64, dt: f64) -> (f64, f64) {
    ballistic_to(x, v, a, v + a * dt, dt)
}

/// [`ballistic`] given the unclamped new speed `v1 = v + a dt` (computed
/// once where a caller needs it too, as the safety test does).
#[inline(always)]
pub fn ballistic_to(x: f64, v: f64, a: f64, v1: f64, dt: f64) -> (f64, f64) {
    if v1 < 0.0 {
        // stops within the step after travelling v^2 / (2|a|); a < 0 here
        (x - v * v / (2.0 * a), 0.0)
    } else {
        (x + v * dt + 0.5 * a * dt * dt, v1)
    }
}

/// SUMO's Euler step with the new speed (docs/sumo.md, "SUMO's IDM step").
#[inline(always)]
pub fn euler(x: f64, v: f64, a: f64, dt: f64) -> (f64, f64) {
    euler_to(x, v + a * dt, dt)
}

/// [`euler`] given the unclamped new speed `v + a dt`.
#[inline(always)]
pub fn euler_to(x: f64, v1: f64, dt: f64) -> (f64, f64) {
    let v1 = v1.max(0.0);
    (x + v1 * dt, v1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ballistic_braking_stops_at_exact_distance() {
        // v^2/(2b) whatever the step, also when the stop falls inside a step
        for (v0, b, dt) in [(20.0, 3.0, 0.1), (13.7, 2.3, 0.25), (1.0, 9.0, 1.0)] {
            let (mut x, mut v) = (0.0, v0);
            for _ in 0..10_000 {
                let (x1, v1) = ballistic(x, v, -b, dt);
                x = x1;
                v = v1;
            }
            let exact = v0 * v0 / (2.0 * b);
            assert_eq!(v, 0.0);
            assert!((x - exact).abs() < 1e-9, "{x} vs {exact}");
        }
    }

    #[test]
    fn euler_never_reverses() {
        let (x, v) = euler(5.0, 1.0, -100.0, 0.1);
        assert_eq!((x, v), (5.0, 0.0));
    }
}
