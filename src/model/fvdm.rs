use serde::{Deserialize, Serialize};

/// Full velocity difference model (Jiang et al. 2001), Eq. 3 and 5 of the
/// seed paper: `a = alpha (V(h) - v) + beta dv` with
/// `V(h) = v0 (tanh(m (h - bf)) - tanh(m (bc - bf)))`. The reaction delay is
/// not part of the law: the simulator feeds it delayed inputs.
/// `repr(C)`: the four-lane law reads `alpha`, `beta`, `v0` and `m` of a
/// driver as one load, in this order (model/fvdm4.rs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[repr(C)]
pub struct Fvdm {
    /// Sensitivity to the optimal-velocity deviation (1/s).
    pub alpha: f64,
    /// Sensitivity to the speed difference (1/s); 0 gives the OVM.
    pub beta: f64,
    /// Velocity scale `V0` (m/s).
    pub v0: f64,
    /// Shape `m` (1/m).
    pub m: f64,
    /// Inflection headway `bf` (m).
    pub bf: f64,
    /// Headway of zero optimal velocity `bc` (m).
    pub bc: f64,
}

impl Fvdm {
    /// `tanh(m (bc - bf))`, the constant that makes `V(bc) = 0`. The engine
    /// computes it once per vehicle and passes it to [`Fvdm::accel_with`].
    #[inline(always)]
    pub fn offset(&self) -> f64 {
        (self.m * (self.bc - self.bf)).tanh()
    }

    /// Optimal velocity `V(h)`; negative below `bc`.
    #[inline(always)]
    pub fn ov(&self, h: f64) -> f64 {
        self.v0 * (fast_tanh(self.m * (h - self.bf)) - self.offset())
    }

    /// `V'(h) = v0 m / cosh^2(m (h - bf))`.
    pub fn ov_deriv(&self, h: f64) -> f64 {
        let c = (self.m * (h - self.bf)).cosh();
        self.v0 * self.m / (c * c)
    }

    /// `V_max = v0 (1 - tanh(m (bc - bf)))`, the free-flow speed.
    pub fn v_max(&self) -> f64 {
        self.v0 * (1.0 - self.offset())
    }

    /// Headway with `V(h) = v`, for `0 <= v < V_max`.
    pub fn ov_inverse(&self, v: f64) -> Option<f64> {
        if !(0.0..self.v_max()).contains(&v) {
            return None;
        }
        let y = v / self.v0 + self.offset();
        Some(self.bf + y.atanh() / self.m)
    }

    #[inline(always)]
    pub fn accel(&self, h: f64, v: f64, dv: f64) -> f64 {
        self.accel_with(h, v, dv, self.offset())
    }

    /// [`Fvdm::accel`] with `offset = self.offset()` given by the caller.
    #[inline(always)]
    pub fn accel_with(&self, h: f64, v: f64, dv: f64, offset: f64) -> f64 {
        let ov = self.v0 * (fast_tanh(self.m * (h - self.bf)) - offset);
        self.alpha * (ov - v) + self.beta * dv
    }
}

/// `tanh` through one `exp`: about twice as fast as libm's `tanh` in the
/// stepping loop, where it is the costliest operation, and within 2e-15 of
/// it (tested).
#[inline(always)]
pub(crate) fn fast_tanh(x: f64) -> f64 {
    // for |x| > 19, e < 1e-16 and the ratio rounds to exactly 1; e = 0 at
    // infinity, so no special case is needed
    let e = super::exp::exp(-2.0 * x.abs());
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// The bench ring's FVDM (`cavsim bench`), unstable in uniform flow at the
/// Sugiyama density; the laws' tests use it too.
pub const BENCH_LAW: Fvdm = Fvdm {
    alpha: 1.0,
    beta: 0.2,
    v0: 8.0,
    m: 0.15,
    bf: 10.0,
    bc: 5.0,
};

/// The laws' tests' FVDM.
#[cfg(test)]
pub(crate) const TEST_LAW: Fvdm = BENCH_LAW;

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> Fvdm {
        TEST_LAW
    }

    #[test]
    fn ov_is_zero_at_bc_and_inverse_roundtrips() {
        let f = p();
        assert!(f.ov(f.bc).abs() < 1e-12);
        for h in [5.5, 8.0, 10.45, 20.0, 40.0] {
            let v = f.ov(h);
            let h2 = f.ov_inverse(v).unwrap();
            assert!((h - h2).abs() < 1e-8, "{h} {h2}");
        }
        assert!(f.ov_inverse(f.v_max() + 0.1).is_none());
    }

    #[test]
    fn fast_tanh_matches_libm() {
        assert_eq!(fast_tanh(f64::INFINITY), 1.0);
        assert_eq!(fast_tanh(f64::NEG_INFINITY), -1.0);
        assert_eq!(fast_tanh(-800.0), -1.0);
        let mut x = -25.0;
        while x < 25.0 {
            assert!((fast_tanh(x) - x.tanh()).abs() < 2e-15, "{x}");
            x += 0.0137;
        }
    }
}
