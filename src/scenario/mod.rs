//! Scenario files: parsing, validation with errors that name the file and
//! key, and the seeded draws that turn a scenario into a [`Sim`].

mod draw;
mod realism;
pub mod schema;

pub use realism::{NoiseSpec, SafetySpec, SafetyTable};

pub use schema::*;

use crate::calibrate::inventory::Inventory;
use crate::model::{CavController, Model, VStarSource};
use crate::sim::{Kind, LeaderProfile, Sim, Topology, VehicleSpec};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt;
use std::path::{Path, PathBuf};

/// An error in a scenario, with the file and, where known, the key or the
/// line and column.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    pub file: PathBuf,
    /// `key`, or `line:column` for syntax errors.
    pub at: Option<String>,
    pub msg: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.at {
            Some(at) if at.chars().next().is_some_and(|c| c.is_ascii_digit()) => {
                write!(f, "{}:{}: {}", self.file.display(), at, self.msg)
            }
            Some(at) => write!(f, "{}: key `{}`: {}", self.file.display(), at, self.msg),
            None => write!(f, "{}: {}", self.file.display(), self.msg),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// A parsed and validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub file: ScenarioFile,
    pub path: PathBuf,
    pub name: String,
    inventory: Option<Inventory>,
    /// Draw humans from the inventory's ensembles (`humans.sampling`).
    ensemble: bool,
    design_gains: Option<crate::model::Gains>,
}

/// What a scenario becomes for one seed.
pub struct Built {
    pub sim: Sim,
    pub seed: u64,
    pub duration: f64,
    pub warmup: f64,
    pub interval: f64,
    pub trajectories: bool,
    pub plots: bool,
    pub cav_indices: Vec<usize>,
}

/// The gains section of a `design.json` written by `cavsim design`.
#[derive(serde::Deserialize)]
struct DesignFile {
    gains: crate::model::Gains,
}

impl Scenario {
    /// Read, parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: path.to_path_buf(),
            at: None,
            msg: format!("cannot read scenario: {e}"),
        })?;
        Scenario::parse(&text, path)
    }

    /// Parse and validate scenario text; `path` names it in errors and
    /// anchors its relative file references.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| {
                let (line, col) = line_col(text, s.start);
                format!("{line}:{col}")
            });
            ScenarioError {
                file: path.to_path_buf(),
                at,
                msg: e.message().trim().to_string(),
            }
        })?;
        let name = file.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        let mut sc = Scenario {
            file,
            path: path.to_path_buf(),
            name,
            inventory: None,
            ensemble: false,
            design_gains: None,
        };
        sc.validate()?;
        Ok(sc)
    }

    fn err(&self, key: &str, msg: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: self.path.clone(),
            at: Some(key.to_string()),
            msg: msg.into(),
        }
    }

    /// A path from the scenario, relative to the scenario file's folder.
    pub fn resolve(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(p)
        }
    }

    pub fn is_ring(&self) -> bool {
        matches!(self.file.road, Road::Ring { .. })
    }

    /// Total number of vehicles, the straight platoon's head included.
    pub fn vehicle_count(&self) -> usize {
        match self.file.road {
            Road::Ring { .. } => self.file.vehicles.count,
            Road::Straight => self.file.vehicles.count + 1,
        }
    }

    /// Indices that may hold a CAV (not the head of a straight platoon).
    pub fn eligible(&self) -> std::ops::Range<usize> {
        match self.file.road {
            Road::Ring { .. } => 0..self.file.vehicles.count,
            Road::Straight => 1..self.file.vehicles.count + 1,
        }
    }

    /// Number of CAVs: `count`, or `penetration` times the eligible vehicles
    /// rounded to the nearest integer (halves round up).
    pub fn cav_count(&self) -> usize {
        match &self.file.cav {
            None => 0,
            Some(c) => match (c.count, c.penetration) {
                (Some(n), _) => n,
                (None, Some(p)) => (p * self.eligible().len() as f64 + 1e-9).round() as usize,
                (None, None) => 0,
            },
        }
    }

    fn validate(&mut self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let t = &f.time;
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
        if !(f.output.interval >= t.dt - 1e-12 && f.output.interval.is_finite()) {
            return Err(self.err(
                "output.interval",
                format!(
                    "must be at least dt = {}, found {}",
                    t.dt, f.output.interval
                ),
            ));
        }
        let v = &f.vehicles;
        if v.count == 0 {
            return Err(self.err("vehicles.count", "must be at least 1"));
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
        match (&f.road, &f.leader) {
            (Road::Ring { length }, leader) => {
                if leader.is_some() {
                    return Err(self.err("leader", "a ring has no leader profile: remove [leader]"));
                }
                let lmax = v.length.max(v.cav_length.unwrap_or(v.length));
                let need = v.count as f64 * lmax;
                if *length <= need || length.is_nan() {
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
        if let Some(p) = &f.initial.perturbation {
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
        if let Some(SpeedInit::Value(s)) = f.initial.speed {
            if !(s >= 0.0 && s.is_finite()) {
                return Err(self.err("initial.speed", format!("must be >= 0, found {s}")));
            }
        }
        if let Some(LeaderProfile::Trace { file, .. }) = &f.leader {
            let path = self.resolve(file);
            let (t, vs) = read_trace(&path).map_err(|m| self.err("leader.file", m))?;
            if let Some(LeaderProfile::Trace { t: tt, v: vv, .. }) = &mut self.file.leader {
                *tt = t;
                *vv = vs;
            }
        }
        let f = &self.file;
        if let Some(LeaderProfile::Sine { period, .. }) = &f.leader {
            if *period <= 0.0 || period.is_nan() {
                return Err(self.err("leader.period", format!("must be positive, found {period}")));
            }
        }
        // humans
        let h = &f.humans;
        if let Some(inv) = &h.inventory {
            let path = self.resolve(inv);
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
            let mut inv =
                Inventory::read(&path).map_err(|e| self.err("humans.inventory", e.to_string()))?;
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
        } else {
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
        }
        let f = &self.file;
        if let Some(tau) = &f.humans.tau {
            draw::check_spec(tau, 0.0).map_err(|m| self.err("humans.tau", m))?;
        }
        if let Some(b) = &f.humans.behind_cav {
            let model = match (&self.inventory, f.humans.model.as_deref()) {
                (Some(inv), _) => inv.entries[0].params.name().to_string(),
                (None, Some(m)) => m.to_string(),
                (None, None) => unreachable!("checked above"),
            };
            draw::check_params(&model, &b.params, false)
                .map_err(|(k, m)| self.err(&format!("humans.behind_cav.params.{k}"), m))?;
            if let Some(tau) = &b.tau {
                draw::check_spec(tau, 0.0).map_err(|m| self.err("humans.behind_cav.tau", m))?;
            }
        }
        // CAVs
        if let Some(c) = &f.cav {
            match (c.count, c.penetration) {
                (Some(_), Some(_)) => {
                    return Err(self.err("cav", "give count or penetration, not both"));
                }
                (None, None) => return Err(self.err("cav", "give count or penetration")),
                (None, Some(p)) if !(0.0..=1.0).contains(&p) => {
                    return Err(
                        self.err("cav.penetration", format!("must be in [0, 1], found {p}"))
                    );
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
            match (&c.gains, &c.design) {
                (Some(_), Some(_)) => return Err(self.err("cav", "give gains or design, not both")),
                (None, None) => {
                    return Err(self.err("cav.gains", "missing: give gains or a design file"))
                }
                (Some(g), None) => {
                    for (k, x) in [("k1", g.k1), ("k2", g.k2), ("k3", g.k3)] {
                        if !x.is_finite() {
                            return Err(
                                self.err(&format!("cav.gains.{k}"), "must be a finite number")
                            );
                        }
                    }
                }
                (None, Some(d)) => {
                    let path = self.resolve(d);
                    let text = std::fs::read_to_string(&path).map_err(|e| {
                        self.err("cav.design", format!("cannot read {}: {e}", path.display()))
                    })?;
                    let design: DesignFile = serde_json::from_str(&text).map_err(|e| {
                        self.err(
                            "cav.design",
                            format!("{}: no usable `gains` object: {e}", path.display()),
                        )
                    })?;
                    self.design_gains = Some(design.gains);
                }
            }
            let c = self.file.cav.as_ref().unwrap();
            if !(c.tau >= 0.0 && c.tau.is_finite()) {
                return Err(self.err("cav.tau", format!("must be >= 0, found {}", c.tau)));
            }
            self.validate_v_star(c.v_star)?;
        }
        self.validate_realism()
    }

    fn validate_v_star(&self, src: VStarSource) -> Result<(), ScenarioError> {
        let at_least = |key: &str, x: f64, low: f64| {
            if x >= low && x.is_finite() {
                Ok(())
            } else {
                Err(self.err(
                    &format!("cav.v_star.{key}"),
                    format!("must be >= {low}, found {x}"),
                ))
            }
        };
        match src {
            VStarSource::Fixed { value } => at_least("value", value, 0.0),
            VStarSource::MeanSpeed => Ok(()),
            VStarSource::Ahead {
                count,
                range,
                delay,
                filter,
            } => {
                if count == 0 {
                    return Err(self.err("cav.v_star.count", "must be >= 1, found 0"));
                }
                if range.is_nan() || range <= 0.0 {
                    let msg = format!("must be > 0 (metres), found {range}");
                    return Err(self.err("cav.v_star.range", msg));
                }
                at_least("delay", delay, 0.0)?;
                at_least("filter", filter, 0.0)
            }
        }
    }

    /// The CAV law with its gains (target headway filled in by `build`).
    fn cav_law(&self) -> Option<CavController> {
        let c = self.file.cav.as_ref()?;
        let g = match (&c.gains, &self.design_gains) {
            (Some(g), _) => crate::model::Gains {
                k1: g.k1,
                k2: g.k2,
                k3: g.k3,
            },
            (None, Some(g)) => *g,
            _ => return None,
        };
        Some(CavController {
            k1: g.k1,
            k2: g.k2,
            k3: g.k3,
            lambda2: c.lambda2,
            lambda3: c.lambda3.unwrap_or(f64::NAN),
        })
    }

    /// Draw everything for `seed` and set up the simulation.
    pub fn build(&self, seed: u64) -> Result<Built, ScenarioError> {
        let f = &self.file;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = self.vehicle_count();
        let placement = f.cav.as_ref().map(|c| c.placement).unwrap_or_default();
        let cav_idx = draw::place(self.eligible(), self.cav_count(), placement, &mut rng);
        let mut is_cav = vec![false; n];
        for &i in &cav_idx {
            is_cav[i] = true;
        }
        let ring = self.is_ring();
        // humans directly behind a CAV (in following order) get the overrides
        let behind = f.humans.behind_cav.as_ref();
        let mut since_cav = vec![usize::MAX; n];
        if !cav_idx.is_empty() {
            for _ in 0..2 {
                for i in 0..n {
                    let lead = if i == 0 {
                        if ring {
                            n - 1
                        } else {
                            continue;
                        }
                    } else {
                        i - 1
                    };
                    since_cav[i] = if is_cav[lead] {
                        1
                    } else {
                        since_cav[lead].saturating_add(1)
                    };
                }
            }
        }
        let cav_len = f.vehicles.cav_length.unwrap_or(f.vehicles.length);
        let mut specs = Vec::with_capacity(n);
        for i in 0..n {
            let spec = if is_cav[i] {
                let c = f.cav.as_ref().unwrap();
                VehicleSpec {
                    kind: Kind::Cav,
                    model: Model::Cav(self.cav_law().unwrap()),
                    tau: c.tau,
                    length: cav_len,
                    accel_min: c.accel_min,
                    accel_max: c.accel_max,
                    x0: 0.0,
                    v0: 0.0,
                }
            } else {
                let (mut model, mut tau) = match &self.inventory {
                    Some(inv) => {
                        let e = draw::pick(&inv.entries, &mut rng);
                        if self.ensemble {
                            let m = draw::pick(&e.ensemble, &mut rng);
                            (m.params, m.tau)
                        } else {
                            (e.params, e.tau)
                        }
                    }
                    None => {
                        let name = f.humans.model.as_deref().unwrap();
                        (draw::model(name, &f.humans.params, &mut rng), 0.0)
                    }
                };
                if let Some(spec) = &f.humans.tau {
                    tau = draw::sample(spec, &mut rng).max(0.0);
                }
                if let Some(b) = behind {
                    if since_cav[i] <= b.count {
                        draw::apply_overrides(&mut model, &b.params, &mut rng);
                        if let Some(spec) = &b.tau {
                            tau = draw::sample(spec, &mut rng).max(0.0);
                        }
                    }
                }
                VehicleSpec {
                    kind: Kind::Hdv,
                    model,
                    tau,
                    length: f.vehicles.length,
                    accel_min: f.humans.accel_min,
                    accel_max: f.humans.accel_max,
                    x0: 0.0,
                    v0: 0.0,
                }
            };
            specs.push(spec);
        }
        let v_star_source = f.cav.as_ref().map(|c| c.v_star).unwrap_or_default();
        let topology = match &f.road {
            Road::Ring { length } => Topology::Ring { length: *length },
            Road::Straight => Topology::Straight {
                leader: f.leader.clone().unwrap(),
            },
        };
        self.initial_state(&mut specs, &topology, v_star_source)?;
        let mut sim = Sim::new(topology, specs, f.time.dt, f.time.update, v_star_source);
        self.attach_realism(&mut sim, seed);
        Ok(Built {
            sim,
            seed,
            duration: f.time.duration,
            warmup: f.time.warmup,
            interval: f.output.interval,
            trajectories: f.output.trajectories,
            plots: f.output.plots,
            cav_indices: cav_idx,
        })
    }

    /// Initial positions and speeds (and the CAVs' default target headway).
    fn initial_state(
        &self,
        specs: &mut [VehicleSpec],
        topology: &Topology,
        vsrc: VStarSource,
    ) -> Result<(), ScenarioError> {
        let n = specs.len();
        let init = &self.file.initial;
        let lead_len = |i: usize| specs[if i == 0 { n - 1 } else { i - 1 }].length;
        let fixed_vstar = vsrc.fixed();
        // equilibrium headway of vehicle i at common speed v, if it has one
        let eq_h = |specs: &[VehicleSpec], i: usize, v: f64| -> Option<f64> {
            match &specs[i].model {
                Model::Cav(c) if c.lambda3.is_nan() || c.k1 == 0.0 => None,
                m => m.equilibrium_headway(v, lead_len(i), fixed_vstar.unwrap_or(v)),
            }
        };
        let first = if matches!(topology, Topology::Ring { .. }) {
            0
        } else {
            1
        };
        let mean_eq = |specs: &[VehicleSpec], v: f64| -> Option<f64> {
            let mut s = 0.0;
            let mut c = 0;
            for i in first..n {
                if let Some(h) = eq_h(specs, i, v) {
                    s += h;
                    c += 1;
                }
            }
            (c > 0).then(|| s / c as f64)
        };
        let (v_common, heads): (f64, Vec<f64>) = match topology {
            Topology::Ring { length } => {
                let target = length / n as f64;
                let v = match &init.speed {
                    Some(SpeedInit::Value(v)) => *v,
                    // no vehicle has an equilibrium law (only gap-free CAVs):
                    // the speed the scenario's humans would have
                    _ if (0..n).all(|i| eq_h(specs, i, 1.0).is_none()) => match fixed_vstar {
                        Some(v) => v,
                        None => self.reference_human_speed(target),
                    },
                    _ => solve_speed(|v| mean_eq(specs, v), target),
                };
                let equilibrium = init.spacing == Some(Spacing::Named(SpacingRule::Equilibrium));
                let heads = (0..n)
                    .map(|i| {
                        if equilibrium {
                            eq_h(specs, i, v)
                                .or_else(|| mean_eq(specs, v))
                                .unwrap_or(target)
                        } else {
                            target
                        }
                    })
                    .collect::<Vec<f64>>();
                // equilibrium headways are rescaled to close the ring exactly
                let total: f64 = heads.iter().sum();
                (v, heads.iter().map(|h| h * length / total).collect())
            }
            Topology::Straight { leader } => {
                let v = match &init.speed {
                    Some(SpeedInit::Value(v)) => *v,
                    _ => leader.initial_speed(),
                };
                let heads = (0..n)
                    .map(|i| match init.spacing {
                        Some(Spacing::Headway(h)) => Ok(h),
                        _ if i == 0 => Ok(f64::INFINITY),
                        _ => eq_h(specs, i, v)
                            .or_else(|| mean_eq(specs, v))
                            .ok_or_else(|| {
                                self.err(
                                    "initial.spacing",
                                    format!("no equilibrium headway exists at the leader's speed {v} m/s: give a headway in metres"),
                                )
                            }),
                    })
                    .collect::<Result<Vec<f64>, _>>()?;
                (v, heads)
            }
        };
        for (i, s) in specs.iter_mut().enumerate() {
            if let Model::Cav(c) = &mut s.model {
                if c.lambda3.is_nan() {
                    let h = if i == 0 && first == 1 { 0.0 } else { heads[i] };
                    c.lambda3 = h - c.lambda2 * v_common;
                }
            }
        }
        specs[0].x0 = 0.0;
        for i in 1..n {
            specs[i].x0 = specs[i - 1].x0 - heads[i];
        }
        for s in specs.iter_mut() {
            s.v0 = v_common;
        }
        if let Some(p) = &init.perturbation {
            specs[p.vehicle].x0 += p.dx;
            specs[p.vehicle].v0 = (specs[p.vehicle].v0 + p.dv).max(0.0);
        }
        Ok(())
    }
}

impl Scenario {
    /// Equilibrium speed at headway `h` of the scenario's typical human: the
    /// mean over the inventory, or the central value of each parameter.
    fn reference_human_speed(&self, h: f64) -> f64 {
        let l = self.file.vehicles.length;
        if let Some(inv) = &self.inventory {
            let s: f64 = inv
                .entries
                .iter()
                .map(|e| e.params.equilibrium_speed(h, l, 0.0))
                .sum();
            return s / inv.entries.len() as f64;
        }
        let central: std::collections::BTreeMap<String, ParamSpec> = self
            .file
            .humans
            .params
            .iter()
            .map(|(k, p)| {
                let c = match p {
                    ParamSpec::Fixed(x) => *x,
                    ParamSpec::Dist(Dist::Normal { mean, min, max, .. }) => mean.clamp(*min, *max),
                    ParamSpec::Dist(Dist::Uniform { low, high }) => 0.5 * (low + high),
                    ParamSpec::Dist(Dist::Lognormal { median, .. }) => *median,
                };
                (k.clone(), ParamSpec::Fixed(c))
            })
            .collect();
        let name = self.file.humans.model.as_deref().unwrap_or("fvdm");
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        draw::model(name, &central, &mut rng).equilibrium_speed(h, l, 0.0)
    }
}

/// The common speed at which the mean equilibrium headway equals `target`,
/// by bisection (the headway grows with speed for every law here). Falls
/// back to the ends of the speed range when no such speed exists.
fn solve_speed(mean_eq: impl Fn(f64) -> Option<f64>, target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    // largest speed with a defined mean headway
    let mut probe = 1.0;
    while probe < 200.0 && mean_eq(probe).is_some() {
        hi = probe;
        probe *= 1.5;
    }
    let mut step = probe - hi;
    for _ in 0..60 {
        step *= 0.5;
        if mean_eq(hi + step).is_some() {
            hi += step;
        }
    }
    match (mean_eq(lo), mean_eq(hi)) {
        (Some(h0), _) if h0 >= target => return 0.0,
        (_, Some(h1)) if h1 <= target => return hi,
        (None, _) => return 0.0,
        _ => {}
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        match mean_eq(mid) {
            Some(h) if h < target => lo = mid,
            _ => hi = mid,
        }
    }
    0.5 * (lo + hi)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map(|p| offset - p).unwrap_or(offset + 1);
    (line, col)
}

/// A leader speed trace: CSV with a header and columns `t,v` (s, m/s).
pub fn read_trace(path: &Path) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut rdr =
        csv::Reader::from_path(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let headers = rdr
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim() == name)
            .ok_or_else(|| format!("{}: no column `{name}` in the header", path.display()))
    };
    let (ct, cv) = (col("t")?, col("v")?);
    let (mut ts, mut vs) = (Vec::new(), Vec::new());
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| format!("{}:{line}: {e}", path.display()))?;
        let get = |c: usize, name: &str| -> Result<f64, String> {
            rec.get(c)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    format!("{}:{line}: column `{name}` is not a number", path.display())
                })
        };
        let (t, v) = (get(ct, "t")?, get(cv, "v")?);
        if let Some(&last) = ts.last() {
            if t <= last {
                return Err(format!(
                    "{}:{line}: time {t} is not after {last}",
                    path.display()
                ));
            }
        }
        if v < 0.0 {
            return Err(format!("{}:{line}: negative speed {v}", path.display()));
        }
        ts.push(t);
        vs.push(v);
    }
    if ts.is_empty() {
        return Err(format!("{}: the trace has no rows", path.display()));
    }
    Ok((ts, vs))
}
