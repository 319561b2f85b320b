use serde::{Deserialize, Serialize};

/// Intelligent driver model (Treiber, Hennecke, Helbing 2000), on the gap
/// `s` (bumper to bumper):
/// `a = a_max (1 - (v/v0)^delta - (s*/s)^2)`,
/// `s* = s0 + max(0, v T + v (v - v_l) / (2 sqrt(a b)))`.
/// The `max(0, ..)` is SUMO's form (docs/sumo.md, "SUMO's IDM step"), so that SUMO's IDM
/// can be reproduced exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Idm {
    /// Desired speed (m/s).
    pub v0: f64,
    /// Desired time gap (s).
    #[serde(rename = "T")]
    pub t: f64,
    /// Maximum acceleration (m/s^2).
    pub a: f64,
    /// Comfortable deceleration (m/s^2).
    pub b: f64,
    /// Minimum gap (m).
    pub s0: f64,
    /// Acceleration exponent.
    #[serde(default = "four")]
    pub delta: f64,
}

fn four() -> f64 {
    4.0
}

impl Idm {
    #[inline(always)]
    pub fn accel(&self, s: f64, v: f64, dv: f64) -> f64 {
        // dv is leader minus own, so the approach rate v - v_l is -dv
        let s_star = self.s0 + (v * self.t - v * dv / (2.0 * (self.a * self.b).sqrt())).max(0.0);
        let free = if self.delta == 4.0 {
            let r = v / self.v0;
            let r2 = r * r;
            r2 * r2
        } else {
            (v / self.v0).powf(self.delta)
        };
        // a gap at or below zero is a collision: brake as hard as the law allows
        let s = s.max(1e-3);
        self.a * (1.0 - free - (s_star / s) * (s_star / s))
    }

    /// Equilibrium gap at speed `v`: `s*(v) / sqrt(1 - (v/v0)^delta)`.
    pub fn equilibrium_gap(&self, v: f64) -> Option<f64> {
        if !(0.0..self.v0).contains(&v) {
            return None;
        }
        let s_star = self.s0 + v * self.t;
        Some(s_star / (1.0 - (v / self.v0).powf(self.delta)).sqrt())
    }

    /// Equilibrium speed for gap `s`, by bisection on the monotone gap law.
    pub fn equilibrium_speed(&self, s: f64) -> f64 {
        if s <= self.s0 {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, self.v0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            match self.equilibrium_gap(mid) {
                Some(g) if g < s => lo = mid,
                _ => hi = mid,
            }
        }
        0.5 * (lo + hi)
    }
}

/// The engine's tests' IDM (a law that breaks the FVDM's groups of four).
#[cfg(test)]
pub(crate) const TEST_IDM: Idm = Idm {
    v0: 15.0,
    t: 1.2,
    a: 1.0,
    b: 1.5,
    s0: 2.0,
    delta: 4.0,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilibrium_gap_gives_zero_acceleration() {
        let m = Idm {
            v0: 30.0,
            t: 1.0,
            a: 1.0,
            b: 1.5,
            s0: 2.0,
            delta: 4.0,
        };
        for v in [0.5, 3.454, 10.0, 25.0] {
            let s = m.equilibrium_gap(v).unwrap();
            assert!(m.accel(s, v, 0.0).abs() < 1e-12);
            assert!((m.equilibrium_speed(s) - v).abs() < 1e-9);
        }
    }
}
