//! Scenario files: parsing, validation with errors that name the file and
//! key, and the seeded draws that turn a scenario into a [`Sim`].
//!
//! One job per file: `load` reads files (the scenario, and the inventory,
//! design and trace files it names), `validate` checks a parsed file one
//! section at a time, `build` draws the vehicles for a seed and places them;
//! `draw` holds the distributions and `realism` the safety rule and noise.
//! This file holds the types they share and the entry points.

mod build;
mod draw;
mod equilibria;
mod load;
mod realism;
pub mod schema;
mod validate;

pub use realism::{NoiseSpec, SafetySpec, SafetyTable};

pub use schema::*;

pub use crate::data::trace::read_trace;
pub use load::read_design;

use crate::inventory::Inventory;
use crate::sim::Sim;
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
    /// The file as validated: read through [`Scenario::file`], changed only
    /// by the variants (`with_penetration`, ...), which validate again.
    file: ScenarioFile,
    pub path: PathBuf,
    pub name: String,
    inventory: Option<Inventory>,
    /// Draw humans from the inventory's ensembles (`humans.sampling`).
    ensemble: bool,
    design_gains: Option<crate::model::Gains>,
}

/// A scenario instance: the simulation drawn for one seed, and how to run
/// it.
pub struct Instance {
    pub sim: Sim,
    pub seed: u64,
    pub duration: f64,
    pub warmup: f64,
    pub interval: f64,
    pub trajectories: bool,
    pub plots: bool,
    pub cav_indices: Vec<usize>,
}

impl Scenario {
    /// Read, parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = load::read_text(path)?;
        Scenario::parse(&text, path)
    }

    /// Parse and validate scenario text; `path` names it in errors and
    /// anchors its relative file references.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let file = load::parse_toml(text, path)?;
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

    /// The scenario file as validated.
    pub fn file(&self) -> &ScenarioFile {
        &self.file
    }

    /// `self` changed by `edit` and validated again; side files already
    /// read (inventory, design, leader trace) are not read again.
    fn variant(&self, edit: impl FnOnce(&mut ScenarioFile)) -> Result<Scenario, ScenarioError> {
        let mut sc = self.clone();
        edit(&mut sc.file);
        sc.validate()?;
        Ok(sc)
    }

    /// A sweep's grid point: CAVs at `rate` of the eligible vehicles,
    /// placed by `placement`.
    pub fn with_penetration(
        &self,
        rate: f64,
        placement: Placement,
    ) -> Result<Scenario, ScenarioError> {
        if self.file.cav.is_none() {
            return Err(self.err(
                "cav",
                "a sweep needs a [cav] section with the CAVs' gains (count and penetration are set by the sweep)",
            ));
        }
        self.variant(|f| {
            let c = f.cav.as_mut().expect("checked above");
            (c.count, c.penetration, c.placement) = (None, Some(rate), placement);
        })
    }

    /// The same road and humans without CAVs (their places go to humans).
    pub fn without_cavs(&self) -> Result<Scenario, ScenarioError> {
        self.variant(|f| f.cav = None)
    }

    /// Stepped as SUMO steps its drivers: the Euler update, and unbounded
    /// decelerations bounded at SUMO's emergency deceleration.
    pub fn with_sumo_compat(&self, emergency_decel: f64) -> Result<Scenario, ScenarioError> {
        self.variant(|f| {
            f.time.update = crate::sim::UpdateRule::Euler;
            if !f.humans.accel_min.is_finite() {
                f.humans.accel_min = -emergency_decel;
            }
            if let Some(c) = f.cav.as_mut() {
                if !c.accel_min.is_finite() {
                    c.accel_min = -emergency_decel;
                }
            }
        })
    }

    /// A straight platoon of `followers` behind a head driving `leader`.
    pub fn with_leader(
        &self,
        leader: crate::sim::LeaderProfile,
        followers: usize,
    ) -> Result<Scenario, ScenarioError> {
        self.variant(|f| {
            f.leader = Some(leader);
            f.vehicles.count = followers;
        })
    }

    fn err(&self, key: &str, msg: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: self.path.clone(),
            at: Some(key.to_string()),
            msg: msg.into(),
        }
    }

    /// The files the scenario reads besides itself, each with the key that
    /// names it, resolved.
    pub fn side_files(&self) -> Vec<(&'static str, PathBuf)> {
        let f = &self.file;
        let mut v = Vec::new();
        if let Some(p) = &f.humans.inventory {
            v.push(("humans.inventory", self.resolve(p)));
        }
        if let Some(d) = f.cav.as_ref().and_then(|c| c.design.as_ref()) {
            v.push(("cav.design", self.resolve(d)));
        }
        if let Some(crate::sim::LeaderProfile::Trace { file, .. }) = &f.leader {
            v.push(("leader.file", self.resolve(file)));
        }
        v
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
}
