//! Symmetric exponential moving average (sEMA) of Thiemann, Treiber and
//! Kesting (2008), as in docs/model.md "Data preparation": kernel
//! `exp(-|k - j| / Delta)`, half-width `D = min(3 Delta, k - 1, N - k)`
//! (1-based `k`), normalised by the kernel sum. Positions are first
//! differentiated to speeds and accelerations, then each series is smoothed
//! with its own time scale.

/// Smoothing time scales (s).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sema {
    pub t_x: f64,
    pub t_v: f64,
    pub t_a: f64,
}

impl Default for Sema {
    fn default() -> Self {
        Sema {
            t_x: 0.5,
            t_v: 1.0,
            t_a: 4.0,
        }
    }
}

/// Smooth `z` with kernel width `delta` (in samples). The window shrinks at
/// both ends so that it stays symmetric: the first and last samples are
/// kept as they are.
pub fn sema(z: &[f64], delta: f64) -> Vec<f64> {
    let n = z.len();
    if delta <= 0.0 || n == 0 {
        return z.to_vec();
    }
    let dmax = (3.0 * delta).floor() as usize;
    // w[m] = exp(-m / delta); cum[d] = sum of the kernel over |m| <= d.
    let w: Vec<f64> = (0..=dmax).map(|m| (-(m as f64) / delta).exp()).collect();
    let mut cum = vec![0.0; dmax + 1];
    cum[0] = 1.0;
    for d in 1..=dmax {
        cum[d] = cum[d - 1] + 2.0 * w[d];
    }
    let mut out = vec![0.0; n];
    for (i, o) in out.iter_mut().enumerate() {
        let d = dmax.min(i).min(n - 1 - i);
        let mut s = z[i];
        for m in 1..=d {
            s += w[m] * (z[i - m] + z[i + m]);
        }
        *o = s / cum[d];
    }
    out
}

/// Speeds and accelerations from positions sampled every `dt`: central
/// differences inside, one-sided at the ends (exact for constant speed).
pub fn differentiate(x: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n < 2 {
        return (vec![0.0; n], vec![0.0; n]);
    }
    let mut v = vec![0.0; n];
    let mut a = vec![0.0; n];
    v[0] = (x[1] - x[0]) / dt;
    v[n - 1] = (x[n - 1] - x[n - 2]) / dt;
    for k in 1..n - 1 {
        v[k] = (x[k + 1] - x[k - 1]) / (2.0 * dt);
    }
    if n >= 3 {
        for k in 1..n - 1 {
            a[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (dt * dt);
        }
        a[0] = a[1];
        a[n - 1] = a[n - 2];
    }
    (v, a)
}

/// A smoothed segment: positions, speeds and accelerations.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothed {
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

/// The longest smoothing time scale accepted (s).
pub const MAX_SMOOTHING: f64 = 60.0;

impl Sema {
    /// Differentiate the raw positions, then smooth all three series.
    pub fn smooth(&self, x: &[f64], dt: f64) -> Smoothed {
        let (v, a) = differentiate(x, dt);
        Smoothed {
            x: sema(x, self.t_x / dt),
            v: sema(&v, self.t_v / dt),
            a: sema(&a, self.t_a / dt),
        }
    }

    pub fn validate(&self) -> anyhow::Result<()> {
        for (name, t) in [("T_x", self.t_x), ("T_v", self.t_v), ("T_a", self.t_a)] {
            // the kernel spans a few time scales of samples: beyond a minute
            // it smooths away the record (and its width overflows memory)
            if !(t.is_finite() && (0.0..=MAX_SMOOTHING).contains(&t)) {
                anyhow::bail!(
                    "smoothing time {name} = {t} s must be a number in [0, {MAX_SMOOTHING}]"
                );
            }
        }
        Ok(())
    }
}
