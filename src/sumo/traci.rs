//! The TraCI calls cavsim makes, behind a small trait so that the client
//! library can be replaced, and a session that pairs a link with its SUMO
//! process: every exchange has a deadline and every failure names SUMO's
//! last messages.

use super::link::{
    SimCounts, TraciLink, VehState, CMD_SUB_SIM, CMD_SUB_VEHICLE, FOREVER, VAR_CO2, VAR_COLLIDING,
    VAR_FUEL, VAR_LANEPOSITION, VAR_ROAD_ID, VAR_SPEED, VAR_TELEPORTING,
};
use super::locate::SumoInstall;
use super::process::SumoProcess;
use anyhow::Context;
use std::path::Path;
use std::time::{Duration, Instant};
use traci_rs::{TraciClient, TraciValue};

/// [`TraciLink`] over the `traci-rs` crate.
pub struct TraciRs {
    client: TraciClient,
    // the crate's scope methods take the client mutably beside `&self`, so
    // they are called on a separate (stateless) scope value
    vscope: traci_rs::VehicleScope,
}

impl TraciRs {
    pub fn connect(port: u16) -> Result<TraciRs, traci_rs::TraciError> {
        Ok(TraciRs {
            client: TraciClient::connect("127.0.0.1", port)?,
            vscope: traci_rs::VehicleScope::default(),
        })
    }
}

fn e(x: traci_rs::TraciError) -> anyhow::Error {
    anyhow::anyhow!("{x}")
}

fn dbl(v: Option<&TraciValue>) -> Option<f64> {
    match v {
        Some(TraciValue::Double(x)) => Some(*x),
        _ => None,
    }
}

impl TraciLink for TraciRs {
    fn version(&mut self) -> anyhow::Result<(i32, String)> {
        self.client.get_version().map_err(e)
    }

    fn subscribe_vehicle(&mut self, id: &str, emissions: bool) -> anyhow::Result<()> {
        let mut vars = vec![VAR_ROAD_ID, VAR_LANEPOSITION, VAR_SPEED];
        if emissions {
            vars.extend([VAR_FUEL, VAR_CO2]);
        }
        self.client
            .subscribe_object_variable(CMD_SUB_VEHICLE, id, 0.0, FOREVER, &vars)
            .map_err(e)
    }

    fn subscribe_simulation(&mut self) -> anyhow::Result<()> {
        self.client
            .subscribe_object_variable(
                CMD_SUB_SIM,
                "",
                0.0,
                FOREVER,
                &[VAR_COLLIDING, VAR_TELEPORTING],
            )
            .map_err(e)
    }

    fn set_speed_mode(&mut self, id: &str, mode: i32) -> anyhow::Result<()> {
        self.vscope
            .set_speed_mode(&mut self.client, id, mode)
            .map_err(e)
    }

    fn set_speed(&mut self, id: &str, v: f64) -> anyhow::Result<()> {
        self.vscope.set_speed(&mut self.client, id, v).map_err(e)
    }

    fn move_to(&mut self, id: &str, lane: &str, pos: f64) -> anyhow::Result<()> {
        self.vscope
            .move_to(&mut self.client, id, lane, pos, 0)
            .map_err(e)
    }

    fn step(&mut self) -> anyhow::Result<bool> {
        self.client.simulation_step(0.0).map_err(e)
    }

    fn vehicle(&self, id: &str) -> Option<VehState> {
        let r = self.client.vehicle.subscription_results.get(id)?;
        let road = match r.get(&VAR_ROAD_ID) {
            Some(TraciValue::String(s)) => s.clone(),
            _ => return None,
        };
        Some(VehState {
            road,
            lane_pos: dbl(r.get(&VAR_LANEPOSITION))?,
            speed: dbl(r.get(&VAR_SPEED))?,
            fuel: dbl(r.get(&VAR_FUEL)).unwrap_or(0.0),
            co2: dbl(r.get(&VAR_CO2)).unwrap_or(0.0),
        })
    }

    fn query_vehicle(&mut self, id: &str) -> anyhow::Result<VehState> {
        let c = &mut self.client;
        Ok(VehState {
            road: self.vscope.get_road_id(c, id).map_err(e)?,
            lane_pos: self.vscope.get_lane_position(c, id).map_err(e)?,
            speed: self.vscope.get_speed(c, id).map_err(e)?,
            fuel: 0.0,
            co2: 0.0,
        })
    }

    fn counts(&self) -> SimCounts {
        let Some(r) = self.client.simulation.subscription_results.get("") else {
            return SimCounts::default();
        };
        let int = |k: u8| match r.get(&k) {
            Some(TraciValue::Int(i)) => *i,
            _ => 0,
        };
        SimCounts {
            colliding: int(VAR_COLLIDING),
            teleporting: int(VAR_TELEPORTING),
        }
    }

    fn close(&mut self) -> anyhow::Result<()> {
        self.client.close().map_err(e)
    }
}

/// Which [`TraciLink`] to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Client {
    /// The `traci-rs` crate: one round trip per command; kept as the
    /// independent reference the raw client is tested against.
    TraciRs,
    /// cavsim's own client (`sumo::raw`): the step's commands in one
    /// message. The default: faster in every measurement (docs/sumo.md).
    #[default]
    Raw,
}

/// A SUMO process with a TraCI link to it.
pub struct Session {
    pub proc: SumoProcess,
    pub link: Box<dyn TraciLink>,
    pub api: i32,
    pub version: String,
    /// Longest wait for one answer.
    pub timeout: Duration,
}

impl Session {
    /// Start SUMO (or sumo-gui) on `cfg` and connect.
    pub fn start(
        sumo: &SumoInstall,
        cfg: &Path,
        gui: bool,
        timeout: Duration,
        client: Client,
    ) -> anyhow::Result<Session> {
        let dir = cfg.parent().unwrap_or(Path::new("."));
        let name = cfg
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let bin = if gui {
            sumo.gui()
                .ok_or_else(|| anyhow::anyhow!("no sumo-gui next to {}", sumo.sumo.display()))?
        } else {
            sumo.sumo.clone()
        };
        let mut args = vec!["-c".to_string(), name];
        if gui {
            args.extend(["--start".into(), "--quit-on-end".into()]);
        }
        let mut proc = SumoProcess::start(sumo, &bin, dir, &args, true)?;
        let t0 = Instant::now();
        let link: Box<dyn TraciLink> = loop {
            let r: Result<Box<dyn TraciLink>, String> = match client {
                Client::TraciRs => TraciRs::connect(proc.port)
                    .map(|l| Box::new(l) as Box<dyn TraciLink>)
                    .map_err(|e| e.to_string()),
                // the socket's own timeout backs up the watchdog, which
                // fires first and names the cause
                Client::Raw => {
                    super::raw::RawTraci::connect(proc.port, timeout + Duration::from_secs(2))
                        .map(|l| Box::new(l) as Box<dyn TraciLink>)
                        .map_err(|e| e.to_string())
                }
            };
            match r {
                Ok(l) => break l,
                Err(err) => {
                    if proc.exited().is_some() {
                        return Err(proc.failure("before TraCI could connect"));
                    }
                    if t0.elapsed() > Duration::from_secs(60) {
                        return Err(proc.failure(&format!(
                            "while connecting to port {} for 60 s ({err})",
                            proc.port
                        )));
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        };
        let mut s = Session {
            proc,
            link,
            api: 0,
            version: String::new(),
            timeout,
        };
        let (api, version) = s.call("asking for the version", |l| l.version())?;
        s.api = api;
        s.version = version;
        Ok(s)
    }

    /// One exchange with a deadline; a failure is explained from SUMO's side.
    pub fn call<T>(
        &mut self,
        what: &str,
        f: impl FnOnce(&mut dyn TraciLink) -> anyhow::Result<T>,
    ) -> anyhow::Result<T> {
        self.proc.arm(self.timeout);
        let r = f(self.link.as_mut());
        self.proc.disarm();
        match r {
            Ok(x) => Ok(x),
            Err(err) => {
                // a killed SUMO resets the socket a moment before it can be reaped
                let t0 = Instant::now();
                while self.proc.exited().is_none() && t0.elapsed() < Duration::from_millis(500) {
                    std::thread::sleep(Duration::from_millis(10));
                }
                let gone = self.proc.exited().is_some() || self.proc.timed_out();
                if gone || super::process::interrupted() {
                    Err(self.proc.failure(what))
                } else {
                    Err(err).with_context(|| format!("TraCI error {what}"))
                }
            }
        }
    }

    /// The first step, which inserts the vehicles at their departure
    /// states; then each vehicle's state as inserted, and a variable
    /// subscription on each.
    pub fn insert_and_subscribe(&mut self, ids: &[String]) -> anyhow::Result<Vec<VehState>> {
        self.call("inserting the vehicles (first step)", |l| {
            l.step().map(|_| ())
        })?;
        let mut first = Vec::with_capacity(ids.len());
        for id in ids {
            first.push(self.call("reading the initial states", |l| l.query_vehicle(id))?);
        }
        for id in ids {
            self.call("subscribing", |l| l.subscribe_vehicle(id, false))?;
        }
        Ok(first)
    }

    /// Close the link and let SUMO end (it flushes its output files).
    pub fn finish(mut self) -> anyhow::Result<()> {
        self.call("closing the connection", |l| l.close())?;
        let t0 = Instant::now();
        while self.proc.exited().is_none() && t0.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }
}
