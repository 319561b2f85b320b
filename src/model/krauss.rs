use serde::{Deserialize, Serialize};

/// SUMO's distance margin in its safe-speed formulas (`NUMERICAL_EPS`, m).
pub const NUMERICAL_EPS: f64 = 0.001;
/// SUMO's factor on the deceleration needed in an emergency.
const EMERGENCY_DECEL_AMPLIFIER: f64 = 1.2;

/// SUMO's Krauss model (`carFollowModel="Krauss"`, SUMO's default) with
/// `sigma = 0` (no dawdling, so deterministic) and SUMO's default Euler
/// update. A speed law: the speed after one step of `dt` is
/// `v' = max(v_min, min(v_safe, v + accel dt, maxSpeed))`, where `v_safe` is
/// the largest speed from which the driver, after `tau` at that speed and
/// then braking at `decel` step by step, stops behind where its leader would
/// stop when braking at full strength from now on, and `v_min` is the
/// comfortable (`decel`) or, when safety requires it, the emergency
/// (`emergencyDecel`) deceleration bound. The gap is bumper to bumper minus
/// `minGap`. Checked against SUMO 1.28's output step by step
/// (results/sumo.md).
///
/// Field names are SUMO's vType attributes. `dt` and `leader_decel` are not
/// parameters but context that the engine fills in (`Sim::new`, through
/// [`super::Model::in_context`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Krauss {
    /// Maximum acceleration (m/s^2).
    pub accel: f64,
    /// Comfortable (maximum regular) deceleration (m/s^2).
    pub decel: f64,
    /// Deceleration allowed when safety requires more than `decel` (m/s^2).
    #[serde(rename = "emergencyDecel", default = "default_emergency_decel")]
    pub emergency_decel: f64,
    /// Desired time headway (s), SUMO's `tau`; not the reaction delay.
    pub tau: f64,
    /// Gap kept at standstill (m).
    #[serde(rename = "minGap")]
    pub min_gap: f64,
    /// Desired (maximum) speed (m/s).
    #[serde(rename = "maxSpeed")]
    pub max_speed: f64,
    /// The step of the speed law (s).
    #[serde(skip, default = "nan")]
    pub dt: f64,
    /// The deceleration the driver assumes its leader capable of (SUMO: the
    /// leader's `apparentDecel`, by default its `decel`); NaN = its own.
    #[serde(skip, default = "nan")]
    pub leader_decel: f64,
}

/// SUMO's default emergency deceleration of a passenger car (m/s^2).
pub fn default_emergency_decel() -> f64 {
    9.0
}

fn nan() -> f64 {
    f64::NAN
}

impl Krauss {
    /// A law with its parameters; no step and an own-like leader until the
    /// engine sets them.
    pub fn new(
        accel: f64,
        decel: f64,
        emergency_decel: f64,
        tau: f64,
        min_gap: f64,
        max_speed: f64,
    ) -> Krauss {
        Krauss {
            accel,
            decel,
            emergency_decel,
            tau,
            min_gap,
            max_speed,
            dt: f64::NAN,
            leader_decel: f64::NAN,
        }
    }

    /// The deceleration assumed for the leader.
    #[inline(always)]
    fn leader_b(&self) -> f64 {
        if self.leader_decel > 0.0 {
            self.leader_decel
        } else {
            self.decel
        }
    }

    /// Acceleration that the engine's Euler step turns into the law's speed:
    /// `(v' - v) / dt` for gap `s` (bumper to bumper), speed `v` and speed
    /// difference `dv` (leader minus own).
    #[inline(always)]
    pub fn accel(&self, s: f64, v: f64, dv: f64) -> f64 {
        (self.next_speed(s - self.min_gap, v, v + dv) - v) / self.dt
    }

    /// Speed after one step (SUMO's `followSpeed` then `finalizeSpeed`) for
    /// `gap` = bumper-to-bumper gap minus `minGap`.
    #[inline(always)]
    pub fn next_speed(&self, gap: f64, v: f64, v_leader: f64) -> f64 {
        let dt = self.dt;
        let v_safe = self.safe_follow_speed(gap, v, v_leader);
        let v_max = (v + self.accel * dt).min(self.max_speed);
        let v_pos = v_safe.min(v_max);
        // braking beyond `decel` only where the safe speed asks for it, and
        // never beyond `emergencyDecel`
        let v_min_comfort = (v - self.decel * dt).max(0.0);
        let v_min_emergency = (v - self.emergency_decel * dt).max(0.0);
        let v_min = v_min_comfort.min(v_pos.max(v_min_emergency));
        v_min.max(v_pos)
    }

    /// SUMO's `maximumSafeFollowSpeed` (Euler): the safe stopping speed for
    /// the gap plus the leader's braking distance, and the emergency
    /// correction when that would need more than `decel`.
    #[inline(always)]
    pub fn safe_follow_speed(&self, gap: f64, v: f64, v_leader: f64) -> f64 {
        let dt = self.dt;
        let bl = self.leader_b();
        let mut x = if gap >= 0.0 {
            self.safe_stop_speed(gap + brake_gap_euler(v_leader, self.decel.max(bl), dt))
        } else {
            (v - self.emergency_decel * dt).max(0.0)
        };
        if self.decel != self.emergency_decel {
            let wanted = (v - x) / dt;
            if wanted > self.decel + NUMERICAL_EPS {
                let needed = self.emergency_deceleration(gap, v, v_leader, bl);
                let decel = (EMERGENCY_DECEL_AMPLIFIER * needed)
                    .max(self.decel)
                    .min(wanted);
                x = (v - decel * dt).max(0.0);
            }
        }
        x
    }

    /// SUMO's `maximumSafeStopSpeedEuler`: the speed `x` from which driving
    /// `tau` at `x` and then braking by `decel dt` per step covers exactly
    /// `gap - NUMERICAL_EPS`.
    #[inline(always)]
    pub fn safe_stop_speed(&self, gap: f64) -> f64 {
        let g = gap - NUMERICAL_EPS;
        if g < 0.0 {
            return 0.0;
        }
        let s = self.dt;
        let b = self.decel * s;
        let t = self.tau;
        // the number of whole braking steps: the root of
        // g = n (n - 1) b s / 2 + n b t, rounded down
        let n =
            (0.5 - (t - 0.5 * (s * s + 4.0 * (s * (2.0 * g / b - t) + t * t)).sqrt()) / s).floor();
        let h = 0.5 * n * (n - 1.0) * b * s + n * b * t;
        let r = (g - h) / (n * s + t);
        n * b + r
    }

    /// SUMO's `calculateEmergencyDeceleration`: the deceleration that stops
    /// behind a leader braking at `bl`, or, if even that needs more than
    /// `bl`, the one that only matches the leader's stopping distance.
    fn emergency_deceleration(&self, gap: f64, v: f64, vl: f64, bl: f64) -> f64 {
        if gap <= 0.0 {
            return self.emergency_decel;
        }
        let b1 = 0.5 * v * v / (gap + 0.5 * vl * vl / bl);
        if b1 <= bl {
            b1
        } else {
            0.5 * (v * v - vl * vl) / gap
        }
    }

    /// Equilibrium gap (bumper to bumper) at speed `v` behind a leader of the
    /// same kind: `minGap + tau v + NUMERICAL_EPS`, for `0 <= v <= maxSpeed`.
    pub fn equilibrium_gap(&self, v: f64) -> Option<f64> {
        (0.0..=self.max_speed)
            .contains(&v)
            .then_some(self.min_gap + NUMERICAL_EPS + self.tau * v)
    }

    /// Equilibrium speed at gap `s` behind a leader of the same kind.
    pub fn equilibrium_speed(&self, s: f64) -> f64 {
        let v = (s - self.min_gap - NUMERICAL_EPS) / self.tau;
        if v.is_nan() {
            // tau = 0 at the standstill gap
            return 0.0;
        }
        v.clamp(0.0, self.max_speed)
    }
}

/// SUMO's `brakeGapEuler` without reaction time: the distance covered while
/// braking from `v` by `decel dt` per step to a stop.
#[inline(always)]
pub fn brake_gap_euler(v: f64, decel: f64, dt: f64) -> f64 {
    let red = decel * dt;
    let steps = (v / red).trunc();
    dt * (steps * v - red * steps * (steps + 1.0) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Krauss {
        Krauss {
            dt: 0.1,
            ..Krauss::new(2.6, 4.5, 9.0, 1.0, 2.5, 30.0)
        }
    }

    #[test]
    fn equilibrium_gap_keeps_the_speed() {
        for m in [
            law(),
            Krauss {
                tau: 1.4,
                min_gap: 1.0,
                dt: 0.25,
                ..law()
            },
        ] {
            for v in [0.0, 0.3, 2.9535, 7.0, 13.9, 29.0] {
                let s = m.equilibrium_gap(v).unwrap();
                let v1 = m.next_speed(s - m.min_gap, v, v);
                assert!((v1 - v).abs() < 1e-9, "v {v}: {v1}");
                assert!((m.equilibrium_speed(s) - v).abs() < 1e-12);
                // a little closer: slower; a little farther: faster
                assert!(m.next_speed(s - m.min_gap - 0.01, v, v) < v || v == 0.0);
                assert!(m.next_speed(s - m.min_gap + 0.01, v, v) > v);
            }
        }
    }

    /// Drive `tau` at the safe speed, then brake by `decel dt` per step
    /// (SUMO's Euler step: new speed, then move by it).
    fn stopping_distance(m: &Krauss, x: f64) -> f64 {
        let steps = (m.tau / m.dt).round() as usize;
        let mut d = x * m.dt * steps as f64;
        let mut v = x;
        while v > 0.0 {
            v = (v - m.decel * m.dt).max(0.0);
            d += v * m.dt;
        }
        d
    }

    #[test]
    fn safe_speed_stops_within_the_gap() {
        let m = law();
        for g in [0.5, 2.9545, 10.0, 37.3, 120.0] {
            let x = m.safe_stop_speed(g);
            let d = stopping_distance(&m, x);
            assert!((d - (g - NUMERICAL_EPS)).abs() < 1e-9, "gap {g}: {d}");
        }
        // behind a leader braking at full strength: the follower stops
        // behind the leader's stopping point
        for (g, vl) in [(3.0, 5.0), (12.0, 0.0), (8.0, 14.2)] {
            let x = m.safe_follow_speed(g, 0.0, vl);
            let leader = brake_gap_euler(vl, m.decel, m.dt);
            let d = stopping_distance(&m, x);
            assert!(d <= g + leader - NUMERICAL_EPS + 1e-9, "{g} {vl}: {d}");
            assert!(d > g + leader - NUMERICAL_EPS - 1e-9, "{g} {vl}: {d}");
        }
    }

    #[test]
    fn emergency_braking_is_bounded() {
        let m = law();
        // far too fast for the gap: brakes harder than decel, at most emergencyDecel
        let v1 = m.next_speed(0.5, 12.0, 0.0);
        assert!(v1 < 12.0 - m.decel * m.dt - 1e-9);
        assert!(v1 >= 12.0 - m.emergency_decel * m.dt - 1e-12);
        // overlapping the leader: emergencyDecel
        assert!((m.next_speed(-0.2, 4.4, 1.0) - 3.5).abs() < 1e-12);
        // free road: accel, then maxSpeed
        assert!((m.next_speed(1e3, 5.0, 5.0) - 5.26).abs() < 1e-12);
        assert_eq!(m.next_speed(1e3, 29.9, 29.9), 30.0);
        assert_eq!(m.next_speed(0.0, 0.0, 0.0), 0.0);
    }
}
