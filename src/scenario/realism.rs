//! `humans.safety` and `humans.noise`: their schema, validation and the
//! seeded draws that attach them to a [`Sim`] (docs/safety.md).
//!
//! Decision: a scenario without `humans.safety` gets `"none"`, the raw law,
//! so that the SUMO comparisons, the paper's linear-stability checks and
//! every scenario written before the rule keep their figures; each shipped
//! scenario in `scenarios/` sets the key explicitly (on, except the SUMO
//! comparison scenarios). Guarded by `tests/safety.rs`.

use super::draw;
use super::schema::ParamSpec;
pub use super::schema::{NoiseSpec, SafetySpec, SafetyTable};
use super::{Scenario, ScenarioError};
use crate::model::Param;
use crate::model::SafeSpeed;
use crate::sim::{Fleet, Kind, Noise, Sim};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

impl Scenario {
    /// Check one drawable parameter: valid distribution, every draw at
    /// least `min` (strictly above when `strict`).
    fn check_drawn(
        &self,
        key: &str,
        p: &ParamSpec,
        min: f64,
        strict: bool,
    ) -> Result<(), ScenarioError> {
        draw::check_spec(p, f64::NEG_INFINITY).map_err(|m| self.err(key, m))?;
        let range = Param {
            name: "",
            min,
            open: strict,
            max: f64::MAX,
        };
        draw::check_support(&range, p).map_err(|m| self.err(key, m))
    }

    /// Check a safety table under `key` against the braking its vehicles
    /// are allowed (`accel_min`).
    fn check_safety(
        &self,
        key: &str,
        t: &SafetyTable,
        accel_min: f64,
    ) -> Result<(), ScenarioError> {
        self.check_drawn(&format!("{key}.decel"), &t.decel, 0.0, true)?;
        if let Some(p) = &t.leader_decel {
            self.check_drawn(&format!("{key}.leader_decel"), p, 0.0, true)?;
        }
        if let Some(p) = &t.min_gap {
            self.check_drawn(&format!("{key}.min_gap"), p, 0.0, false)?;
        }
        let b = draw::range(&t.decel).1;
        if accel_min > -b {
            let bound = key.replace(".safety", ".accel_min");
            return Err(self.err(
                &format!("{key}.decel"),
                format!(
                    "the safety rule brakes at up to {b} m/s^2, but {bound} = {accel_min} does not allow it"
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn validate_realism(&self) -> Result<(), ScenarioError> {
        let h = &self.file.humans;
        if let SafetySpec::Gipps(t) = &h.safety {
            self.check_safety("humans.safety", t, h.accel_min)?;
        }
        if let Some(c) = &self.file.cav {
            if let SafetySpec::Gipps(t) = &c.safety {
                self.check_safety("cav.safety", t, c.accel_min)?;
            }
        }
        if let Some(n) = &h.noise {
            self.check_drawn("humans.noise.sigma", &n.sigma, 0.0, false)?;
            self.check_drawn("humans.noise.tau", &n.tau, 0.0, true)?;
        }
        Ok(())
    }

    /// Draw every human's safety rule and noise for `seed` and attach them
    /// to `sim`, the road of `fleet`. Their draws come from streams of their
    /// own (ChaCha8 of the seed, stream 1 for the parameters, stream 2 for
    /// the noise itself), so turning them on leaves every other draw of the
    /// seed as it was.
    pub(super) fn attach_realism(&self, sim: &mut Sim, fleet: &Fleet, seed: u64) {
        let h = &self.file.humans;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        // the vehicles of a kind, from the fleet: a million indices were 8 MB
        let of = |kind| (0..fleet.len()).filter(move |&i| fleet.spec(i).kind == kind);
        if let SafetySpec::Gipps(t) = &h.safety {
            draw_rules(t, of(Kind::Hdv), sim, fleet, &mut rng);
        }
        if let Some(ns) = &h.noise {
            // one noise for every driver needs no draw
            let one = draw::fixed(&ns.sigma)
                .zip(draw::fixed(&ns.tau))
                .map(|(sigma, tau)| Noise { sigma, tau });
            let noise = |_| match one {
                Some(n) => n,
                None => Noise {
                    sigma: draw::sample(&ns.sigma, &mut rng),
                    tau: draw::sample(&ns.tau, &mut rng),
                },
            };
            sim.set_noise_of(of(Kind::Hdv), noise, seed);
        }
        // the CAVs' rules last, so that they change no human's draw
        let cav_safety = self.file.cav.as_ref().map(|c| &c.safety);
        if let Some(SafetySpec::Gipps(t)) = cav_safety {
            draw_rules(t, of(Kind::Cav), sim, fleet, &mut rng);
        }
    }
}

/// The smallest gap (bumper to bumper, m) at which a driver cruising at `v`
/// behind a leader at `v` satisfies Eq. S1 ([`SafeSpeed::cruise_gap`]) with
/// the table's most cautious values (largest `s0`, smallest `b`, largest
/// `b_l`, and `b_l` no smaller than `b`), so that no draw of the rule starts
/// with its cap binding; 0 for `"none"`.
pub(super) fn start_gap(spec: &SafetySpec, v: f64, tau: f64, dt: f64) -> f64 {
    let SafetySpec::Gipps(t) = spec else {
        return 0.0;
    };
    let s0 = t.min_gap.as_ref().map_or(1.0, |p| draw::range(p).1);
    let b = draw::range(&t.decel).0;
    let bl = t
        .leader_decel
        .as_ref()
        .map_or(b, |p| draw::range(p).1)
        .max(b);
    SafeSpeed::new(b, bl, s0, tau, dt).cruise_gap(v)
}

/// Draw the rule of each vehicle of `idx` from `t`, reacting after its own
/// delay and keeping its new speed for one step (docs/safety.md). A table of
/// fixed values gives each driver of `fleet` one rule, made once (four
/// divisions a vehicle were a tenth of a million drivers' set-up).
fn draw_rules(
    t: &SafetyTable,
    idx: impl Iterator<Item = usize>,
    sim: &mut Sim,
    fleet: &Fleet,
    rng: &mut ChaCha8Rng,
) {
    let dt = sim.dt;
    let b = draw::fixed(&t.decel);
    let bl = t.leader_decel.as_ref().map_or(b, draw::fixed);
    let s0 = t.min_gap.as_ref().map_or(Some(1.0), draw::fixed);
    if let (Some(b), Some(bl), Some(s0)) = (b, bl, s0) {
        let mut made: Vec<Option<SafeSpeed>> = vec![None; fleet.drivers.len()];
        sim.set_safety_of(idx, |i, reaction| {
            *made[fleet.of[i] as usize]
                .get_or_insert_with(|| SafeSpeed::new(b, bl, s0, reaction, dt))
        });
        return;
    }
    sim.set_safety_of(idx, |_, reaction| {
        let b = draw::sample(&t.decel, rng);
        let bl = t.leader_decel.as_ref().map_or(b, |p| draw::sample(p, rng));
        let s0 = t.min_gap.as_ref().map_or(1.0, |p| draw::sample(p, rng));
        SafeSpeed::new(b, bl, s0, reaction, dt)
    });
}
