//! `cavsim sumo couple`: SUMO drives the IDM humans with its own code;
//! cavsim drives each CAV over TraCI. Every step, for every CAV: read its
//! state and its leader's from the subscription results (the state at
//! time T), compute the controller's acceleration a(T), and send
//! `setSpeed(v(T) + a(T) dt)` (speed mode 0, so SUMO applies it unchanged)
//! before the step T -> T + dt. The speed SUMO reaches at T + dt is the
//! commanded one and the position advances by it (Euler), so the command
//! lags the measured state by exactly one step, as in cavsim's own Euler
//! update: no extra delay.

use super::compat::{apply_sumo_compat, check_sumo_humans, lane_view};
use super::files::{self, Driver, Options, RingLayout};
use super::link::{SimCounts, VehState};
use super::locate::SumoInstall;
use super::records::{self, Records};
use super::traci::{Client, Session};
use super::xml;
use crate::model::Model;
use crate::scenario::Scenario;
use crate::sim::metrics::Summary;
use crate::sim::{Delay, History, Kind, Topology, UpdateRule, VStarFeed};
use anyhow::{bail, Context};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Speed mode 0: SUMO enforces none of its checks on a commanded speed.
pub const SPEED_MODE: i32 = 0;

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
    pub layout: RingLayout,
}

/// Ring position and speed of every vehicle from the last subscription
/// results (or `first` before any); returns how many were present.
pub(crate) fn read_states(
    s: &Session,
    layout: &RingLayout,
    ids: &[String],
    first: Option<&[VehState]>,
    x: &mut [f64],
    v: &mut [f64],
) -> usize {
    let mut seen = 0;
    for (i, id) in ids.iter().enumerate() {
        let st = match first {
            Some(f) => Some(f[i].clone()),
            None => s.link.vehicle(id),
        };
        match st.and_then(|st| layout.edge_index(&st.road).map(|e| (e, st))) {
            Some((e, st)) => {
                x[i] = layout.ring_pos(e, st.lane_pos);
                v[i] = st.speed;
                seen += 1;
            }
            None => {
                x[i] = f64::NAN;
                v[i] = f64::NAN;
            }
        }
    }
    seen
}

/// Run the coupled simulation; partial trajectories are written even when
/// SUMO fails mid-run.
pub fn couple(
    sc: &Scenario,
    opt: &CoupleOptions,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<CoupleOutput> {
    let mut sc = sc.clone();
    if opt.sumo_compat {
        apply_sumo_compat(&mut sc);
    }
    let seed = opt.seed.unwrap_or(sc.file.seed);
    let built = sc.build(seed)?;
    check_sumo_humans(&sc, &built.sim, "couple")?;
    let sim = &built.sim;
    let n = sim.n;
    let duration = opt.duration.unwrap_or(built.duration);
    // on a straight road the platoon's head drives its profile over TraCI
    let head = match &sim.topology {
        Topology::Straight { leader } => Some(leader.clone()),
        Topology::Ring { .. } => None,
    };
    let drivers: Vec<Driver> = (0..n)
        .map(|i| match sim.kind[i] {
            _ if i == 0 && head.is_some() => Driver::Traci,
            Kind::Cav => Driver::Traci,
            Kind::Hdv => Driver::Sumo,
        })
        .collect();
    let emergency = files::emergency_decels(&sc, sim);
    let dir = out.join("sumo");
    let w = xml::write_ring(
        &dir,
        &sc.name,
        sim,
        &drivers,
        &emergency,
        sumo,
        &Options {
            end: duration + sim.dt,
            fcd: opt.fcd,
            emissions: false,
            precision: 8,
            seed,
        },
    )?;
    let layout = w.layout.clone();
    let ids: Vec<String> = (0..n).map(files::vid).collect();
    let cavs: Vec<usize> = built.cav_indices.clone();
    let dt = sim.dt;
    // the CAV laws, bounds and delays as cavsim would apply them
    let law: Vec<Option<Model>> = (0..n)
        .map(|i| sim.model(i).is_cav().then(|| *sim.model(i)))
        .collect();
    let (a_lo, a_hi, tau) = match sc.file.cav.as_ref() {
        Some(c) => (c.accel_min, c.accel_max, c.tau),
        None => (f64::NEG_INFINITY, f64::INFINITY, 0.0),
    };
    let delay = Delay::new(tau, dt);
    let v_star_src = sc.file.cav.as_ref().map(|c| c.v_star).unwrap_or_default();
    let total = (duration / dt).round() as u64;

    let mut rec = Records::default();
    let mut counts = (0i64, 0i64);
    let mut min_seen = n;
    let mut session = Session::start(sumo, &w.cfg, opt.gui, opt.timeout, opt.client)?;
    let version = session.version.clone();
    let api = session.api;
    let res: anyhow::Result<f64> = (|| {
        let first = session.insert_and_subscribe(&ids)?;
        session.call("subscribing", |l| l.subscribe_simulation())?;
        for i in (0..n).filter(|&i| drivers[i] == Driver::Traci) {
            session.call("setting the speed mode", |l| {
                l.set_speed_mode(&ids[i], SPEED_MODE)
            })?;
        }
        let mut x = vec![0.0; n];
        let mut v = vec![0.0; n];
        let mut h = vec![0.0; n];
        let mut dv = vec![0.0; n];
        let mut hist: Option<History> = None;
        let mut feed = VStarFeed::new(v_star_src, cavs.clone(), dt);
        let mut v_star = vec![0.0; n];
        // cavsim's position of a straight platoon's head
        let mut head_x: Option<f64> = None;
        let t0 = Instant::now();
        for k in 0..=total {
            let seen = read_states(
                &session,
                &layout,
                &ids,
                (k == 0).then_some(&first[..]),
                &mut x,
                &mut v,
            );
            min_seen = min_seen.min(seen);
            // a straight platoon's head: cavsim moves it by the trapezoid rule
            // (exact for its piecewise-linear speed), SUMO by v' dt; before
            // the followers plan the step, the head is put where cavsim has
            // it (moveTo on its lane), so that they see cavsim's state
            let mut head_speed = None;
            if let Some(profile) = &head {
                let target = *head_x.get_or_insert(x[0]);
                let err = layout.diff(target, x[0]);
                if err.abs() > 1e-9 {
                    let st = match session.link.vehicle(&ids[0]) {
                        Some(st) => st,
                        None => first[0].clone(),
                    };
                    let pos = st.lane_pos + err;
                    if (0.0..layout.edge_len).contains(&pos) {
                        let lane = format!("{}_0", st.road);
                        session.call("moving the head", |l| l.move_to(&ids[0], &lane, pos))?;
                        x[0] = target;
                    }
                }
                let v1 = profile.speed((k + 1) as f64 * dt);
                head_x = Some(target + 0.5 * (profile.speed(k as f64 * dt) + v1) * dt);
                head_speed = Some(v1);
            }
            rec.t.push(k as f64 * dt);
            rec.x.push(x.clone());
            rec.v.push(v.clone());
            if seen < n {
                let lost: Vec<&str> = (0..n)
                    .filter(|&i| x[i].is_nan())
                    .map(|i| ids[i].as_str())
                    .collect();
                bail!(
                    "at t = {:.2} s SUMO no longer reports {} on the road",
                    k as f64 * dt,
                    lost.join(", ")
                );
            }
            if k == total {
                break;
            }
            for i in 0..n {
                if head.is_some() && i == 0 {
                    h[0] = f64::INFINITY;
                    dv[0] = 0.0;
                    continue;
                }
                let l = if i == 0 { n - 1 } else { i - 1 };
                h[i] = if n == 1 {
                    layout.length
                } else {
                    layout.headway(x[l], x[i])
                };
                dv[i] = v[l] - v[i];
            }
            let hist = hist.get_or_insert_with(|| {
                let mut hh = History::new(n, delay);
                hh.fill(&h, &v, &dv);
                hh
            });
            hist.push(&h, &v, &dv);
            feed.update(&v, &h, &mut v_star);
            if let Some(v1) = head_speed {
                session.call("setting the head's speed", |l| l.set_speed(&ids[0], v1))?;
            }
            for &i in &cavs {
                let (hi, vi, dvi) = hist.delayed(i, delay);
                let m = law[i].as_ref().unwrap();
                let s = hi - sim.leader_len(i);
                let mut a = m.accel(hi, s, vi, dvi, v_star[i]);
                if a.is_nan() {
                    a = if a_lo.is_finite() { a_lo } else { -9.0 };
                }
                // the CAV's safety layer, as the engine caps it (cav.safety)
                let s_now = h[i] - sim.leader_len(i);
                let a = sim.safety_of(i).cap(a, s_now, v[i], v[i] + dv[i], dt);
                let a = a.max(a_lo).min(a_hi);
                let target = (v[i] + a * dt).max(0.0);
                session.call("setting a CAV's speed", |l| l.set_speed(&ids[i], target))?;
            }
            session.call(
                &format!("at step {} (t = {:.2} s)", k + 1, k as f64 * dt),
                |l| l.step().map(|_| ()),
            )?;
            let c: SimCounts = session.link.counts();
            counts.0 += c.colliding as i64;
            counts.1 += c.teleporting as i64;
        }
        Ok(t0.elapsed().as_secs_f64())
    })();
    // the rows recorded so far are written whatever happened
    std::fs::create_dir_all(out)?;
    crate::report::write_atomic(&out.join("coupled_trajectories.csv"), rec.csv().as_bytes())?;
    let t_loop = match res {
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

    let mut template = sc.build(seed)?.sim;
    let coupled = records::summarize(
        &mut template,
        &rec,
        &layout,
        built.warmup,
        built.interval,
        seed,
        duration,
    );
    let (mut cavsim_only, mut humans_only, mut rmse) = (None, None, None);
    let mut cavsim_records = None;
    if opt.references {
        let mut b = sc.build(seed)?;
        let view = opt.sumo_compat.then(|| lane_view(&layout));
        b.sim.set_lane_view(view.clone());
        let (s, r) = records::run_cavsim(&mut b.sim, duration, built.warmup, built.interval, seed);
        let ag = records::agreement(&rec, &r, &layout);
        rmse = Some((ag.speed_rmse, ag.position_rmse));
        crate::report::write_atomic(&out.join("cavsim_trajectories.csv"), r.csv().as_bytes())?;
        if built.plots {
            records::overlay_plot(
                &out.join("speeds_overlay.svg"),
                "Speeds: coupled (SUMO humans + cavsim CAV) and cavsim only",
                ("coupled", &rec),
                ("cavsim", &r),
            )?;
        }
        cavsim_only = Some(s);
        cavsim_records = Some(r);
        let mut hs = sc.clone();
        hs.file.cav = None;
        let mut hb = hs.build(seed)?;
        hb.sim.set_lane_view(view);
        humans_only =
            Some(records::run_cavsim(&mut hb.sim, duration, built.warmup, built.interval, seed).0);
    }
    let run = CoupledRun {
        scenario: sc.name.clone(),
        sumo_version: version,
        traci_api: api,
        sumo_compat: opt.sumo_compat,
        update: sc.file.time.update,
        seed,
        dt,
        duration,
        steps: total,
        vehicles: n,
        cav_indices: cavs,
        speed_mode: SPEED_MODE,
        min_vehicles_seen: min_seen,
        sumo_collisions: counts.0,
        sumo_teleports: counts.1,
        loop_seconds: t_loop,
        steps_per_second: total as f64 / t_loop.max(1e-9),
        coupled,
        cavsim_only,
        humans_only,
        speed_rmse_vs_cavsim: rmse.map(|r| r.0),
        position_rmse_vs_cavsim: rmse.map(|r| r.1),
    };
    crate::report::write_json(&out.join("couple.json"), &run)?;
    Ok(CoupleOutput {
        run,
        out: out.to_path_buf(),
        records: rec,
        cavsim_records,
        cfg: w.cfg.clone(),
        layout,
    })
}
