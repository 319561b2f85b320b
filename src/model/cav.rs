use serde::{Deserialize, Serialize};

/// Where the CAV's equilibrium speed `v*` (Eq. 24) comes from. The paper
/// leaves it open and assumes every vehicle is connected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "source", rename_all = "snake_case", deny_unknown_fields)]
pub enum VStarSource {
    /// A configured constant (m/s).
    Fixed { value: f64 },
    /// The mean speed of all vehicles on the road at the current step, as
    /// broadcast over V2V (the paper's "all vehicles are connected").
    #[default]
    MeanSpeed,
    /// What a CAV hears over V2V from the vehicles ahead (docs/vstar.md):
    /// the mean speed of at most `count` vehicles ahead within `range`
    /// metres (front to front), received `delay` s late and smoothed by a
    /// first-order low-pass filter of time constant `filter` s.
    Ahead {
        count: usize,
        range: f64,
        #[serde(default)]
        delay: f64,
        #[serde(default)]
        filter: f64,
    },
}

impl VStarSource {
    /// The constant `v*`, if it is one.
    pub fn fixed(&self) -> Option<f64> {
        match *self {
            VStarSource::Fixed { value } => Some(value),
            _ => None,
        }
    }

    /// The first key out of range and what is wrong with it, for the
    /// scenario's `cav.v_star` and the `--v-star` options alike.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let at_least = |key: &'static str, x: f64| {
            if x >= 0.0 && x.is_finite() {
                Ok(())
            } else {
                Err((key, format!("must be >= 0, found {x}")))
            }
        };
        match *self {
            VStarSource::Fixed { value } => at_least("value", value),
            VStarSource::MeanSpeed => Ok(()),
            VStarSource::Ahead {
                count,
                range,
                delay,
                filter,
            } => {
                if count == 0 {
                    return Err(("count", "must be >= 1, found 0".into()));
                }
                if range.is_nan() || range <= 0.0 {
                    return Err(("range", format!("must be > 0 (metres), found {range}")));
                }
                at_least("delay", delay)?;
                at_least("filter", filter)
            }
        }
    }
}

/// The CAV's linear controller (Eq. 24, sign corrected in docs/model.md):
/// `a = k1 (h - (lambda2 v + lambda3)) - k2 (v - v*) + k3 dv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CavController {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    /// Time headway of the target `h*(v) = lambda2 v + lambda3` (s).
    #[serde(default)]
    pub lambda2: f64,
    /// Standstill headway of the target, front to front (m).
    #[serde(default)]
    pub lambda3: f64,
}

impl CavController {
    #[inline(always)]
    pub fn accel(&self, h: f64, v: f64, dv: f64, v_star: f64) -> f64 {
        self.k1 * (h - (self.lambda2 * v + self.lambda3)) - self.k2 * (v - v_star) + self.k3 * dv
    }

    /// Headway at which the controller holds speed `v` with zero acceleration.
    pub fn equilibrium_headway(&self, v: f64, v_star: f64) -> Option<f64> {
        if self.k1 > 0.0 {
            Some(self.lambda2 * v + self.lambda3 + self.k2 * (v - v_star) / self.k1)
        } else {
            None
        }
    }

    pub fn equilibrium_speed(&self, h: f64, v_star: f64) -> f64 {
        // k1 (h - l2 v - l3) = k2 (v - v*)  =>  v = (k1 (h - l3) + k2 v*) / (k1 l2 + k2)
        let den = self.k1 * self.lambda2 + self.k2;
        if den > 0.0 {
            ((self.k1 * (h - self.lambda3) + self.k2 * v_star) / den).max(0.0)
        } else {
            v_star
        }
    }
}
