//! Speed profiles for the head of a straight platoon.

use serde::{Deserialize, Serialize};

/// The speed of vehicle 0 of a straight platoon over time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "profile", rename_all = "snake_case", deny_unknown_fields)]
pub enum LeaderProfile {
    /// Constant speed (m/s).
    Constant { speed: f64 },
    /// `speed + amplitude sin(2 pi t / period)`, starting at `start` (s).
    Sine {
        speed: f64,
        amplitude: f64,
        period: f64,
        #[serde(default)]
        start: f64,
    },
    /// Cruise at `speed`, brake at `decel` (m/s^2, positive) from `start`
    /// for `duration` seconds (never below 0), then accelerate back to
    /// `speed` at `recovery` m/s^2 (default: `decel`).
    Brake {
        speed: f64,
        decel: f64,
        start: f64,
        duration: f64,
        #[serde(default)]
        recovery: Option<f64>,
    },
    /// A recorded speed trace, linearly interpolated, held at its ends.
    /// Read from a CSV file with columns `t,v` (s, m/s) by the scenario loader.
    Trace {
        #[serde(skip)]
        t: Vec<f64>,
        #[serde(skip)]
        v: Vec<f64>,
        /// The CSV file the trace came from.
        file: String,
    },
}

/// Named values of a profile.
type Fields = Vec<(&'static str, f64)>;

impl LeaderProfile {
    pub fn speed(&self, t: f64) -> f64 {
        match self {
            LeaderProfile::Constant { speed } => *speed,
            LeaderProfile::Sine {
                speed,
                amplitude,
                period,
                start,
            } => {
                if t < *start {
                    *speed
                } else {
                    (speed + amplitude * (2.0 * std::f64::consts::PI * (t - start) / period).sin())
                        .max(0.0)
                }
            }
            LeaderProfile::Brake {
                speed,
                decel,
                start,
                duration,
                recovery,
            } => {
                if t <= *start {
                    return *speed;
                }
                let low = (speed - decel * duration).max(0.0);
                let t_brake_end = start + duration;
                if t <= t_brake_end {
                    return (speed - decel * (t - start)).max(0.0);
                }
                (low + recovery.unwrap_or(*decel) * (t - t_brake_end)).min(*speed)
            }
            LeaderProfile::Trace { t: ts, v, .. } => interp(ts, v, t),
        }
    }

    /// A profile that drives forwards: speeds, decelerations and times
    /// finite, speeds and rates not negative (a negative `decel` reversed the
    /// head), the sine's amplitude not negative and its period positive.
    pub fn check(&self) -> Result<(), (String, String)> {
        let (non_negative, positive): (Fields, Fields) = match self {
            LeaderProfile::Constant { speed } => (vec![("speed", *speed)], vec![]),
            LeaderProfile::Sine {
                speed,
                amplitude,
                start,
                period,
            } => (
                vec![
                    ("speed", *speed),
                    ("amplitude", *amplitude),
                    ("start", *start),
                ],
                vec![("period", *period)],
            ),
            LeaderProfile::Brake {
                speed,
                decel,
                start,
                duration,
                recovery,
            } => (
                vec![
                    ("speed", *speed),
                    ("start", *start),
                    ("duration", *duration),
                ],
                std::iter::once(("decel", *decel))
                    .chain(recovery.map(|r| ("recovery", r)))
                    .collect(),
            ),
            LeaderProfile::Trace { .. } => (vec![], vec![]),
        };
        for (k, x) in non_negative {
            if !(x.is_finite() && x >= 0.0) {
                return Err((k.into(), format!("must be finite and >= 0, found {x}")));
            }
        }
        for (k, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err((k.into(), format!("must be finite and > 0, found {x}")));
            }
        }
        Ok(())
    }

    /// The speed at time 0, used for the platoon's initial speed.
    pub fn initial_speed(&self) -> f64 {
        self.speed(0.0)
    }
}

/// Piecewise-linear interpolation on sorted `ts`, held constant outside.
pub fn interp(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    if ts.is_empty() {
        return 0.0;
    }
    if t <= ts[0] {
        return vs[0];
    }
    let last = ts.len() - 1;
    if t >= ts[last] {
        return vs[last];
    }
    let j = ts.partition_point(|&x| x <= t);
    let (t0, t1) = (ts[j - 1], ts[j]);
    let w = (t - t0) / (t1 - t0);
    vs[j - 1] + w * (vs[j] - vs[j - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brake_pulse_shape() {
        let p = LeaderProfile::Brake {
            speed: 10.0,
            decel: 2.0,
            start: 5.0,
            duration: 2.0,
            recovery: Some(1.0),
        };
        assert_eq!(p.speed(4.0), 10.0);
        assert!((p.speed(6.0) - 8.0).abs() < 1e-12);
        assert!((p.speed(7.0) - 6.0).abs() < 1e-12);
        assert!((p.speed(9.0) - 8.0).abs() < 1e-12);
        assert_eq!(p.speed(100.0), 10.0);
    }

    #[test]
    fn trace_interpolates() {
        let ts = [0.0, 1.0, 3.0];
        let vs = [0.0, 2.0, 6.0];
        assert_eq!(interp(&ts, &vs, -1.0), 0.0);
        assert!((interp(&ts, &vs, 0.5) - 1.0).abs() < 1e-12);
        assert!((interp(&ts, &vs, 2.0) - 4.0).abs() < 1e-12);
        assert_eq!(interp(&ts, &vs, 9.0), 6.0);
    }
}
