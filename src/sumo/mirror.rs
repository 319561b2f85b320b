//! `cavsim sumo mirror`: cavsim computes every vehicle; each step the new
//! states are pushed into SUMO, so that SUMO's FCD and emission outputs
//! (HBEFA by default) and sumo-gui work on cavsim's trajectories.
//!
//! Per step and vehicle: `setSpeed(v')` (speed mode 0) makes SUMO reach
//! cavsim's new speed `v'` and advance by `v' dt`; where cavsim's own update
//! moved the car by a different distance (the ballistic rule), a `moveTo` on
//! the vehicle's current lane first shifts it by the difference, so that
//! after the step SUMO's position equals cavsim's.

use super::drive::{read_states, SPEED_MODE};
use super::files::{self, Driver, Options, Written};
use super::link::VehState;
use super::locate::SumoInstall;
use super::records::{self, Records};
use super::traci::{Client, Session};
use super::xml;
use crate::scenario::{Instance, Scenario};
use crate::sim::metrics::Observer;
use crate::sim::run::drive;
use crate::sim::{RoadLayout, Sim};
use anyhow::{bail, Context};
use quick_xml::events::Event;
use quick_xml::Reader;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Position differences below this are left to the next step (m).
const MOVE_EPS: f64 = 1e-6;

#[derive(Debug, Clone)]
pub struct MirrorOptions {
    pub seed: Option<u64>,
    pub gui: bool,
    pub client: Client,
    pub timeout: Duration,
}

impl Default for MirrorOptions {
    fn default() -> Self {
        MirrorOptions {
            seed: None,
            gui: false,
            client: Client::default(),
            timeout: Duration::from_secs(30),
        }
    }
}

/// Fuel and CO2 of one vehicle over the run, from SUMO's emission output.
#[derive(Debug, Clone, Serialize, Default)]
pub struct VehicleEmissions {
    pub id: usize,
    pub emission_class: String,
    pub distance_km: f64,
    pub fuel_g: f64,
    pub co2_g: f64,
    pub fuel_g_per_km: f64,
    pub co2_g_per_km: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MirrorRun {
    pub scenario: String,
    pub sumo_version: String,
    pub seed: u64,
    pub dt: f64,
    pub duration: f64,
    pub vehicles: usize,
    /// SUMO's positions and speeds against cavsim's, all vehicles and steps.
    pub speed_rmse: f64,
    pub position_rmse: f64,
    pub position_max_abs: f64,
    /// moveTo corrections sent.
    pub moves: u64,
    pub loop_seconds: f64,
    pub emission_classes: Vec<String>,
    /// Fleet totals per vehicle-km.
    pub vehicle_km: f64,
    pub fuel_g_per_vkm: f64,
    pub co2_g_per_vkm: f64,
    /// Litres per 100 vehicle-km for petrol of 745 g/L.
    pub fuel_l_per_100vkm: f64,
    pub per_vehicle: Vec<VehicleEmissions>,
    pub cavsim: crate::sim::metrics::Summary,
}

#[derive(Debug)]
pub struct MirrorOutput {
    pub run: MirrorRun,
    pub out: PathBuf,
}

/// Sum SUMO's emission output (`fuel`, `CO2` in mg/s per step) per vehicle
/// `v0..v{n-1}`; distance is the sum of `speed dt`.
pub fn read_emissions(path: &Path, n: usize, dt: f64) -> anyhow::Result<Vec<VehicleEmissions>> {
    let mut rd =
        Reader::from_file(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut buf = Vec::new();
    let mut v: Vec<VehicleEmissions> = (0..n)
        .map(|id| VehicleEmissions {
            id,
            ..Default::default()
        })
        .collect();
    let mut dist_m = vec![0.0; n];
    let (mut fuel_mg, mut co2_mg) = (vec![0.0; n], vec![0.0; n]);
    loop {
        match rd.read_event_into(&mut buf) {
            Err(e) => bail!("{}: XML error: {e}", path.display()),
            Ok(Event::Eof) => break,
            Ok(Event::Empty(e)) | Ok(Event::Start(e)) if e.name().as_ref() == "vehicle" => {
                let (mut id, mut fuel, mut co2, mut speed, mut class) =
                    (None, None, None, None, None);
                for a in e.attributes().flatten() {
                    let val: &str = &a.value;
                    match a.key.as_ref() {
                        "id" => id = val.strip_prefix('v').and_then(|s| s.parse::<usize>().ok()),
                        "fuel" => fuel = val.parse::<f64>().ok(),
                        "CO2" => co2 = val.parse::<f64>().ok(),
                        "speed" => speed = val.parse::<f64>().ok(),
                        "eclass" => class = Some(val.to_string()),
                        _ => {}
                    }
                }
                match (id, fuel, co2, speed) {
                    (Some(i), Some(f), Some(c), Some(s)) if i < n => {
                        fuel_mg[i] += f * dt;
                        co2_mg[i] += c * dt;
                        dist_m[i] += s * dt;
                        if let Some(c) = class {
                            v[i].emission_class = c;
                        }
                    }
                    _ => bail!(
                        "{}: a vehicle record without id/fuel/CO2/speed",
                        path.display()
                    ),
                }
            }
            _ => {}
        }
        buf.clear();
    }
    for i in 0..n {
        let km = dist_m[i] / 1000.0;
        v[i].distance_km = km;
        v[i].fuel_g = fuel_mg[i] / 1000.0;
        v[i].co2_g = co2_mg[i] / 1000.0;
        v[i].fuel_g_per_km = if km > 0.0 { v[i].fuel_g / km } else { f64::NAN };
        v[i].co2_g_per_km = if km > 0.0 { v[i].co2_g / km } else { f64::NAN };
    }
    Ok(v)
}

/// What the mirrored loop records, kept when SUMO fails mid-run: cavsim's
/// states and SUMO's every step, and the moveTo corrections sent.
#[derive(Default)]
struct Mirrored {
    cav: Records,
    sumo: Records,
    moves: u64,
}

/// The fleet's totals over the run, from the per-vehicle emissions.
struct Fleet {
    vehicle_km: f64,
    fuel_g: f64,
    co2_g: f64,
    classes: Vec<String>,
}

pub fn mirror(
    sc: &Scenario,
    opt: &MirrorOptions,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<MirrorOutput> {
    let seed = opt.seed.unwrap_or(sc.file().seed);
    let mut built = sc.build(seed)?;
    let n = built.sim.n;
    let dt = built.sim.dt;
    let duration = built.duration;
    let w = write_inputs(sc, &built.sim, seed, duration, sumo, out)?;
    let layout = w.layout.clone();
    let mut obs = Observer::new(&built.sim.state(), built.warmup);
    let mut rec = Mirrored::default();
    let mut session = Session::start(sumo, &w.cfg, opt.gui, opt.timeout, opt.client)?;
    let res = mirror_loop(&mut session, &mut built, &layout, &mut obs, &mut rec);
    write_trajectories(out, &rec)?;
    let t_loop = match res {
        Ok(t) => t,
        Err(err) => {
            drop(session);
            return Err(err.context(format!(
                "mirrored run stopped; the {} records so far are in {}",
                rec.sumo.len(),
                out.join("mirror_trajectories.csv").display()
            )));
        }
    };
    let version = sumo.version.clone();
    session.finish().context("ending the SUMO run")?;
    let ag = records::agreement(&rec.sumo, &rec.cav, &layout);
    let cavsim = obs.finish(&built.sim.state(), seed, duration);
    let em = read_emissions(w.emissions.as_ref().unwrap(), n, dt)?;
    let fleet = fleet(&em);
    let vkm = fleet.vehicle_km;
    let per = |x: f64| if vkm > 0.0 { x / vkm } else { f64::NAN };
    let run = MirrorRun {
        scenario: sc.name.clone(),
        sumo_version: version,
        seed,
        dt,
        duration,
        vehicles: n,
        speed_rmse: ag.speed_rmse,
        position_rmse: ag.position_rmse,
        position_max_abs: ag.position_max_abs,
        moves: rec.moves,
        loop_seconds: t_loop,
        emission_classes: fleet.classes,
        vehicle_km: vkm,
        fuel_g_per_vkm: per(fleet.fuel_g),
        co2_g_per_vkm: per(fleet.co2_g),
        fuel_l_per_100vkm: per(fleet.fuel_g) / 745.0 * 100.0,
        per_vehicle: em,
        cavsim,
    };
    crate::report::write_json(&out.join("mirror.json"), &run)?;
    if built.plots {
        records::overlay_plot(
            &out.join("speeds_overlay.svg"),
            "Speeds: cavsim and its mirror in SUMO",
            ("cavsim", &rec.cav),
            ("SUMO", &rec.sumo),
        )?;
    }
    Ok(MirrorOutput {
        run,
        out: out.to_path_buf(),
    })
}

/// SUMO's input files in `out/sumo`, every vehicle driven over TraCI, with
/// FCD and emission output up to one step past the end.
fn write_inputs(
    sc: &Scenario,
    sim: &Sim,
    seed: u64,
    duration: f64,
    sumo: &SumoInstall,
    out: &Path,
) -> anyhow::Result<Written> {
    let drivers = vec![Driver::Traci; sim.n];
    let emergency = files::emergency_decels(sim);
    let dir = out.join("sumo");
    xml::write_inputs(
        &dir,
        &sc.name,
        sim,
        &drivers,
        &emergency,
        sumo,
        &Options {
            end: duration + sim.dt,
            fcd: true,
            emissions: true,
            precision: 8,
            seed,
        },
    )
}

/// Step cavsim and push every new state into SUMO, recording both sides
/// each step; returns the loop's wall time.
fn mirror_loop(
    session: &mut Session,
    built: &mut Instance,
    layout: &RoadLayout,
    obs: &mut Observer,
    rec: &mut Mirrored,
) -> anyhow::Result<f64> {
    let sim = &mut built.sim;
    let (n, dt) = (sim.n, sim.dt);
    let ids: Vec<String> = (0..n).map(files::vid).collect();
    let first = session.insert_and_subscribe(&ids)?;
    for id in &ids {
        session.call("setting the speed mode", |l| {
            l.set_speed_mode(id, SPEED_MODE)
        })?;
    }
    let (mut x, mut v) = (vec![0.0; n], vec![0.0; n]);
    let t0 = Instant::now();
    let pace = (built.duration, built.interval);
    drive(sim, pace, obs, |sim, k, _| {
        if k > 0 {
            // cavsim has made step k: SUMO follows it there
            rec.moves += push_states(session, sim, layout, &ids, &first, &x)?;
            session.call(
                &format!("at step {k} (t = {:.2} s)", (k - 1) as f64 * dt),
                |l| l.step().map(|_| ()),
            )?;
        }
        let initial = (k == 0).then_some(&first[..]);
        let seen = read_states(session, layout, &ids, initial, &mut x, &mut v);
        rec.sumo.t.push(k as f64 * dt);
        rec.sumo.x.push(x.clone());
        rec.sumo.v.push(v.clone());
        rec.cav.push_sim(sim);
        if seen < n {
            bail!(
                "at t = {:.2} s SUMO no longer reports every vehicle",
                k as f64 * dt
            );
        }
        Ok(())
    })?;
    Ok(t0.elapsed().as_secs_f64())
}

/// Command every vehicle to cavsim's new state: a moveTo on its lane where
/// `setSpeed` alone would leave it off cavsim's position (unless that
/// crosses an edge end), then the speed. Returns the moveTo count.
fn push_states(
    session: &mut Session,
    sim: &Sim,
    layout: &RoadLayout,
    ids: &[String],
    first: &[VehState],
    x: &[f64],
) -> anyhow::Result<u64> {
    let dt = sim.dt;
    let mut moves = 0;
    for i in 0..sim.n {
        let target = sim.position(i);
        let v1 = sim.v[i];
        // where SUMO would put the car after setSpeed(v1) alone
        let err = layout.diff(target, x[i] + v1 * dt);
        if err.abs() > MOVE_EPS {
            let st = session
                .link
                .vehicle(&ids[i])
                .unwrap_or_else(|| first[i].clone());
            let pos = st.lane_pos + err;
            if (0.0..layout.edge_len).contains(&pos) {
                let lane = format!("{}_0", st.road);
                session.call("moving a vehicle", |l| l.move_to(&ids[i], &lane, pos))?;
                moves += 1;
            }
        }
        session.call("setting a speed", |l| l.set_speed(&ids[i], v1))?;
    }
    Ok(moves)
}

/// Both sides' trajectories, written whether or not the loop finished.
fn write_trajectories(out: &Path, rec: &Mirrored) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)?;
    crate::report::write_atomic(
        &out.join("mirror_trajectories.csv"),
        rec.sumo.csv().as_bytes(),
    )?;
    crate::report::write_atomic(
        &out.join("cavsim_trajectories.csv"),
        rec.cav.csv().as_bytes(),
    )
}

/// Distance, fuel and CO2 summed over the fleet, and its emission classes.
fn fleet(em: &[VehicleEmissions]) -> Fleet {
    let mut classes: Vec<String> = em.iter().map(|e| e.emission_class.clone()).collect();
    classes.sort();
    classes.dedup();
    Fleet {
        vehicle_km: em.iter().map(|e| e.distance_km).sum(),
        fuel_g: em.iter().map(|e| e.fuel_g).sum(),
        co2_g: em.iter().map(|e| e.co2_g).sum(),
        classes,
    }
}
