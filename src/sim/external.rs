//! Accelerations imposed on the CAVs from outside the engine for one step:
//! a controller that is not one of the engine's laws (the Python package's
//! `Sim.set_cav_accel` and its reinforcement-learning environments). The
//! CAVs' laws still run; the imposed values replace them before the
//! update, clipped to each CAV's bounds, and then pass the CAV's safety rule
//! as a law would (docs/safety.md).

use super::driver::capped;
use super::{bound, lanes, Sim};

#[derive(Debug, Clone)]
pub(super) struct External {
    /// Whether the next step imposes `accel`.
    pub on: bool,
    /// The CAVs' indices, in vehicle order.
    cavs: Vec<usize>,
    /// One acceleration per CAV (m/s^2), as given.
    accel: Vec<f64>,
}

impl External {
    /// Off, for the CAVs at `cavs` (in vehicle order).
    pub fn new(cavs: Vec<usize>) -> External {
        External {
            on: false,
            accel: vec![0.0; cavs.len()],
            cavs,
        }
    }

    /// Between the laws and the updates: each CAV's acceleration replaced
    /// by the imposed one within its bounds, then capped by the CAV's
    /// safety rule and bounded, as the laws are.
    #[inline(always)]
    pub fn impose(&self, st: lanes::ViewIn<'_>) {
        for (&i, &a) in self.cavs.iter().zip(&self.accel) {
            let (lo, hi) = (st.a_lo[i], st.a_hi[i]);
            let now = [st.h[i], st.v[i], st.dv[i], st.leader_len[i]];
            st.a[i] = bound(capped(&st.safety[i], bound(a, lo, hi), now, st.dt), lo, hi);
        }
    }
}

impl Sim {
    /// The CAVs' indices, in vehicle order (the order of
    /// [`Sim::set_cav_accel`]'s values).
    pub fn cav_indices(&self) -> &[usize] {
        &self.external.cavs
    }

    /// Impose `accel` (m/s^2, one value per CAV in index order) instead of
    /// the CAVs' laws for the next step only. Each value is clipped to its
    /// CAV's `[accel_min, accel_max]`, and a CAV with a safety rule is still
    /// capped by it. Refused, leaving the next step to the laws, when the
    /// count differs from the CAVs' or a value is not finite.
    pub fn set_cav_accel(&mut self, accel: &[f64]) -> Result<(), String> {
        if accel.len() != self.external.cavs.len() {
            return Err(format!(
                "{} accelerations for {} CAVs",
                accel.len(),
                self.external.cavs.len()
            ));
        }
        if let Some(k) = accel.iter().position(|a| !a.is_finite()) {
            return Err(format!("acceleration {k} is {}, not finite", accel[k]));
        }
        self.external.accel.copy_from_slice(accel);
        self.external.on = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Kind, Sim, Topology, UpdateRule, VehicleSpec};
    use crate::model::{CavController, Model, SafeSpeed, VStarSource};

    /// A CAV 2 m behind a stopped leader at 10 m/s, told to accelerate.
    fn closing_in(rule: Option<SafeSpeed>) -> Sim {
        let cav = Model::Cav(CavController {
            k1: 0.5,
            k2: 0.5,
            k3: 0.0,
            lambda2: 1.0,
            lambda3: 5.0,
        });
        let law = Model::Fvdm(crate::model::TEST_LAW);
        let spec = |kind, model, x0, v0| VehicleSpec {
            kind,
            model,
            tau: 0.0,
            length: 4.0,
            accel_min: -9.0,
            accel_max: 3.0,
            x0,
            v0,
        };
        let specs = vec![
            spec(Kind::Hdv, law, 0.0, 0.0),
            spec(Kind::Cav, cav, -6.0, 10.0),
            spec(Kind::Hdv, law, -50.0, 0.0),
        ];
        let ring = Topology::Ring { length: 100.0 };
        let mut sim = Sim::new(
            ring,
            specs,
            0.1,
            UpdateRule::Ballistic,
            VStarSource::MeanSpeed,
        );
        if let Some(rule) = rule {
            sim.set_safety(vec![SafeSpeed::none(), rule, SafeSpeed::none()]);
        }
        sim.set_cav_accel(&[2.0]).expect("one CAV");
        sim.step();
        sim
    }

    #[test]
    fn an_imposed_acceleration_passes_the_cavs_safety_rule() {
        assert_eq!(closing_in(None).a[1], 2.0);
        let rule = SafeSpeed::new(6.0, 6.0, 1.0, 0.5, 0.1);
        // the rule's own cap from the state before the step, then the bounds
        let want = rule.cap(2.0, 2.0, 10.0, 0.0, 0.1).clamp(-9.0, 3.0);
        assert!(want < 0.0, "{want}");
        assert_eq!(closing_in(Some(rule)).a[1], want);
    }
}
