//! Accelerations imposed on the CAVs from outside the engine for one step:
//! a controller that is not one of the engine's laws (the Python package's
//! `Sim.set_cav_accel` and its reinforcement-learning environments). The
//! CAVs' laws still run; the imposed values replace them before the
//! update, clipped to each CAV's bounds, and then pass the CAV's safety rule
//! as a law would (docs/safety.md).

use super::{bound, lanes, Kind, Sim, VehicleSpec};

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
    pub fn new(vehicles: &[VehicleSpec]) -> External {
        let cavs: Vec<usize> = (0..vehicles.len())
            .filter(|&i| vehicles[i].kind == Kind::Cav)
            .collect();
        External {
            on: false,
            accel: vec![0.0; cavs.len()],
            cavs,
        }
    }

    /// Between the laws and the updates: each CAV's acceleration replaced
    /// by the imposed one, within its bounds.
    #[inline(always)]
    pub fn impose(&self, st: lanes::ViewIn<'_>) {
        for (&i, &a) in self.cavs.iter().zip(&self.accel) {
            st.a[i] = bound(a, st.a_lo[i], st.a_hi[i]);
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
