//! `cavsim sumo compare`: the scenario's IDM or Krauss humans run natively in SUMO and
//! in cavsim from the same initial state; the two runs are compared.

use super::files::{self, Driver, Options};
use super::locate::SumoInstall;
use super::records::{self, Agreement, Records};
use super::{fcd, process};
use crate::model::Model;
use crate::scenario::Scenario;
use crate::sim::metrics::Summary;
use crate::sim::UpdateRule;
use anyhow::{bail, Context};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Digits of SUMO's FCD output in `compare`.
pub const FCD_PRECISION: u32 = 8;

/// Make a scenario's humans update as SUMO does: Euler with the new speed,
/// and the speed change bounded below by SUMO's emergency deceleration (the
/// upper bound `accel` is never exceeded by the IDM law itself, and the
/// Krauss law, SUMO's speed law, holds every other bound of SUMO's).
pub fn apply_sumo_compat(sc: &mut Scenario) {
    sc.file.time.update = UpdateRule::Euler;
    if !sc.file.humans.accel_min.is_finite() {
        sc.file.humans.accel_min = -files::DEFAULT_EMERGENCY_DECEL;
    }
    if let Some(c) = sc.file.cav.as_mut() {
        if !c.accel_min.is_finite() {
            c.accel_min = -files::DEFAULT_EMERGENCY_DECEL;
        }
    }
}

/// SUMO's lanes as the engine's look-ahead (`--sumo-compat`): SUMO's drivers
/// react to the rear-most vehicle of every lane in view, not to their leader
/// alone (`sim::LaneView`, results/sumo.md).
pub fn lane_view(layout: &files::RingLayout) -> crate::sim::LaneView {
    crate::sim::LaneView {
        ring: layout.ring,
        length: layout.length,
        edges: layout.edges,
        edge_len: layout.edge_len,
        phi: layout.phi,
    }
}

/// Refuse a scenario whose humans SUMO cannot drive natively, or not as
/// cavsim would.
pub fn check_sumo_humans(sc: &Scenario, sim: &crate::sim::Sim, mode: &str) -> anyhow::Result<()> {
    if let Some(tau) = &sc.file.humans.tau {
        if *tau != crate::scenario::ParamSpec::Fixed(0.0) {
            bail!(
                "{}: key `humans.tau`: SUMO's IDM and Krauss have no reaction delay, so `cavsim sumo {mode}` needs \
                 humans.tau = 0 (or no humans.tau); use `cavsim sumo mirror` to push delayed drivers into SUMO",
                sc.path.display()
            );
        }
    }
    // the head of a straight platoon drives its profile over TraCI
    let first = if sc.is_ring() { 0 } else { 1 };
    for i in first..sim.n {
        if sim.kind[i] != crate::sim::Kind::Hdv {
            continue;
        }
        let m = sim.model(i);
        let v_max = match m {
            Model::Idm(p) => p.v0,
            Model::Krauss(k) => k.max_speed,
            _ => bail!(
                "{}: the humans use the {} law, which SUMO does not have (it has IDM and Krauss, no FVDM/OVM): \
                 `cavsim sumo {mode}` needs `[humans] model = \"idm\"` or `\"krauss\"`; use `cavsim sumo mirror` \
                 to push cavsim's trajectories into SUMO instead",
                sc.path.display(),
                m.name().to_uppercase()
            ),
        };
        // SUMO refuses to insert a vehicle faster than its maximum speed
        if sim.v[i] > v_max {
            bail!(
                "{}: key `initial.speed`: vehicle {i} starts at {} m/s, above its maximum speed {v_max} m/s, \
                 which SUMO refuses",
                sc.path.display(),
                sim.v[i]
            );
        }
    }
    // cavsim's safety rule and driver noise are not SUMO's (docs/safety.md)
    if sc.file.humans.safety != crate::scenario::SafetySpec::None || sc.file.humans.noise.is_some()
    {
        bail!(
            "{}: key `humans.safety`/`humans.noise`: SUMO's humans have neither cavsim's safety rule nor its \
             noise, so `cavsim sumo {mode}` needs humans.safety = \"none\" and no humans.noise; use \
             `cavsim sumo mirror` to push such drivers into SUMO",
            sc.path.display()
        );
    }
    Ok(())
}

/// What `mode` would refuse about a scenario, checked before SUMO is
/// looked for: non-ring roads, and (compare, couple) humans SUMO lacks.
pub fn precheck(sc: &Scenario, seed: Option<u64>, mode: &str) -> anyhow::Result<()> {
    let b = sc.build(seed.unwrap_or(sc.file.seed))?;
    if mode == "mirror" {
        return Ok(());
    }
    check_sumo_humans(sc, &b.sim, mode)
}

#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub scenario: String,
    pub scenario_file: String,
    pub sumo_version: String,
    pub sumo_binary: String,
    pub sumo_compat: bool,
    /// cavsim's update rule in this comparison.
    pub update: UpdateRule,
    pub seed: u64,
    pub dt: f64,
    pub duration: f64,
    pub vehicles: usize,
    /// Vehicles present in SUMO's records, fewest and most.
    pub sumo_vehicles_min: usize,
    pub sumo_vehicles_max: usize,
    pub fcd_precision: u32,
    /// Over all vehicles and recorded steps (m/s, m).
    pub speed_rmse: f64,
    pub position_rmse: f64,
    pub speed_max_abs: f64,
    pub position_max_abs: f64,
    pub records: usize,
    pub per_vehicle: Vec<records::VehicleAgreement>,
    pub cavsim: Summary,
    pub sumo: Summary,
}

#[derive(Debug)]
pub struct CompareOutput {
    pub comparison: Comparison,
    pub out: PathBuf,
}

/// Run the comparison and write `comparison.json`, both runs' trajectories,
/// `speeds_overlay.svg` and the SUMO files into `out`.
pub fn compare(
    sc: &Scenario,
    seed: Option<u64>,
    sumo_compat: bool,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<CompareOutput> {
    let mut sc = sc.clone();
    if sumo_compat {
        apply_sumo_compat(&mut sc);
    }
    let seed = seed.unwrap_or(sc.file.seed);
    let mut built = sc.build(seed)?;
    if !built.cav_indices.is_empty() {
        bail!(
            "{}: `cavsim sumo compare` runs human drivers only and this scenario has {} CAV(s): use `cavsim sumo couple`",
            sc.path.display(),
            built.cav_indices.len()
        );
    }
    check_sumo_humans(&sc, &built.sim, "compare")?;
    if !sc.is_ring() {
        return compare_straight(&sc, seed, sumo_compat, sumo, out);
    }
    let n = built.sim.n;
    let drivers = vec![Driver::Sumo; n];
    let emergency = files::emergency_decels(&sc, &built.sim);
    let opt = Options {
        // one step past the end so that SUMO records the state at `duration`
        end: built.duration + built.sim.dt,
        fcd: true,
        emissions: false,
        precision: FCD_PRECISION,
        seed,
    };
    let dir = out.join("sumo");
    let w = files::write_ring(&dir, &sc.name, &built.sim, &drivers, &emergency, sumo, &opt)?;
    let mut template = sc.build(seed)?.sim;
    if sumo_compat {
        built.sim.set_lane_view(Some(lane_view(&w.layout)));
    }

    process::run_plain(sumo, &w.cfg, Duration::from_secs(3600))
        .with_context(|| format!("running SUMO on {}", w.cfg.display()))?;
    let f = fcd::read(w.fcd.as_ref().unwrap(), n, &w.layout)?;
    let sumo_rec = Records {
        t: f.t.clone(),
        x: f.x.clone(),
        v: f.v.clone(),
    };
    if sumo_rec.is_empty() {
        bail!(
            "SUMO wrote no records to {}",
            w.fcd.as_ref().unwrap().display()
        );
    }

    let (cav_summary, cav_rec) = records::run_cavsim(
        &mut built.sim,
        built.duration,
        built.warmup,
        built.interval,
        seed,
    );
    let sumo_summary = records::summarize(
        &mut template,
        &sumo_rec,
        &w.layout,
        built.warmup,
        built.interval,
        seed,
        built.duration,
    );
    let ag: Agreement = records::agreement(&cav_rec, &sumo_rec, &w.layout);
    let comparison = Comparison {
        scenario: sc.name.clone(),
        scenario_file: sc.path.display().to_string(),
        sumo_version: sumo.version.clone(),
        sumo_binary: sumo.sumo.display().to_string(),
        sumo_compat,
        update: sc.file.time.update,
        seed,
        dt: built.sim.dt,
        duration: built.duration,
        vehicles: n,
        sumo_vehicles_min: f.count.iter().copied().min().unwrap_or(0),
        sumo_vehicles_max: f.count.iter().copied().max().unwrap_or(0),
        fcd_precision: FCD_PRECISION,
        speed_rmse: ag.speed_rmse,
        position_rmse: ag.position_rmse,
        speed_max_abs: ag.speed_max_abs,
        position_max_abs: ag.position_max_abs,
        records: ag.records,
        per_vehicle: ag.per_vehicle,
        cavsim: cav_summary,
        sumo: sumo_summary,
    };
    crate::report::write_json(&out.join("comparison.json"), &comparison)?;
    crate::report::write_atomic(
        &out.join("cavsim_trajectories.csv"),
        cav_rec.csv().as_bytes(),
    )?;
    crate::report::write_atomic(
        &out.join("sumo_trajectories.csv"),
        sumo_rec.csv().as_bytes(),
    )?;
    if built.plots {
        records::overlay_plot(
            &out.join("speeds_overlay.svg"),
            "Speeds: cavsim and SUMO",
            ("cavsim", &cav_rec),
            ("SUMO", &sumo_rec),
        )?;
    }
    Ok(CompareOutput {
        comparison,
        out: out.to_path_buf(),
    })
}

/// A straight platoon: SUMO cannot drive the head's profile by itself, so
/// the run goes through the coupling loop (head over TraCI, followers by
/// SUMO's IDM) and is compared with cavsim's run.
fn compare_straight(
    sc: &Scenario,
    seed: u64,
    sumo_compat: bool,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<CompareOutput> {
    let opt = super::couple::CoupleOptions {
        seed: Some(seed),
        sumo_compat,
        ..Default::default()
    };
    let r = super::couple::couple(sc, &opt, sumo, out)?;
    let cav_rec = r.cavsim_records.as_ref().expect("reference run");
    let ag = records::agreement(cav_rec, &r.records, &r.layout);
    let run = &r.run;
    let comparison = Comparison {
        scenario: sc.name.clone(),
        scenario_file: sc.path.display().to_string(),
        sumo_version: sumo.version.clone(),
        sumo_binary: sumo.sumo.display().to_string(),
        sumo_compat,
        update: sc.file.time.update,
        seed,
        dt: run.dt,
        duration: run.duration,
        vehicles: run.vehicles,
        sumo_vehicles_min: run.min_vehicles_seen,
        sumo_vehicles_max: run.vehicles,
        fcd_precision: FCD_PRECISION,
        speed_rmse: ag.speed_rmse,
        position_rmse: ag.position_rmse,
        speed_max_abs: ag.speed_max_abs,
        position_max_abs: ag.position_max_abs,
        records: ag.records,
        per_vehicle: ag.per_vehicle,
        cavsim: run.cavsim_only.clone().expect("reference run"),
        sumo: run.coupled.clone(),
    };
    crate::report::write_json(&out.join("comparison.json"), &comparison)?;
    crate::report::write_atomic(
        &out.join("sumo_trajectories.csv"),
        r.records.csv().as_bytes(),
    )?;
    if sc.file.output.plots {
        records::overlay_plot(
            &out.join("speeds_overlay.svg"),
            "Speeds: cavsim and SUMO",
            ("cavsim", cav_rec),
            ("SUMO", &r.records),
        )?;
    }
    Ok(CompareOutput {
        comparison,
        out: out.to_path_buf(),
    })
}
