//! `cavsim sumo couple`: SUMO drives the IDM humans with its own code;
//! cavsim drives each CAV over TraCI. Every step, for every CAV: read its
//! state and its leader's from the subscription results (the state at
//! time T), compute the controller's acceleration a(T), and send
//! `setSpeed(v(T) + a(T) dt)` (speed mode 0, so SUMO applies it unchanged)
//! before the step T -> T + dt. The speed SUMO reaches at T + dt is the
//! commanded one and the position advances by it (Euler), so the command
//! lags the measured state by exactly one step, as in cavsim's own Euler
//! update: no extra delay.

use super::compat::{apply_sumo_compat, check_sumo_humans};
use super::drive::{drive, Plan, Progress, SPEED_MODE};
use super::files::{self, Driver, Options, Written};
use super::locate::SumoInstall;
use super::records::{self, Records};
use super::traci::{Client, Session};
use super::xml;
use crate::scenario::{Instance, Scenario};
use crate::sim::metrics::Summary;
use crate::sim::{Kind, RoadLayout, Sim, Topology, UpdateRule};
use anyhow::Context;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct CoupleOptions {
    pub seed: Option<u64>,
    pub sumo_compat: bool,
    pub gui: bool,
    pub client: Client,
    /// Longest wait for one TraCI answer.
    pub timeout: Duration,
    /// Stop after this many seconds of simulated time (default: the
    /// scenario's duration).
    pub duration: Option<f64>,
    /// Write SUMO's FCD output too.
    pub fcd: bool,
    /// Also run the cavsim-only references (off for benchmarks).
    pub references: bool,
}

impl Default for CoupleOptions {
    fn default() -> Self {
        CoupleOptions {
            seed: None,
            sumo_compat: false,
            gui: false,
            client: Client::default(),
            timeout: Duration::from_secs(30),
            duration: None,
            fcd: true,
            references: true,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct CoupledRun {
    pub scenario: String,
    pub sumo_version: String,
    pub traci_api: i32,
    pub sumo_compat: bool,
    pub update: UpdateRule,
    pub seed: u64,
    pub dt: f64,
    pub duration: f64,
    pub steps: u64,
    pub vehicles: usize,
    pub cav_indices: Vec<usize>,
    pub speed_mode: i32,
    /// Fewest vehicles SUMO reported in a step.
    pub min_vehicles_seen: usize,
    /// SUMO's collision and teleport counts summed over the steps.
    pub sumo_collisions: i64,
    pub sumo_teleports: i64,
    /// Wall time of the coupled stepping loop and its rate.
    pub loop_seconds: f64,
    pub steps_per_second: f64,
    pub coupled: Summary,
    /// cavsim alone on the same mixed scenario, same update rule.
    pub cavsim_only: Option<Summary>,
    /// cavsim alone with the CAVs replaced by humans.
    pub humans_only: Option<Summary>,
    /// Coupled vs cavsim-only, all vehicles and steps.
    pub speed_rmse_vs_cavsim: Option<f64>,
    pub position_rmse_vs_cavsim: Option<f64>,
}

#[derive(Debug)]
pub struct CoupleOutput {
    pub run: CoupledRun,
    pub out: PathBuf,
    /// SUMO's states every step, and the cavsim-only run's (references).
    pub records: Records,
    pub cavsim_records: Option<Records>,
    pub cfg: PathBuf,
    pub layout: RoadLayout,
}

/// The scenario as the coupled run uses it, fixed before SUMO starts.
struct Setup {
    sc: Scenario,
    built: Instance,
    seed: u64,
    duration: f64,
}

/// What the coupled loop leaves: SUMO's states every step, its counts and
/// the loop's wall time.
struct Stepped {
    rec: Records,
    counts: (i64, i64),
    min_seen: usize,
    loop_seconds: f64,
    version: String,
    api: i32,
}

/// cavsim's own runs of the scenario, which the coupled run is judged by.
#[derive(Default)]
struct References {
    cavsim_only: Option<Summary>,
    humans_only: Option<Summary>,
    /// Coupled vs cavsim-only: speed and position RMSE.
    rmse: Option<(f64, f64)>,
    records: Option<Records>,
}

/// Run the coupled simulation; partial trajectories are written even when
/// SUMO fails mid-run.
pub fn couple(
    sc: &Scenario,
    opt: &CoupleOptions,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<CoupleOutput> {
    let s = prepare(sc, opt)?;
    let (sc, built, seed, duration) = (&s.sc, &s.built, s.seed, s.duration);
    let sim = &built.sim;
    let n = sim.n;
    // on a straight road the platoon's head drives its profile over TraCI
    let head = match &sim.topology {
        Topology::Straight { leader } => Some(leader.clone()),
        Topology::Ring { .. } => None,
    };
    let drivers = who_drives(sim, head.is_some());
    let w = write_inputs(&s, &drivers, opt, sumo, out)?;
    let layout = w.layout.clone();
    let plan = Plan::new(
        sim,
        &layout,
        &built.cav_indices,
        &drivers,
        head.as_ref(),
        duration,
    );
    let (dt, total, cavs) = (plan.dt, plan.total, built.cav_indices.clone());
    let stepped = run_loop(&plan, n, &w.cfg, opt, sumo, out)?;
    let rec = stepped.rec;
    let template = sc.build(seed)?.sim;
    let coupled = records::summarize(
        &template,
        &rec,
        &layout,
        built.warmup,
        built.interval,
        seed,
        duration,
    );
    let refs = if opt.references {
        references(&s, &rec, &layout, opt.sumo_compat, out)?
    } else {
        References::default()
    };
    let t_loop = stepped.loop_seconds;
    let run = CoupledRun {
        scenario: sc.name.clone(),
        sumo_version: stepped.version,
        traci_api: stepped.api,
        sumo_compat: opt.sumo_compat,
        update: sc.file().time.update,
        seed,
        dt,
        duration,
        steps: total,
        vehicles: n,
        cav_indices: cavs,
        speed_mode: SPEED_MODE,
        min_vehicles_seen: stepped.min_seen,
        sumo_collisions: stepped.counts.0,
        sumo_teleports: stepped.counts.1,
        loop_seconds: t_loop,
        steps_per_second: total as f64 / t_loop.max(1e-9),
        coupled,
        cavsim_only: refs.cavsim_only,
        humans_only: refs.humans_only,
        speed_rmse_vs_cavsim: refs.rmse.map(|r| r.0),
        position_rmse_vs_cavsim: refs.rmse.map(|r| r.1),
    };
    crate::report::write_json(&out.join("couple.json"), &run)?;
    Ok(CoupleOutput {
        run,
        out: out.to_path_buf(),
        records: rec,
        cavsim_records: refs.records,
        cfg: w.cfg.clone(),
        layout,
    })
}

/// The scenario with SUMO's update rule if asked, built for the run's seed
/// and checked for humans that SUMO can drive.
fn prepare(sc: &Scenario, opt: &CoupleOptions) -> anyhow::Result<Setup> {
    let mut sc = sc.clone();
    if opt.sumo_compat {
        sc = apply_sumo_compat(&sc)?;
    }
    let seed = opt.seed.unwrap_or(sc.file().seed);
    let built = sc.build(seed)?;
    check_sumo_humans(&sc, &built.sim, "couple")?;
    let duration = opt.duration.unwrap_or(built.duration);
    Ok(Setup {
        sc,
        built,
        seed,
        duration,
    })
}

/// Who moves each vehicle: cavsim the CAVs and a straight platoon's head
/// (`head`), SUMO the humans.
fn who_drives(sim: &Sim, head: bool) -> Vec<Driver> {
    (0..sim.n)
        .map(|i| match sim.kind[i] {
            _ if i == 0 && head => Driver::Traci,
            Kind::Cav => Driver::Traci,
            Kind::Hdv => Driver::Sumo,
        })
        .collect()
}

/// SUMO's input files in `out/sumo`, one step past the end so that SUMO
/// records the state at the run's end.
fn write_inputs(
    s: &Setup,
    drivers: &[Driver],
    opt: &CoupleOptions,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<Written> {
    let sim = &s.built.sim;
    let emergency = files::emergency_decels(sim);
    let dir = out.join("sumo");
    xml::write_inputs(
        &dir,
        &s.sc.name,
        sim,
        drivers,
        &emergency,
        sumo,
        &Options {
            end: s.duration + sim.dt,
            fcd: opt.fcd,
            emissions: false,
            precision: 8,
            seed: s.seed,
        },
    )
}

/// Start SUMO on `cfg`, drive the coupled loop and write the rows recorded
/// to `coupled_trajectories.csv`, whether or not SUMO failed on the way.
fn run_loop(
    plan: &Plan,
    n: usize,
    cfg: &Path,
    opt: &CoupleOptions,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<Stepped> {
    let mut progress = Progress {
        rec: Records::default(),
        counts: (0, 0),
        min_seen: n,
    };
    let mut session = Session::start(sumo, cfg, opt.gui, opt.timeout, opt.client)?;
    let version = session.version.clone();
    let api = session.api;
    let res = drive(plan, &mut session, &mut progress);
    let Progress {
        rec,
        counts,
        min_seen,
    } = progress;
    // the rows recorded so far are written whatever happened
    std::fs::create_dir_all(out)?;
    crate::report::write_atomic(&out.join("coupled_trajectories.csv"), rec.csv().as_bytes())?;
    let loop_seconds = match res {
        Ok(t) => t,
        Err(err) => {
            drop(session);
            return Err(err.context(format!(
                "coupled run stopped; the {} records up to t = {:.2} s are in {}",
                rec.len(),
                rec.t.last().copied().unwrap_or(0.0),
                out.join("coupled_trajectories.csv").display()
            )));
        }
    };
    session.finish().context("ending the SUMO run")?;
    Ok(Stepped {
        rec,
        counts,
        min_seen,
        loop_seconds,
        version,
        api,
    })
}

/// cavsim alone on the same mixed scenario, and with the CAVs replaced by
/// humans (both on SUMO's lanes under `sumo_compat`); writes cavsim's
/// trajectories and, if the scenario plots, the overlay of both runs.
fn references(
    s: &Setup,
    coupled: &Records,
    layout: &RoadLayout,
    sumo_compat: bool,
    out: &Path,
) -> anyhow::Result<References> {
    let (sc, built, seed, duration) = (&s.sc, &s.built, s.seed, s.duration);
    let mut b = sc.build(seed)?;
    // SUMO's drivers react to the rear-most vehicle of every lane in
    // view, not to their leader alone (results/sumo.md)
    let view = sumo_compat.then(|| layout.clone());
    b.sim.set_lane_view(view.clone());
    let (summary, r) =
        records::run_cavsim(&mut b.sim, duration, built.warmup, built.interval, seed);
    let ag = records::agreement(coupled, &r, layout);
    crate::report::write_atomic(&out.join("cavsim_trajectories.csv"), r.csv().as_bytes())?;
    if built.plots {
        records::overlay_plot(
            &out.join("speeds_overlay.svg"),
            "Speeds: coupled (SUMO humans + cavsim CAV) and cavsim only",
            ("coupled", coupled),
            ("cavsim", &r),
        )?;
    }
    let mut hb = sc.without_cavs()?.build(seed)?;
    hb.sim.set_lane_view(view);
    let humans = records::run_cavsim(&mut hb.sim, duration, built.warmup, built.interval, seed).0;
    Ok(References {
        cavsim_only: Some(summary),
        humans_only: Some(humans),
        rmse: Some((ag.speed_rmse, ag.position_rmse)),
        records: Some(r),
    })
}
