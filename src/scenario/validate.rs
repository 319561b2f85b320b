//! Validation of a parsed scenario, one function per section. The sections
//! are checked in the order of `validate` below, and a file with several
//! mistakes reports the first in that order (each file of
//! `tests/bad_scenarios/` names the message it expects).
//!
//! Validation also completes the scenario from the files it names: the
//! leader's trace, the driver inventory and the design's gains.

use super::draw;
use super::load;
use super::schema::*;
use super::{Scenario, ScenarioError};
use crate::model::{VStarSource, MAX_REACTION_DELAY};
use crate::sim::LeaderProfile;

/// The most vehicles a scenario may hold (the engine is measured up to
/// 100,000; docs/architecture.md, "Limits").
pub const MAX_VEHICLES: usize = 1_000_000;
/// The most steps a run may take.
pub const MAX_STEPS: u64 = 100_000_000;
/// The most trajectory rows (vehicles times samples) a run may hold: about
/// 1 GB in memory.
pub const MAX_TRAJECTORY_ROWS: u64 = 20_000_000;

impl Scenario {
    pub(super) fn validate(&mut self) -> Result<(), ScenarioError> {
        self.validate_name()?;
        self.validate_time()?;
        self.validate_vehicles()?;
        self.validate_road()?;
        self.validate_initial()?;
        self.validate_leader()?;
        self.validate_humans()?;
        self.validate_cav()?;
        self.validate_realism()
    }

    /// The name picks the default output folder (`out/<name>`), so it
    /// must be one plain folder name: never a path out of `results/`.
    fn validate_name(&self) -> Result<(), ScenarioError> {
        let n = &self.name;
        let plain = !n.is_empty() && n != "." && n != ".." && !n.contains(['/', '\\', '\0']);
        if plain {
            return Ok(());
        }
        Err(self.err(
            "name",
            format!("must be a plain folder name (no path separators, not empty, `.` or `..`), found {n:?}"),
        ))
    }

    fn validate_time(&self) -> Result<(), ScenarioError> {
        let t = &self.file.time;
        if !(t.dt > 0.0 && t.dt.is_finite()) {
            return Err(self.err(
                "time.dt",
                format!("must be a positive number of seconds, found {}", t.dt),
            ));
        }
        if !(t.duration > 0.0 && t.duration.is_finite()) {
            return Err(self.err(
                "time.duration",
                format!("must be positive, found {}", t.duration),
            ));
        }
        if !(t.warmup >= 0.0 && t.warmup < t.duration) {
            return Err(self.err(
                "time.warmup",
                format!(
                    "must be in [0, duration = {}), found {}",
                    t.duration, t.warmup
                ),
            ));
        }
        let steps = t.duration / t.dt;
        if steps > MAX_STEPS as f64 {
            let msg = format!(
                "{:.3e} steps of dt = {} s: at most {MAX_STEPS} steps are run (shorten the run or lengthen dt)",
                steps, t.dt
            );
            return Err(self.err("time.duration", msg));
        }
        if t.dt > t.duration {
            let msg = format!("must not exceed duration = {}, found {}", t.duration, t.dt);
            return Err(self.err("time.dt", msg));
        }
        let interval = self.file.output.interval;
        if !(interval >= t.dt - 1e-12 && interval.is_finite()) {
            return Err(self.err(
                "output.interval",
                format!("must be at least dt = {}, found {}", t.dt, interval),
            ));
        }
        // a sample interval longer than the measured window leaves no sample
        // for the speed statistics (they would read 0)
        let window = t.duration - t.warmup;
        if interval > window + 1e-9 {
            let msg = format!(
                "must not exceed the measured window duration - warmup = {window}, found {interval}"
            );
            return Err(self.err("output.interval", msg));
        }
        Ok(())
    }

    fn validate_vehicles(&self) -> Result<(), ScenarioError> {
        let v = &self.file.vehicles;
        if v.count == 0 || v.count > MAX_VEHICLES {
            let msg = format!("must be in [1, {MAX_VEHICLES}], found {}", v.count);
            return Err(self.err("vehicles.count", msg));
        }
        // trajectories are held in memory until the run ends
        let out = &self.file.output;
        let rows = (self.file.time.duration / out.interval + 1.0) * self.vehicle_count() as f64;
        if out.trajectories && rows > MAX_TRAJECTORY_ROWS as f64 {
            let msg = format!(
                "trajectories would hold {rows:.3e} rows (vehicles times samples), at most {MAX_TRAJECTORY_ROWS}: \
                 lengthen output.interval or set output.trajectories = false"
            );
            return Err(self.err("output.trajectories", msg));
        }
        if !(v.length > 0.0 && v.length.is_finite()) {
            return Err(self.err(
                "vehicles.length",
                format!("must be positive, found {}", v.length),
            ));
        }
        if let Some(l) = v.cav_length {
            if !(l > 0.0 && l.is_finite()) {
                return Err(self.err(
                    "vehicles.cav_length",
                    format!("must be positive, found {l}"),
                ));
            }
        }
        Ok(())
    }

    /// The road against its leader and the initial spacing it allows.
    fn validate_road(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let v = &f.vehicles;
        match (&f.road, &f.leader) {
            (Road::Ring { length }, leader) => {
                if leader.is_some() {
                    return Err(self.err("leader", "a ring has no leader profile: remove [leader]"));
                }
                let lmax = v.length.max(v.cav_length.unwrap_or(v.length));
                let need = v.count as f64 * lmax;
                if !length.is_finite() {
                    return Err(self.err(
                        "road.length",
                        format!("must be a finite length, found {length}"),
                    ));
                }
                if *length <= need {
                    return Err(self.err(
                        "road.length",
                        format!(
                            "a ring of {length} m is too short for {} vehicles of {lmax} m (they need more than {need} m)",
                            v.count
                        ),
                    ));
                }
                if let Some(Spacing::Headway(_)) = f.initial.spacing {
                    return Err(self.err(
                        "initial.spacing",
                        "on a ring the spacing is \"uniform\" or \"equilibrium\", not a number",
                    ));
                }
            }
            (Road::Straight, None) => {
                return Err(self.err("leader", "a straight road needs a [leader] profile"));
            }
            (Road::Straight, Some(_)) => {
                if let Some(Spacing::Named(SpacingRule::Uniform)) = f.initial.spacing {
                    return Err(self.err(
                        "initial.spacing",
                        "on a straight road give a headway in metres or \"equilibrium\"",
                    ));
                }
                if let Some(Spacing::Headway(h)) = f.initial.spacing {
                    if h <= v.length || h.is_nan() {
                        return Err(self.err(
                            "initial.spacing",
                            format!(
                                "a headway of {h} m is not longer than a vehicle ({} m)",
                                v.length
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The perturbation's vehicle and the initial speed (the spacing is
    /// checked with the road).
    fn validate_initial(&self) -> Result<(), ScenarioError> {
        let init = &self.file.initial;
        if let Some(p) = &init.perturbation {
            for (k, x) in [("dx", p.dx), ("dv", p.dv)] {
                if !x.is_finite() {
                    let key = format!("initial.perturbation.{k}");
                    return Err(self.err(&key, format!("must be a finite number, found {x}")));
                }
            }
            if p.vehicle >= self.vehicle_count() {
                return Err(self.err(
                    "initial.perturbation.vehicle",
                    format!(
                        "there is no vehicle {} (ids are 0..{})",
                        p.vehicle,
                        self.vehicle_count() - 1
                    ),
                ));
            }
        }
        if let Some(SpeedInit::Value(s)) = init.speed {
            if !(s >= 0.0 && s.is_finite()) {
                return Err(self.err("initial.speed", format!("must be >= 0, found {s}")));
            }
        }
        Ok(())
    }

    /// Reads a trace leader's file into the profile (once: a variant's
    /// trace is already read, or given).
    fn validate_leader(&mut self) -> Result<(), ScenarioError> {
        if let Some(LeaderProfile::Trace { file, t, .. }) = &self.file.leader {
            if !t.is_empty() {
                return Ok(());
            }
            let path = self.resolve(file);
            let (t, vs) = load::read_trace(&path).map_err(|m| self.err("leader.file", m))?;
            if let Some(LeaderProfile::Trace { t: tt, v: vv, .. }) = &mut self.file.leader {
                *tt = t;
                *vv = vs;
            }
        }
        match &self.file.leader {
            Some(p) => p
                .check()
                .map_err(|(k, m)| self.err(&format!("leader.{k}"), m)),
            None => Ok(()),
        }
    }

    /// The humans' law (an inventory, or a model with its parameters), their
    /// delay and the overrides behind a CAV.
    fn validate_humans(&mut self) -> Result<(), ScenarioError> {
        let inventory = self.file.humans.inventory.as_ref().map(|p| self.resolve(p));
        match inventory {
            // read once: a variant keeps its drivers
            Some(_) if self.inventory.is_some() => {}
            Some(path) => self.validate_inventory(&path)?,
            None => self.validate_human_law()?,
        }
        let h = &self.file.humans;
        if let Some(tau) = &h.tau {
            draw::check_delay(tau).map_err(|m| self.err("humans.tau", m))?;
        }
        self.check_bounds("humans", h.accel_min, h.accel_max)?;
        if let Some(b) = &h.behind_cav {
            let model = match (&self.inventory, h.model.as_deref()) {
                (Some(inv), _) => inv.entries[0].params.name().to_string(),
                (None, Some(m)) => m.to_string(),
                (None, None) => unreachable!("checked above"),
            };
            draw::check_params(&model, &b.params, false)
                .map_err(|(k, m)| self.err(&format!("humans.behind_cav.params.{k}"), m))?;
            if let Some(tau) = &b.tau {
                draw::check_delay(tau).map_err(|m| self.err("humans.behind_cav.tau", m))?;
            }
        }
        Ok(())
    }

    /// Reads `humans.inventory`, keeps its stable drivers if asked and
    /// checks the sampling.
    fn validate_inventory(&mut self, path: &std::path::Path) -> Result<(), ScenarioError> {
        let h = &self.file.humans;
        if !path.exists() {
            return Err(self.err(
                "humans.inventory",
                format!("file not found: {}", path.display()),
            ));
        }
        if h.model.is_some() || !h.params.is_empty() {
            return Err(self.err(
                "humans.inventory",
                "give either an inventory or model and params, not both",
            ));
        }
        let mut inv = load::read_inventory(path).map_err(|m| self.err("humans.inventory", m))?;
        if h.stable_only {
            let all = inv.entries.len();
            inv.entries.retain(|e| e.tau < e.gains.delay_margin());
            if inv.entries.is_empty() {
                return Err(self.err(
                    "humans.stable_only",
                    format!(
                        "none of the {all} drivers of {} is locally stable",
                        path.display()
                    ),
                ));
            }
        }
        match h.sampling.as_deref() {
            None | Some("best") => {}
            Some("ensemble") => {
                if let Some(e) = inv.entries.iter().find(|e| e.ensemble.is_empty()) {
                    return Err(self.err(
                        "humans.sampling",
                        format!(
                            "driver {} of {} has no ensemble: calibrate with --restarts K (K > 1), or sample the best fits",
                            e.pair_id,
                            path.display()
                        ),
                    ));
                }
                if h.stable_only {
                    for e in &mut inv.entries {
                        e.ensemble.retain(|m| m.within_delay_margin);
                    }
                    inv.entries.retain(|e| !e.ensemble.is_empty());
                }
                self.ensemble = true;
            }
            Some(other) => {
                return Err(self.err(
                    "humans.sampling",
                    format!("expected \"best\" or \"ensemble\", found \"{other}\""),
                ))
            }
        }
        self.inventory = Some(inv);
        Ok(())
    }

    /// `humans.model` and its parameters, when there is no inventory.
    fn validate_human_law(&self) -> Result<(), ScenarioError> {
        let h = &self.file.humans;
        let model = h.model.as_deref().ok_or_else(|| {
            self.err(
                "humans.model",
                "missing: give a model (fvdm, ovm, idm, krauss) or an inventory",
            )
        })?;
        draw::check_params(model, &h.params, true).map_err(|(k, m)| {
            let key = if k.is_empty() {
                "humans.model".into()
            } else {
                format!("humans.params.{k}")
            };
            self.err(&key, m)
        })?;
        // the emergency deceleration must allow the law's own braking
        if model == "krauss" {
            if let Some(d) = draw::largest(&h.params, "decel") {
                if h.accel_min > -d {
                    return Err(self.err(
                        "humans.accel_min",
                        format!(
                            "a Krauss driver brakes at up to decel = {d} m/s^2 in normal driving, so the \
                             emergency bound accel_min must be at most -{d}, found {}",
                            h.accel_min
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// How many CAVs, their gains (inline or from a design file), delay and
    /// `v*` source.
    fn validate_cav(&mut self) -> Result<(), ScenarioError> {
        let Some(c) = &self.file.cav else {
            return Ok(());
        };
        match (c.count, c.penetration) {
            (Some(_), Some(_)) => {
                return Err(self.err("cav", "give count or penetration, not both"));
            }
            (None, None) => return Err(self.err("cav", "give count or penetration")),
            (None, Some(p)) if !(0.0..=1.0).contains(&p) => {
                return Err(self.err("cav.penetration", format!("must be in [0, 1], found {p}")));
            }
            _ => {}
        }
        let n = self.cav_count();
        let eligible = self.eligible().len();
        if n > eligible {
            return Err(self.err(
                "cav.count",
                format!("{n} CAVs do not fit among {eligible} vehicles"),
            ));
        }
        self.validate_gains()?;
        let c = self.file.cav.as_ref().unwrap();
        if !(0.0..=MAX_REACTION_DELAY).contains(&c.tau) {
            return Err(self.err(
                "cav.tau",
                format!("must be in [0, {MAX_REACTION_DELAY}] s, found {}", c.tau),
            ));
        }
        self.check_bounds("cav", c.accel_min, c.accel_max)?;
        self.validate_v_star(c.v_star)
    }

    /// Acceleration bounds that hold a steady speed: `min <= 0 <= max`, in
    /// order, not NaN (the defaults are the infinities: no bound).
    fn check_bounds(&self, table: &str, lo: f64, hi: f64) -> Result<(), ScenarioError> {
        if lo > 0.0 || lo.is_nan() {
            let m = format!("must be <= 0 (a vehicle must be able to keep its speed), found {lo}");
            return Err(self.err(&format!("{table}.accel_min"), m));
        }
        if hi < 0.0 || hi.is_nan() {
            let m = format!("must be >= 0 (a vehicle must be able to keep its speed), found {hi}");
            return Err(self.err(&format!("{table}.accel_max"), m));
        }
        Ok(())
    }

    /// `cav.gains` or `cav.design`, the design's gains read into the
    /// scenario.
    fn validate_gains(&mut self) -> Result<(), ScenarioError> {
        let c = self.file.cav.as_ref().unwrap();
        match (&c.gains, &c.design) {
            (Some(_), Some(_)) => Err(self.err("cav", "give gains or design, not both")),
            (None, None) => Err(self.err("cav.gains", "missing: give gains or a design file")),
            (Some(g), None) => crate::model::check_cav_gains([g.k1, g.k2, g.k3])
                .map_err(|(k, m)| self.err(&format!("cav.gains.{k}"), m)),
            (None, Some(_)) if self.design_gains.is_some() => Ok(()),
            (None, Some(d)) => {
                let path = self.resolve(d);
                let gains = load::read_design(&path).map_err(|m| self.err("cav.design", m))?;
                self.design_gains = Some(gains);
                Ok(())
            }
        }
    }

    fn validate_v_star(&self, src: VStarSource) -> Result<(), ScenarioError> {
        src.check()
            .map_err(|(key, msg)| self.err(&format!("cav.v_star.{key}"), msg))
    }
}
