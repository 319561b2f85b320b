//! What a driver's linearised gains say on their own, without a platoon:
//! whether long waves grow behind it and how much reaction delay it
//! tolerates (docs/stability.md). Here, below `calibrate` and `stability`,
//! because both ask it of every fitted driver.

use super::{Gains, Model};

impl Model {
    /// The gains at headway `h` (m) and the law's own equilibrium speed
    /// there, behind a leader of length `leader_length`: how a calibrated
    /// driver is judged at its mean measured headway.
    pub fn gains_at_headway(&self, h: f64, leader_length: f64) -> Gains {
        let v = self.equilibrium_speed(h, leader_length, 0.0);
        self.gains_at(h, leader_length, v, v)
    }
}

impl Gains {
    /// `2 k1 - k2^2 - 2 k2 k3`: positive when the driver amplifies
    /// oscillations of vanishing frequency (the FVDM's `V'(h*) > alpha/2 +
    /// beta`). The reaction delay does not enter at `w -> 0`: it is
    /// `|T_i(jw)|^2 - 1` over `w^2` there, for any delay (Eq. 27).
    pub fn long_wave_excess(&self) -> f64 {
        2.0 * self.k1 - self.k2 * self.k2 - 2.0 * self.k2 * self.k3
    }

    pub fn long_wave_unstable(&self) -> bool {
        self.long_wave_excess() > 0.0
    }

    /// The largest reaction delay for which the human alone is
    /// asymptotically stable behind a steady leader: roots of
    /// `s^2 + (K s + k1) e^{-s tau}` cross the imaginary axis first at
    /// `w_c^2 = (K^2 + sqrt(K^4 + 4 k1^2)) / 2` when
    /// `tau = atan2(K w_c, k1) / w_c` (for `K = k2 + k3 > 0` and `k1 > 0`;
    /// every crossing of this retarded equation is destabilising). Beyond it
    /// the frequency response describes no steady state. 0 when `k1 <= 0`
    /// or `K <= 0`: then even the delay-free system is not asymptotically
    /// stable.
    pub fn delay_margin(&self) -> f64 {
        let kk = self.k2 + self.k3;
        if self.k1 <= 0.0 || kk <= 0.0 {
            return 0.0;
        }
        let wc = ((kk * kk + (kk.powi(4) + 4.0 * self.k1 * self.k1).sqrt()) / 2.0).sqrt();
        (kk * wc).atan2(self.k1) / wc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_waves_grow_exactly_when_the_fvdm_condition_fails() {
        // FVDM gains (alpha V', alpha, beta): unstable iff V' > alpha/2 + beta
        let (alpha, beta) = (1.5, 0.2);
        for vp in [0.5, 0.94, 0.96, 1.5] {
            let g = Gains {
                k1: alpha * vp,
                k2: alpha,
                k3: beta,
            };
            assert_eq!(g.long_wave_unstable(), vp > alpha / 2.0 + beta, "V' = {vp}");
        }
    }
}
