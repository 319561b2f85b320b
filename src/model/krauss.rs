use serde::{Deserialize, Serialize};

/// SUMO's distance margin in its safe-speed formulas (`NUMERICAL_EPS`, m).
pub const NUMERICAL_EPS: f64 = 0.001;
/// SUMO's factor on the deceleration needed in an emergency.
const EMERGENCY_DECEL_AMPLIFIER: f64 = 1.2;

/// SUMO's Krauss model (`carFollowModel="Krauss"`, SUMO's default) with
/// `sigma = 0` (no dawdling, so deterministic) and SUMO's default Euler
/// update. A speed law: the speed after one step of `dt` is
/// `v' = max(v - decel dt, min(v_safe, v + accel dt, maxSpeed))`, except that
/// it falls below `v - decel dt` when `v_safe` does, where `v_safe` is the
/// largest speed from which the driver, after `tau` at that speed and then
/// braking at `decel` step by step, stops behind where its leader would stop
/// when braking from now on. The gap is bumper to bumper minus `minGap`.
/// SUMO's emergency deceleration (`emergencyDecel`), the bound of braking
/// beyond `decel`, is not part of the law: it is the engine's lower
/// acceleration bound (`humans.accel_min`), as for the IDM. With it and the
/// Euler update the law is SUMO 1.28's step for step (results/sumo.md).
///
/// Field names are SUMO's vType attributes. `dt` is not a parameter: the
/// engine sets it (`Sim::new`, through [`super::Model::with_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Krauss {
    /// Maximum acceleration (m/s^2).
    pub accel: f64,
    /// Comfortable (maximum regular) deceleration (m/s^2).
    pub decel: f64,
    /// Desired time headway (s), SUMO's `tau`; not a reaction delay.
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
}

fn nan() -> f64 {
    f64::NAN
}

impl Krauss {
    /// A law with its parameters and no step until the engine sets it.
    pub fn new(accel: f64, decel: f64, tau: f64, min_gap: f64, max_speed: f64) -> Krauss {
        Krauss {
            accel,
            decel,
            tau,
            min_gap,
            max_speed,
            dt: f64::NAN,
        }
    }

    /// Acceleration that the engine's Euler step turns into the law's speed,
    /// `(v' - v) / dt`, for gap `s` (bumper to bumper), speed `v`, speed
    /// difference `dv` (leader minus own) and the deceleration
    /// `leader_decel` the driver assumes its leader capable of (SUMO: the
    /// leader's `apparentDecel`, by default its `decel`). Not inlined into
    /// the engine's loop, whose other laws it would slow down.
    #[inline(always)]
    pub fn accel(&self, s: f64, v: f64, dv: f64, leader_decel: f64) -> f64 {
        (self.next_speed(s - self.min_gap, v, v + dv, leader_decel) - v) / self.dt
    }

    /// Speed after one step for `gap` = bumper-to-bumper gap minus `minGap`:
    /// SUMO's `followSpeed`. (Its `finalizeSpeed` keeps that speed between
    /// `v - emergencyDecel dt` and the speed bounds already applied here; the
    /// first is the engine's bound.)
    #[inline(always)]
    pub fn next_speed(&self, gap: f64, v: f64, v_leader: f64, leader_decel: f64) -> f64 {
        let v_safe = self.safe_follow_speed(gap, v, v_leader, leader_decel);
        v_safe.min(v + self.accel * self.dt).min(self.max_speed)
    }

    /// SUMO's `maximumSafeFollowSpeed` (Euler): the safe stopping speed for
    /// the gap plus the leader's braking distance, and the emergency
    /// correction when that would need more than `decel`. (SUMO skips the
    /// correction when `decel == emergencyDecel`; the emergency bound then
    /// gives the same speed.)
    #[inline(always)]
    pub fn safe_follow_speed(&self, gap: f64, v: f64, v_leader: f64, leader_decel: f64) -> f64 {
        let dt = self.dt;
        let x = if gap >= 0.0 {
            self.safe_stop_speed(gap + brake_gap_euler(v_leader, self.decel.max(leader_decel), dt))
        } else {
            // overlapping: SUMO brakes by emergencyDecel, which the bound does
            0.0
        };
        let wanted = (v - x) / dt;
        if wanted > self.decel + NUMERICAL_EPS {
            let needed = emergency_deceleration(gap, v, v_leader, leader_decel);
            let decel = (EMERGENCY_DECEL_AMPLIFIER * needed)
                .max(self.decel)
                .min(wanted);
            return (v - decel * dt).max(0.0);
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

/// SUMO's `calculateEmergencyDeceleration`: the deceleration that stops
/// behind a leader braking at `bl`, or, if even that needs more than `bl`,
/// the one that only matches the leader's stopping distance; overlapping,
/// any (the emergency bound decides).
#[inline(always)]
fn emergency_deceleration(gap: f64, v: f64, vl: f64, bl: f64) -> f64 {
    if gap <= 0.0 {
        return f64::INFINITY;
    }
    let b1 = 0.5 * v * v / (gap + 0.5 * vl * vl / bl);
    if b1 <= bl {
        b1
    } else {
        0.5 * (v * v - vl * vl) / gap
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
            ..Krauss::new(2.6, 4.5, 1.0, 2.5, 30.0)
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
            let b = m.decel;
            for v in [0.0, 0.3, 2.9535, 7.0, 13.9, 29.0] {
                let s = m.equilibrium_gap(v).unwrap();
                let v1 = m.next_speed(s - m.min_gap, v, v, b);
                assert!((v1 - v).abs() < 1e-9, "v {v}: {v1}");
                assert!((m.equilibrium_speed(s) - v).abs() < 1e-12);
                // a little closer: slower; a little farther: faster
                assert!(m.next_speed(s - m.min_gap - 0.01, v, v, b) < v || v == 0.0);
                assert!(m.next_speed(s - m.min_gap + 0.01, v, v, b) > v);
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
        // behind a leader that brakes from now on (at decel, or harder:
        // the follower assumes the harder of the two), the follower stops
        // just behind the leader's stopping point
        for (g, vl, bl) in [
            (3.0, 5.0, 4.5),
            (12.0, 0.0, 4.5),
            (8.0, 14.2, 4.5),
            (8.0, 14.2, 7.5),
        ] {
            let x = m.safe_follow_speed(g, 0.0, vl, bl);
            let leader = brake_gap_euler(vl, bl, m.dt);
            let d = stopping_distance(&m, x);
            assert!(
                (d - (g + leader - NUMERICAL_EPS)).abs() < 1e-9,
                "{g} {vl}: {d}"
            );
        }
    }

    #[test]
    fn emergency_braking_and_speed_bounds() {
        let m = law();
        let b = m.decel;
        // too fast for the gap behind an equally fast leader: harder than
        // decel, by 1.2 times the deceleration that stops it behind the
        // leader's stopping point
        let (gap, v) = (0.05, 8.0);
        let needed = 0.5 * v * v / (gap + 0.5 * v * v / b);
        let v1 = m.next_speed(gap, v, v, b);
        assert!((v1 - (v - 1.2 * needed * m.dt)).abs() < 1e-12, "{v1}");
        assert!(v1 < v - b * m.dt);
        // never below the safe speed itself
        let v1 = m.next_speed(0.5, 12.0, 0.0, b);
        assert!((v1 - m.safe_stop_speed(0.5)).abs() < 1e-12, "{v1}");
        // overlapping the leader: as hard as the engine's bound allows
        assert_eq!(m.next_speed(-0.2, 4.4, 1.0, b), 0.0);
        // free road: accel, then maxSpeed
        assert!((m.next_speed(1e3, 5.0, 5.0, b) - 5.26).abs() < 1e-12);
        assert_eq!(m.next_speed(1e3, 29.9, 29.9, b), 30.0);
        assert_eq!(m.next_speed(0.0, 0.0, 0.0, b), 0.0);
    }
}
