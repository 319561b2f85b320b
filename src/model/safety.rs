//! The safety rule every human law may be capped by (docs/safety.md): a
//! Gipps-style safe speed. Pure functions of the present gap and speeds.

/// One driver's safe-speed rule, with the constants the engine needs each
/// step computed once. From the present gap `s` (bumper to bumper), its
/// own speed `v` and its leader's speed `vl` (not the law's delayed
/// inputs: docs/safety.md, "What the rule sees"), the driver assumes the
/// leader may brake at `leader_decel` from now on, and itself reacts after
/// `tau` (its speed changing linearly from `v` to the new speed `u`
/// meanwhile), keeps `u` for one more step and then brakes at `decel`,
/// stopping `min_gap` behind the leader. The largest such `u` (Eq. S1)
/// caps the acceleration.
/// `repr(C)`: the four-lane cap reads four rules' fields in this order
/// (model/safety4.rs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct SafeSpeed {
    /// Gap kept at standstill `s0` (m).
    pub(super) min_gap: f64,
    /// `1 / (2 b)` with `b` the driver's own braking deceleration,
    /// `1 / (2 b_l)` with `b_l` the one it assumes its leader capable of,
    /// `tau / 2 + theta` and `tau / 2`, with `tau` the reaction time (the
    /// driver's delay) and `theta` the time the new speed is kept before
    /// braking (the step).
    pub(super) k: [f64; 4],
    /// `b` again, as `0.5 / k[0]` (the same bits as forming it when the cap
    /// binds, one division fewer there).
    pub(super) b: f64,
}

impl SafeSpeed {
    /// The rule of a driver braking at `decel`, assuming its leader can
    /// brake at `leader_decel` (m/s^2), stopping `min_gap` behind it (m),
    /// reacting after `reaction` and keeping its new speed `margin` (s).
    pub fn new(decel: f64, leader_decel: f64, min_gap: f64, reaction: f64, margin: f64) -> Self {
        let k = [
            0.5 / decel,
            0.5 / leader_decel,
            0.5 * reaction + margin,
            0.5 * reaction,
        ];
        SafeSpeed {
            min_gap,
            k,
            b: 0.5 / k[0],
        }
    }

    /// No rule: the raw law (the room is infinite, so the cap never binds).
    pub fn none() -> Self {
        SafeSpeed::new(1.0, 1.0, f64::NEG_INFINITY, 0.0, 0.0)
    }

    /// The rule's constants as bits, in field order (equal bits: the same
    /// rule in every operation).
    pub fn bits(&self) -> [u64; 6] {
        let [k0, k1, k2, k3] = self.k;
        [self.min_gap, k0, k1, k2, k3, self.b].map(f64::to_bits)
    }

    pub fn is_none(&self) -> bool {
        self.min_gap == f64::NEG_INFINITY
    }

    /// The driver's braking deceleration `b` (m/s^2).
    pub fn decel(&self) -> f64 {
        self.b
    }

    /// The deceleration `b_l` it assumes its leader capable of (m/s^2).
    pub fn leader_decel(&self) -> f64 {
        0.5 / self.k[1]
    }

    pub fn min_gap(&self) -> f64 {
        self.min_gap
    }

    /// The reaction time `tau` (s).
    pub fn reaction(&self) -> f64 {
        2.0 * self.k[3]
    }

    /// The room `R = s - s0 + vl^2 / (2 b_l)` minus the distance covered
    /// during the reaction from the perceived speed, `v tau / 2`.
    #[inline(always)]
    fn room(&self, s: f64, v: f64, vl: f64) -> f64 {
        s - self.min_gap + vl * vl * self.k[1] - v * self.k[3]
    }

    /// Whether reaching speed `u` is safe: `u (tau/2 + theta) + u^2 / (2 b)
    /// <= R` (Eq. S1 before solving for `u`).
    #[inline(always)]
    pub fn allows(&self, u: f64, s: f64, v: f64, vl: f64) -> bool {
        self.allows_in(u, self.room(s, v, vl))
    }

    /// [`SafeSpeed::allows`] given the room `r`.
    #[inline(always)]
    fn allows_in(&self, u: f64, r: f64) -> bool {
        u * (self.k[2] + u * self.k[0]) <= r
    }

    /// The safe speed: the positive root of Eq. S1, or 0 when even a
    /// standing start is not safe.
    #[inline(always)]
    pub fn speed(&self, s: f64, v: f64, vl: f64) -> f64 {
        self.speed_in(self.room(s, v, vl))
    }

    /// The smallest gap at which cruising at `v` behind a leader at `v` is
    /// safe: Eq. S1 with `u = v_l = v`, `s0 + v (tau + theta) + v^2 (1/(2b)
    /// - 1/(2b_l))` (docs/safety.md, "Starting gaps").
    pub fn cruise_gap(&self, v: f64) -> f64 {
        self.min_gap + v * (self.k[2] + self.k[3]) + v * v * (self.k[0] - self.k[1])
    }

    /// [`SafeSpeed::speed`] given the room `r`.
    #[inline(always)]
    fn speed_in(&self, r: f64) -> f64 {
        if r <= 0.0 {
            return 0.0;
        }
        let (k, b) = (self.k[2], self.b);
        b * ((k * k + 2.0 * r / b).sqrt() - k)
    }

    /// The law's acceleration `a` capped so that the speed after the step
    /// `v + a dt` does not exceed the safe speed. Below the cap (uniform
    /// flow, small perturbations) `a` is returned unchanged, without
    /// computing the root.
    #[inline(always)]
    pub fn cap(&self, a: f64, s: f64, v: f64, vl: f64, dt: f64) -> f64 {
        // a negative u may fail the test; the safe speed, >= 0, then
        // leaves `a` as it is
        let r = self.room(s, v, vl);
        if self.allows_in(v + a * dt, r) {
            return a;
        }
        a.min((self.speed_in(r) - v) / dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance the driver covers from the perception on, reaching `u`
    /// after the reaction linearly from `v`, keeping it for `theta`, then
    /// braking at `b`, by small steps (an independent integration).
    fn stop_distance(r: &SafeSpeed, v: f64, u: f64) -> f64 {
        let h = 1e-5;
        let mut d = 0.0;
        let mut t = 0.0;
        let (tau, theta, b) = (r.reaction(), r.k[2] - r.k[3], r.decel());
        while t < tau {
            d += (v + (u - v) * (t + 0.5 * h) / tau) * h;
            t += h;
        }
        d += u * theta;
        let mut w = u;
        while w > 0.0 {
            let w1 = (w - b * h).max(0.0);
            d += 0.5 * (w + w1) * h;
            w = w1;
        }
        d
    }

    #[test]
    fn safe_speed_stops_at_the_leaders_stopping_point_less_the_gap() {
        for (b, bl, s0, tau) in [
            (6.0, 6.0, 1.0, 0.5),
            (4.0, 7.0, 2.0, 1.2),
            (3.0, 3.0, 0.5, 0.0),
        ] {
            let r = SafeSpeed::new(b, bl, s0, tau, 0.1);
            for (s, v, vl) in [(10.0, 12.0, 12.0), (3.0, 8.0, 0.0), (25.0, 20.0, 5.0)] {
                let u = r.speed(s, v, vl);
                let leader = vl * vl / (2.0 * bl);
                if s - s0 + leader - v * tau / 2.0 <= 0.0 {
                    // not even standing still would be safe: brake to a stop
                    assert_eq!(u, 0.0);
                    continue;
                }
                assert!(u > 0.0);
                let d = stop_distance(&r, v, u);
                assert!(
                    (d - (s - s0 + leader)).abs() < 1e-3,
                    "{d} vs {}",
                    s - s0 + leader
                );
                assert!(r.allows(u * (1.0 - 1e-9), s, v, vl));
                assert!(!r.allows(u * (1.0 + 1e-6), s, v, vl));
            }
        }
    }

    #[test]
    fn the_cap_binds_only_above_the_safe_speed() {
        let r = SafeSpeed::new(6.0, 6.0, 1.0, 0.5, 0.1);
        let (s, v, vl, dt) = (10.0, 10.0, 10.0, 0.1);
        let u = r.speed(s, v, vl);
        // below: untouched, bit for bit
        assert_eq!(r.cap((u - 1.0 - v) / dt, s, v, vl, dt), (u - 1.0 - v) / dt);
        // above: exactly the safe speed after the step
        let a = r.cap((u + 1.0 - v) / dt, s, v, vl, dt);
        assert!((v + a * dt - u).abs() < 1e-12 && a < (u + 1.0 - v) / dt);
        // no room at all: brake to a stop
        assert_eq!(r.speed(0.5, 5.0, 0.0), 0.0);
        assert_eq!(r.cap(1.0, 0.5, 5.0, 0.0, dt), -50.0);
        // the rule "none" never binds
        let none = SafeSpeed::none();
        assert!(none.is_none());
        assert_eq!(none.cap(3.0, 0.0, 30.0, 0.0, dt), 3.0);
    }
}
