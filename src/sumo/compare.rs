//! `cavsim sumo compare`: the scenario's IDM or Krauss humans run natively in SUMO and
//! in cavsim from the same initial state; the two runs are compared.

use super::compat::{apply_sumo_compat, check_sumo_humans};
use super::files::{self, Driver, Options, Written};
use super::locate::SumoInstall;
use super::records::{self, Agreement, Records};
use super::xml;
use super::{fcd, process};
use crate::scenario::{Instance, Scenario};
use crate::sim::metrics::Summary;
use crate::sim::UpdateRule;
use anyhow::{bail, Context};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Digits of SUMO's FCD output in `compare`.
pub const FCD_PRECISION: u32 = 8;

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
        sc = apply_sumo_compat(&sc)?;
    }
    let seed = seed.unwrap_or(sc.file().seed);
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
    let w = write_inputs(&sc, &built, seed, sumo, out)?;
    let template = sc.build(seed)?.sim;
    if sumo_compat {
        built.sim.set_lane_view(Some(w.layout.clone()));
    }
    let (sumo_rec, (sumo_min, sumo_max)) = run_sumo(sumo, &w, n)?;
    let (cav_summary, cav_rec) = records::run_cavsim(
        &mut built.sim,
        built.duration,
        built.warmup,
        built.interval,
        seed,
    );
    let sumo_summary = records::summarize(
        &template,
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
        update: sc.file().time.update,
        seed,
        dt: built.sim.dt,
        duration: built.duration,
        vehicles: n,
        sumo_vehicles_min: sumo_min,
        sumo_vehicles_max: sumo_max,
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
    write_outputs(out, &comparison, &cav_rec, &sumo_rec, built.plots)?;
    Ok(CompareOutput {
        comparison,
        out: out.to_path_buf(),
    })
}

/// SUMO's input files in `out/sumo`: every vehicle SUMO's, FCD output up to
/// one step past the end so that SUMO records the state at `duration`.
fn write_inputs(
    sc: &Scenario,
    built: &Instance,
    seed: u64,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<Written> {
    let drivers = vec![Driver::Sumo; built.sim.n];
    let emergency = files::emergency_decels(&built.sim);
    let opt = Options {
        end: built.duration + built.sim.dt,
        fcd: true,
        emissions: false,
        precision: FCD_PRECISION,
        seed,
    };
    let dir = out.join("sumo");
    xml::write_inputs(&dir, &sc.name, &built.sim, &drivers, &emergency, sumo, &opt)
}

/// Run SUMO alone on its files and read its FCD back as records of the `n`
/// vehicles; also the fewest and most vehicles in a record.
fn run_sumo(
    sumo: &SumoInstall,
    w: &Written,
    n: usize,
) -> anyhow::Result<(Records, (usize, usize))> {
    process::run_plain(sumo, &w.cfg, Duration::from_secs(3600))
        .with_context(|| format!("running SUMO on {}", w.cfg.display()))?;
    let f = fcd::read(w.fcd.as_ref().unwrap(), n, &w.layout)?;
    let rec = Records {
        t: f.t.clone(),
        x: f.x.clone(),
        v: f.v.clone(),
    };
    if rec.is_empty() {
        bail!(
            "SUMO wrote no records to {}",
            w.fcd.as_ref().unwrap().display()
        );
    }
    let counts = (
        f.count.iter().copied().min().unwrap_or(0),
        f.count.iter().copied().max().unwrap_or(0),
    );
    Ok((rec, counts))
}

/// `comparison.json`, both runs' trajectories and, if the scenario plots,
/// their speeds overlaid.
fn write_outputs(
    out: &Path,
    comparison: &Comparison,
    cav_rec: &Records,
    sumo_rec: &Records,
    plots: bool,
) -> anyhow::Result<()> {
    crate::report::write_json(&out.join("comparison.json"), comparison)?;
    crate::report::write_atomic(
        &out.join("cavsim_trajectories.csv"),
        cav_rec.csv().as_bytes(),
    )?;
    crate::report::write_atomic(
        &out.join("sumo_trajectories.csv"),
        sumo_rec.csv().as_bytes(),
    )?;
    if plots {
        records::overlay_plot(
            &out.join("speeds_overlay.svg"),
            "Speeds: cavsim and SUMO",
            ("cavsim", cav_rec),
            ("SUMO", sumo_rec),
        )?;
    }
    Ok(())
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
        update: sc.file().time.update,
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
    if sc.file().output.plots {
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
