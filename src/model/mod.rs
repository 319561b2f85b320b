//! Pure car-following laws. Every model is a function of the (possibly
//! delayed) spacing input, the own speed and the speed difference
//! `dv = v_leader - v`; none holds state. The simulator, the calibration and
//! the linearisation all call these same functions.

mod cav;
mod exp;
pub mod four;
mod fvdm;
pub mod fvdm4;
mod idm;
pub mod idm4;
mod krauss;
mod linear;
mod params;
mod safety;
pub mod safety4;

pub use cav::{CavController, VStarSource};
#[cfg(test)]
pub(crate) use fvdm::TEST_LAW;
pub use fvdm::{Fvdm, BENCH_LAW};
pub use idm::Idm;
#[cfg(test)]
pub(crate) use idm::TEST_IDM;
pub use krauss::{brake_gap_euler, Krauss};
pub use params::{check_cav_gains, check_law, params_of, Param, MAX_CAV_GAIN, MAX_REACTION_DELAY};
pub use safety::SafeSpeed;

use serde::{Deserialize, Serialize};

/// One vehicle's acceleration law. An enum rather than a trait object so the
/// stepping loop branches (well predicted) instead of dispatching dynamically.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "lowercase")]
pub enum Model {
    /// Full velocity difference model; OVM when `beta = 0`.
    Fvdm(Fvdm),
    /// Intelligent driver model (Treiber).
    Idm(Idm),
    /// SUMO's Krauss model (a speed law of the step `dt`).
    Krauss(Krauss),
    /// The CAV's linear controller.
    Cav(CavController),
}

impl Model {
    /// Acceleration for headway `h` (front to front), gap `s` (bumper to
    /// bumper), speed `v` and speed difference `dv` (leader minus own).
    /// `v_star` is only read by the CAV controller.
    #[inline(always)]
    pub fn accel(&self, h: f64, s: f64, v: f64, dv: f64, v_star: f64) -> f64 {
        self.accel_with(h, s, v, dv, v_star, self.constant())
    }

    /// The law's per-vehicle constant, which the engine computes once per
    /// vehicle instead of once per step: FVDM `tanh(m (bc - bf))`; Krauss
    /// the deceleration it assumes its leader capable of, here its own (a
    /// leader of its kind; see [`Model::constant_behind`]).
    pub fn constant(&self) -> f64 {
        match self {
            Model::Fvdm(m) => m.offset(),
            Model::Krauss(m) => m.decel,
            _ => 0.0,
        }
    }

    /// [`Model::constant`] of the law behind `leader` (none: the head of a
    /// platoon). A Krauss driver assumes its leader brakes as hard as the
    /// leader's `decel` (SUMO's `apparentDecel`): a Krauss or IDM leader's
    /// own, else (a CAV, the head) its own.
    pub fn constant_behind(&self, leader: Option<&Model>) -> f64 {
        self.constant_behind_or(leader, || self.constant())
    }

    /// [`Model::constant_behind`] with the law's own [`Model::constant`]
    /// from `own`, called only when it is needed (a set-up that has it
    /// already: `tanh` is most of the cost).
    pub fn constant_behind_or(&self, leader: Option<&Model>, own: impl FnOnce() -> f64) -> f64 {
        match (self, leader) {
            (Model::Krauss(_), Some(Model::Krauss(l))) => l.decel,
            (Model::Krauss(_), Some(Model::Idm(l))) => l.b,
            _ => own(),
        }
    }

    /// [`Model::accel`] with `constant` given by the caller.
    #[inline(always)]
    pub fn accel_with(&self, h: f64, s: f64, v: f64, dv: f64, v_star: f64, constant: f64) -> f64 {
        match self {
            Model::Fvdm(m) => m.accel_with(h, v, dv, constant),
            Model::Cav(m) => m.accel(h, v, dv, v_star),
            // the laws of the gap in one arm, so that the FVDM's path does
            // not compute the gap
            _ => self.accel_of_gap(s, v, dv, constant),
        }
    }

    #[inline(always)]
    fn accel_of_gap(&self, s: f64, v: f64, dv: f64, constant: f64) -> f64 {
        match self {
            Model::Idm(m) => m.accel(s, v, dv),
            Model::Krauss(m) => m.accel(s, v, dv, constant),
            _ => unreachable!("a law of the headway"),
        }
    }

    /// The law as it runs in a simulation of step `dt`: only the Krauss
    /// law, a speed law of the step, depends on it.
    pub fn with_step(mut self, dt: f64) -> Model {
        if let Model::Krauss(k) = &mut self {
            k.dt = dt;
        }
        self
    }

    /// Speed at which a long uniform string of this model is at rest relative
    /// to its leader when the headway is `h` (leader length `l_leader`).
    pub fn equilibrium_speed(&self, h: f64, l_leader: f64, v_star: f64) -> f64 {
        match self {
            Model::Fvdm(m) => m.ov(h).max(0.0),
            Model::Idm(m) => m.equilibrium_speed(h - l_leader),
            Model::Krauss(m) => m.equilibrium_speed(h - l_leader),
            Model::Cav(m) => m.equilibrium_speed(h, v_star),
        }
    }

    /// Headway of this model in equilibrium at speed `v`, if one exists.
    pub fn equilibrium_headway(&self, v: f64, l_leader: f64, v_star: f64) -> Option<f64> {
        match self {
            Model::Fvdm(m) => m.ov_inverse(v),
            Model::Idm(m) => m.equilibrium_gap(v).map(|s| s + l_leader),
            Model::Krauss(m) => m.equilibrium_gap(v).map(|s| s + l_leader),
            Model::Cav(m) => m.equilibrium_headway(v, v_star),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Model::Fvdm(m) if m.beta == 0.0 => "ovm",
            Model::Fvdm(_) => "fvdm",
            Model::Idm(_) => "idm",
            Model::Krauss(_) => "krauss",
            Model::Cav(_) => "cav",
        }
    }

    pub fn is_cav(&self) -> bool {
        matches!(self, Model::Cav(_))
    }

    /// The law's kind (1 FVDM, 2 IDM, 3 Krauss, 4 CAV) and its parameters in
    /// field order, a CAV's sixth 0: what tells two laws apart (the engine's
    /// runs of one driver, the set-up's classes).
    pub fn parameters(&self) -> (u8, [f64; 6]) {
        match self {
            Model::Fvdm(f) => (1, [f.alpha, f.beta, f.v0, f.m, f.bf, f.bc]),
            Model::Idm(m) => (2, [m.v0, m.t, m.a, m.b, m.s0, m.delta]),
            Model::Krauss(k) => (3, [k.accel, k.decel, k.tau, k.min_gap, k.max_speed, k.dt]),
            Model::Cav(c) => (4, [c.k1, c.k2, c.k3, c.lambda2, c.lambda3, 0.0]),
        }
    }
}

/// A law's fingerprint from its kind and the bits of its parameters (and
/// whatever else the caller adds): the words rotated apart and folded by
/// exclusive or, independent of each other, then one multiply (a chain of
/// multiplies, one a word, took a twentieth of a million drawn drivers'
/// set-up). Equal words give equal prints; the top bits mix the most.
pub fn fingerprint(kind: u8, words: impl IntoIterator<Item = u64>) -> u64 {
    let h = words
        .into_iter()
        .enumerate()
        .fold(u64::from(kind), |h, (k, w)| {
            h ^ w.rotate_left(9 * k as u32 + 1)
        });
    h.wrapping_mul(0x51_7c_c1_b7_27_22_0a_95)
}

/// Linearised gains at an equilibrium: `k1 = df/dh`, `k2 = -df/dv`,
/// `k3 = df/d(dv)` (docs/model.md, "Linearisation"). For the FVDM these are
/// `alpha V'(h*)`, `alpha`, `beta`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
}

impl Model {
    /// Linearised gains at headway `h`, speed `v` and `dv = 0`, by central
    /// differences of the model's own law (exact to ~1e-8 for smooth laws);
    /// FVDM gets its closed form.
    pub fn gains_at(&self, h: f64, l_leader: f64, v: f64, v_star: f64) -> Gains {
        if let Model::Fvdm(m) = self {
            return Gains {
                k1: m.alpha * m.ov_deriv(h),
                k2: m.alpha,
                k3: m.beta,
            };
        }
        let f = |h: f64, v: f64, dv: f64| self.accel(h, h - l_leader, v, dv, v_star);
        let eh = 1e-5 * h.abs().max(1.0);
        let ev = 1e-5 * v.abs().max(1.0);
        Gains {
            k1: (f(h + eh, v, 0.0) - f(h - eh, v, 0.0)) / (2.0 * eh),
            k2: -(f(h, v + ev, 0.0) - f(h, v - ev, 0.0)) / (2.0 * ev),
            k3: (f(h, v, ev) - f(h, v, -ev)) / (2.0 * ev),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_gains_match_fvdm_closed_form() {
        let m = Fvdm {
            alpha: 0.8,
            beta: 0.3,
            v0: 8.0,
            m: 0.15,
            bf: 10.0,
            bc: 5.0,
        };
        let exact = Model::Fvdm(m).gains_at(11.0, 4.0, 6.0, 0.0);
        // the same derivatives by finite differences of the raw law
        let e = 1e-6;
        let k1 = (m.accel(11.0 + e, 6.0, 0.0) - m.accel(11.0 - e, 6.0, 0.0)) / (2.0 * e);
        assert!((exact.k1 - k1).abs() < 1e-7, "{} vs {}", exact.k1, k1);
        assert_eq!(exact.k2, 0.8);
        assert_eq!(exact.k3, 0.3);
    }

    #[test]
    fn a_law_stays_seven_words() {
        // the stepping loop reads one Model per vehicle and step; a larger
        // variant would widen every vehicle's stride (measurably at 1e5)
        assert_eq!(std::mem::size_of::<Model>(), 56);
    }

    #[test]
    fn krauss_gains_are_the_slopes_of_its_speed_law() {
        // at equilibrium v' = v_safe(gap + brake gap of the leader): with
        // n = floor(v / (decel dt)) whole braking steps, dv'/dgap =
        // 1 / (n dt + tau), dv'/dv_leader = n dt / (n dt + tau), dv'/dv = 0;
        // as an acceleration (v' - v) / dt, and k2 at a fixed dv (the
        // leader's speed moving with v)
        let (dt, tau, l) = (0.1, 1.0, 5.0);
        let k = Model::Krauss(Krauss::new(2.6, 4.5, tau, 2.5, 30.0)).with_step(dt);
        let v = 2.9535;
        let h = k.equilibrium_headway(v, l, 0.0).unwrap();
        let g = k.gains_at(h, l, v, 0.0);
        let n = (v / (4.5 * dt)).floor();
        let d = n * dt + tau;
        assert!((g.k1 - 1.0 / (d * dt)).abs() < 1e-6, "{g:?}");
        assert!((g.k2 - (1.0 - n * dt / d) / dt).abs() < 1e-6, "{g:?}");
        assert!((g.k3 - n * dt / (d * dt)).abs() < 1e-6, "{g:?}");
        assert!(k.accel(h, h - l, v, 0.0, 0.0).abs() < 1e-8);
    }
}
