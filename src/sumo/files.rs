//! The SUMO input files of a scenario, written with quick-xml into one
//! folder so that a user can open the `.sumocfg` in `sumo-gui`:
//! `ring.nod.xml`, `ring.edg.xml` (-> `ring.net.xml` by netconvert),
//! `ring.add.xml` (routes, and on a ring the rerouters), `ring.rou.xml`
//! (types and vehicles) and `<name>.sumocfg`. Ring construction: docs/sumo.md,
//! "Ring construction". A straight road is a line of edges long enough for
//! the whole run.

use super::locate::SumoInstall;
use crate::model::Model;
use crate::sim::{Kind, Sim, Topology};
use anyhow::{bail, Context};
use quick_xml::Writer;
use std::io;
use std::path::{Path, PathBuf};

/// How the road is cut into edges and where cavsim's coordinate 0 lies on
/// it.
#[derive(Debug, Clone)]
pub struct RingLayout {
    /// A closed ring (positions wrap), else a straight road.
    pub ring: bool,
    pub length: f64,
    pub edges: usize,
    pub edge_len: f64,
    /// cavsim position `x` sits at SUMO ring coordinate `x + phi`.
    pub phi: f64,
}

impl RingLayout {
    /// About 57 m per edge and at least 4 edges: SUMO's cost grows with the
    /// number of vehicles per lane (docs/sumo.md, "SUMO's cost per vehicle per lane").
    pub fn new(length: f64) -> RingLayout {
        let edges = ((length / 57.5).round() as usize).max(4);
        RingLayout {
            ring: true,
            length,
            edges,
            edge_len: length / edges as f64,
            phi: 0.0,
        }
    }

    /// A straight road of `length` m in edges of about 500 m; cavsim
    /// position `x` is at `x + phi` along it.
    pub fn straight(length: f64, phi: f64) -> RingLayout {
        let edges = ((length / 500.0).ceil() as usize).max(1);
        RingLayout {
            ring: false,
            length,
            edges,
            edge_len: length / edges as f64,
            phi,
        }
    }

    /// Edge index and front-bumper lane position of cavsim position `x`.
    pub fn place(&self, x: f64) -> (usize, f64) {
        let s = if self.ring {
            (x + self.phi).rem_euclid(self.length)
        } else {
            x + self.phi
        };
        let k = ((s / self.edge_len).floor() as usize).min(self.edges - 1);
        (k, s - k as f64 * self.edge_len)
    }

    /// cavsim position (on a ring reduced onto `[0, L)`) of a vehicle at
    /// `pos` on edge `e<k>`.
    pub fn ring_pos(&self, edge: usize, pos: f64) -> f64 {
        let x = edge as f64 * self.edge_len + pos - self.phi;
        if self.ring {
            x.rem_euclid(self.length)
        } else {
            x
        }
    }

    /// The edge index of a road id `e<k>` (or a lane id `e<k>_0`).
    pub fn edge_index(&self, road: &str) -> Option<usize> {
        let rest = road.strip_prefix('e')?;
        let num = rest.split('_').next()?;
        num.parse::<usize>().ok().filter(|&k| k < self.edges)
    }

    /// Signed difference `a - b` of two positions; on a ring the shorter
    /// way round, in `[-L/2, L/2)`.
    pub fn diff(&self, a: f64, b: f64) -> f64 {
        if self.ring {
            (a - b + 0.5 * self.length).rem_euclid(self.length) - 0.5 * self.length
        } else {
            a - b
        }
    }

    /// Headway (front to front) of a vehicle at `x` behind a leader at `lead`.
    pub fn headway(&self, lead: f64, x: f64) -> f64 {
        if self.ring {
            self.diff(lead, x).rem_euclid(self.length)
        } else {
            lead - x
        }
    }

    /// A lap from edge `k` (ring), or the rest of the road from it.
    fn lap_from(&self, k: usize) -> String {
        let n = if self.ring {
            self.edges
        } else {
            self.edges - k
        };
        (0..n)
            .map(|j| format!("e{}", (k + j) % self.edges))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Who moves a vehicle in SUMO.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Driver {
    /// SUMO's own car-following model (IDM or Krauss) drives it.
    Sumo,
    /// cavsim sets its speed (or position) over TraCI every step.
    Traci,
}

/// What to write besides the network and vehicles.
#[derive(Debug, Clone)]
pub struct Options {
    pub end: f64,
    pub fcd: bool,
    pub emissions: bool,
    /// Digits of SUMO's output files.
    pub precision: u32,
    pub seed: u64,
}

/// The files written, and how they map onto the scenario.
#[derive(Debug, Clone)]
pub struct Written {
    pub dir: PathBuf,
    pub cfg: PathBuf,
    pub layout: RingLayout,
    pub fcd: Option<PathBuf>,
    pub emissions: Option<PathBuf>,
    /// The emergency deceleration given to each vehicle type (m/s^2).
    pub emergency_decel: Vec<f64>,
}

/// SUMO's default emergency deceleration of a passenger car (m/s^2).
pub const DEFAULT_EMERGENCY_DECEL: f64 = 9.0;

/// Vehicle id in SUMO of cavsim vehicle `i`.
pub fn vid(i: usize) -> String {
    format!("v{i}")
}

fn num(x: f64) -> String {
    // shortest representation that reads back as the same f64
    format!("{x}")
}

fn xml_err(e: io::Error) -> anyhow::Error {
    anyhow::anyhow!("writing XML: {e}")
}

fn finish(path: &Path, w: Writer<Vec<u8>>) -> anyhow::Result<()> {
    let mut bytes = b"<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n".to_vec();
    bytes.extend(w.into_inner());
    bytes.push(b'\n');
    crate::report::write_atomic(path, &bytes)
}

/// One vehicle type per distinct (driver, model, length, emergency decel).
#[derive(Debug, Clone, PartialEq)]
struct VType {
    driver: Driver,
    kind: Kind,
    model: Model,
    length: f64,
    emergency_decel: f64,
    /// The braking a Krauss follower assumes of this vehicle (SUMO's
    /// `apparentDecel`), when one may follow it.
    apparent_decel: Option<f64>,
}

/// Write every SUMO file of a ring scenario into `dir`. `drivers[i]` says
/// who moves vehicle `i`; vehicles that SUMO drives must have IDM or Krauss
/// laws.
pub fn write_ring(
    dir: &Path,
    name: &str,
    sim: &Sim,
    drivers: &[Driver],
    emergency: &[f64],
    sumo: &SumoInstall,
    opt: &Options,
) -> anyhow::Result<Written> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let n = sim.n;
    let layout = match &sim.topology {
        Topology::Ring { length } => {
            let mut layout = RingLayout::new(*length);
            // keep every front bumper clear of an edge start, where SUMO
            // would put the rear of a just-inserted car on the previous edge
            layout.phi = choose_phi(sim, &layout);
            layout
        }
        Topology::Straight { leader } => {
            if drivers.first() == Some(&Driver::Sumo) {
                bail!("on a straight road SUMO cannot drive the platoon's head: it must be moved over TraCI");
            }
            // the last car's rear at 10 m; the head's distance over the run
            // (its profile integrated) plus room
            let lmax = sim.length.iter().cloned().fold(0.0f64, f64::max);
            let xmin = sim.x.iter().cloned().fold(f64::INFINITY, f64::min);
            let phi = 10.0 + lmax - xmin;
            let steps = (opt.end / sim.dt).ceil() as u64;
            let travel: f64 = (0..=steps)
                .map(|k| leader.speed(k as f64 * sim.dt) * sim.dt)
                .sum();
            let xmax = sim.x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            RingLayout::straight(phi + xmax + travel + 200.0, phi)
        }
    };
    let ring = layout.ring;
    let length = layout.length;
    let max_speed = (0..n)
        .filter_map(|i| match sim.model(i) {
            Model::Idm(m) => Some(m.v0),
            Model::Krauss(m) => Some(m.max_speed),
            _ => None,
        })
        .fold(30.0f64, f64::max);
    let lane_speed = max_speed.max(30.0);

    // ring: nodes on a circle, arcs between them with exact lengths;
    // straight: nodes on a line
    let r = length / (2.0 * std::f64::consts::PI);
    let e = layout.edges;
    let angle = |u: f64| 2.0 * std::f64::consts::PI * u / e as f64;
    let point = |u: f64| -> (f64, f64) {
        if ring {
            (r * angle(u).cos(), r * angle(u).sin())
        } else {
            (u * layout.edge_len, 0.0)
        }
    };
    let nodes = if ring { e } else { e + 1 };
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 4);
    w.create_element("nodes")
        .write_inner_content(|w| {
            for k in 0..nodes {
                let (x, y) = point(k as f64);
                w.create_element("node")
                    .with_attributes([
                        ("id", format!("n{k}").as_str()),
                        ("x", num(x).as_str()),
                        ("y", num(y).as_str()),
                        ("type", "priority"),
                    ])
                    .write_empty()?;
            }
            Ok(())
        })
        .map_err(xml_err)?;
    finish(&dir.join("ring.nod.xml"), w)?;

    let mut w = Writer::new_with_indent(Vec::new(), b' ', 4);
    w.create_element("edges")
        .write_inner_content(|w| {
            for k in 0..e {
                let shape = (0..=16)
                    .map(|j| {
                        let (x, y) = point(k as f64 + j as f64 / 16.0);
                        format!("{x:.6},{y:.6}")
                    })
                    .collect::<Vec<_>>()
                    .join(" ");
                w.create_element("edge")
                    .with_attributes([
                        ("id", format!("e{k}").as_str()),
                        ("from", format!("n{k}").as_str()),
                        ("to", format!("n{}", (k + 1) % nodes).as_str()),
                        ("priority", "1"),
                        ("numLanes", "1"),
                        ("speed", num(lane_speed).as_str()),
                        ("length", num(layout.edge_len).as_str()),
                        ("shape", shape.as_str()),
                    ])
                    .write_empty()?;
            }
            Ok(())
        })
        .map_err(xml_err)?;
    finish(&dir.join("ring.edg.xml"), w)?;

    let net = dir.join("ring.net.xml");
    let out = sumo
        .command(&sumo.netconvert)
        .current_dir(dir)
        .args([
            "--node-files",
            "ring.nod.xml",
            "--edge-files",
            "ring.edg.xml",
            "--output-file",
            "ring.net.xml",
            "--no-internal-links",
            "true",
            "--no-turnarounds",
            "true",
            "--precision",
            "9",
        ])
        .output()
        .with_context(|| format!("cannot run {}", sumo.netconvert.display()))?;
    if !out.status.success() || !net.is_file() {
        bail!(
            "netconvert failed on {}: {}",
            dir.join("ring.edg.xml").display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }

    // one lap from every edge; entering edge k resets the route to loop_k
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 4);
    w.create_element("additional")
        .write_inner_content(|w| {
            for k in 0..e {
                w.create_element("route")
                    .with_attributes([
                        ("id", format!("loop_{k}").as_str()),
                        ("edges", layout.lap_from(k).as_str()),
                    ])
                    .write_empty()?;
            }
            for k in (0..e).filter(|_| ring) {
                w.create_element("rerouter")
                    .with_attributes([
                        ("id", format!("rr_{k}").as_str()),
                        ("edges", format!("e{k}").as_str()),
                    ])
                    .write_inner_content(|w| {
                        w.create_element("interval")
                            .with_attributes([("begin", "0"), ("end", "1e9")])
                            .write_inner_content(|w| {
                                w.create_element("routeProbReroute")
                                    .with_attributes([
                                        ("id", format!("loop_{k}").as_str()),
                                        ("probability", "1"),
                                    ])
                                    .write_empty()?;
                                Ok(())
                            })?;
                        Ok(())
                    })?;
            }
            Ok(())
        })
        .map_err(xml_err)?;
    finish(&dir.join("ring.add.xml"), w)?;

    // vehicle types and vehicles
    let mut types: Vec<VType> = Vec::new();
    let mut type_of = Vec::with_capacity(n);
    for i in 0..n {
        let m = *sim.model(i);
        if drivers[i] == Driver::Sumo && !matches!(m, Model::Idm(_) | Model::Krauss(_)) {
            bail!(
                "vehicle {i} is driven by SUMO but its law is {}: SUMO has IDM and Krauss, not FVDM/OVM (use `cavsim sumo mirror`)",
                m.name()
            );
        }
        let ed = emergency[i];
        // a Krauss follower assumes its leader brakes as hard as the leader's
        // apparentDecel; cavsim's Krauss assumes its own decel behind a
        // vehicle moved over TraCI, so that vehicle shows the follower's, and
        // a Krauss driver its own
        let follower = if i + 1 < n {
            Some(i + 1)
        } else {
            (sim.leader_of(0) == Some(i)).then_some(0)
        };
        let apparent_decel = match (drivers[i], m, follower.map(|j| sim.model(j))) {
            (Driver::Traci, _, Some(Model::Krauss(k))) => Some(k.decel),
            (_, Model::Krauss(k), _) => Some(k.decel),
            _ => None,
        };
        let t = VType {
            driver: drivers[i],
            kind: sim.kind[i],
            model: m,
            length: sim.length[i],
            emergency_decel: ed,
            apparent_decel,
        };
        let k = match types.iter().position(|x| *x == t) {
            Some(k) => k,
            None => {
                types.push(t);
                types.len() - 1
            }
        };
        type_of.push(k);
    }
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 4);
    w.create_element("routes")
        .write_inner_content(|w| {
            for (k, t) in types.iter().enumerate() {
                let mut attrs: Vec<(String, String)> = vec![
                    ("id".into(), format!("t{k}")),
                    ("length".into(), num(t.length)),
                    ("sigma".into(), "0".into()),
                    ("speedFactor".into(), "1".into()),
                    ("speedDev".into(), "0".into()),
                    ("emergencyDecel".into(), num(t.emergency_decel)),
                    (
                        "color".into(),
                        match t.kind {
                            Kind::Cav => "1,0,0".into(),
                            Kind::Hdv => "1,1,0".into(),
                        },
                    ),
                ];
                match t.model {
                    Model::Idm(m) => {
                        attrs.extend([
                            ("carFollowModel".into(), "IDM".into()),
                            ("accel".into(), num(m.a)),
                            ("decel".into(), num(m.b)),
                            ("tau".into(), num(m.t)),
                            ("minGap".into(), num(m.s0)),
                            ("maxSpeed".into(), num(m.v0)),
                            ("delta".into(), num(m.delta)),
                            // one IDM iteration per step, whatever dt
                            ("stepping".into(), num(sim.dt)),
                        ]);
                    }
                    Model::Krauss(m) => {
                        attrs.extend([
                            ("carFollowModel".into(), "Krauss".into()),
                            ("accel".into(), num(m.accel)),
                            ("decel".into(), num(m.decel)),
                            ("tau".into(), num(m.tau)),
                            ("minGap".into(), num(m.min_gap)),
                            ("maxSpeed".into(), num(m.max_speed)),
                        ]);
                    }
                    _ => {
                        // moved by TraCI: the car-following model is unused,
                        // but keep the limits wide so SUMO's checks stay quiet
                        attrs.extend([
                            ("accel".into(), "10".into()),
                            ("decel".into(), num(t.emergency_decel)),
                            ("minGap".into(), "0.5".into()),
                            ("maxSpeed".into(), num(lane_speed)),
                        ]);
                    }
                }
                if let Some(d) = t.apparent_decel {
                    attrs.push(("apparentDecel".into(), num(d)));
                }
                if t.driver == Driver::Traci {
                    attrs.push(("guiShape".into(), "passenger/sedan".into()));
                }
                w.create_element("vType")
                    .with_attributes(attrs.iter().map(|(a, b)| (a.as_str(), b.as_str())))
                    .write_empty()?;
            }
            for (i, ty) in type_of.iter().enumerate() {
                let (k, pos) = layout.place(sim.x[i]);
                w.create_element("vehicle")
                    .with_attributes([
                        ("id", vid(i).as_str()),
                        ("type", format!("t{ty}").as_str()),
                        ("route", format!("loop_{k}").as_str()),
                        ("depart", "0"),
                        ("departLane", "0"),
                        ("departPos", num(pos).as_str()),
                        ("departSpeed", num(sim.v[i]).as_str()),
                        ("insertionChecks", "none"),
                    ])
                    .write_empty()?;
            }
            Ok(())
        })
        .map_err(xml_err)?;
    finish(&dir.join("ring.rou.xml"), w)?;

    // the configuration
    let fcd = opt.fcd.then(|| dir.join("fcd.xml"));
    let emissions = opt.emissions.then(|| dir.join("emissions.xml"));
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 4);
    let opt_el = |w: &mut Writer<Vec<u8>>, k: &str, v: &str| -> io::Result<()> {
        w.create_element(k)
            .with_attributes([("value", v)])
            .write_empty()?;
        Ok(())
    };
    w.create_element("configuration")
        .write_inner_content(|w| {
            w.create_element("input").write_inner_content(|w| {
                opt_el(w, "net-file", "ring.net.xml")?;
                opt_el(w, "route-files", "ring.rou.xml")?;
                opt_el(w, "additional-files", "ring.add.xml")
            })?;
            w.create_element("time").write_inner_content(|w| {
                opt_el(w, "begin", "0")?;
                opt_el(w, "end", &num(opt.end))?;
                opt_el(w, "step-length", &num(sim.dt))
            })?;
            w.create_element("processing").write_inner_content(|w| {
                opt_el(w, "time-to-teleport", "-1")?;
                opt_el(w, "collision.action", "warn")?;
                opt_el(w, "collision.check-junctions", "true")
            })?;
            w.create_element("random_number")
                .write_inner_content(|w| opt_el(w, "seed", &opt.seed.to_string()))?;
            w.create_element("output").write_inner_content(|w| {
                opt_el(w, "precision", &opt.precision.to_string())?;
                if fcd.is_some() {
                    opt_el(w, "fcd-output", "fcd.xml")?;
                }
                if emissions.is_some() {
                    opt_el(w, "emission-output", "emissions.xml")?;
                }
                Ok(())
            })?;
            w.create_element("report").write_inner_content(|w| {
                opt_el(w, "no-step-log", "true")?;
                opt_el(w, "duration-log.statistics", "true")
            })?;
            Ok(())
        })
        .map_err(xml_err)?;
    let cfg = dir.join(format!("{name}.sumocfg"));
    finish(&cfg, w)?;
    Ok(Written {
        dir: dir.to_path_buf(),
        cfg,
        layout,
        fcd,
        emissions,
        emergency_decel: emergency.to_vec(),
    })
}

/// The emergency deceleration of each vehicle: minus its lower acceleration
/// bound in the scenario when finite, else SUMO's default.
pub fn emergency_decels(sc: &crate::scenario::Scenario, sim: &Sim) -> Vec<f64> {
    let pick = |lo: f64| {
        if lo.is_finite() && lo < 0.0 {
            -lo
        } else {
            DEFAULT_EMERGENCY_DECEL
        }
    };
    (0..sim.n)
        .map(|i| match sim.kind[i] {
            Kind::Hdv => pick(sc.file.humans.accel_min),
            Kind::Cav => pick(
                sc.file
                    .cav
                    .as_ref()
                    .map_or(f64::NEG_INFINITY, |c| c.accel_min),
            ),
        })
        .collect()
}

/// An offset that keeps every vehicle's front at least one car length past
/// the start of its edge, when there is one (else the best found).
fn choose_phi(sim: &Sim, layout: &RingLayout) -> f64 {
    let lmax = sim.length.iter().cloned().fold(0.0f64, f64::max);
    let mut best = (f64::NEG_INFINITY, 0.0);
    let tries = 400;
    for j in 0..tries {
        let phi = layout.edge_len * j as f64 / tries as f64;
        let l = RingLayout {
            phi,
            ..layout.clone()
        };
        let worst = (0..sim.n)
            .map(|i| l.place(sim.x[i]).1)
            .fold(f64::INFINITY, f64::min);
        if worst > lmax + 0.1 {
            return phi;
        }
        if worst > best.0 {
            best = (worst, phi);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_places_and_recovers_positions() {
        let mut l = RingLayout::new(2090.909090909091);
        assert_eq!(l.edges, 36);
        l.phi = 3.25;
        for k in 0..2000 {
            let x = -(k as f64) * 10.454545454545455 + 0.3;
            let (e, pos) = l.place(x);
            assert!(e < l.edges && (0.0..l.edge_len).contains(&pos));
            let back = l.ring_pos(e, pos);
            assert!(l.diff(back, x.rem_euclid(l.length)).abs() < 1e-9);
        }
        assert_eq!(l.edge_index("e35_0"), Some(35));
        assert_eq!(l.edge_index("e36"), None);
        assert_eq!(l.edge_index(":n1_0"), None);
        // the shorter way round
        assert!((l.diff(1.0, l.length - 1.0) - 2.0).abs() < 1e-12);
        assert_eq!(l.lap_from(35).split(' ').next(), Some("e35"));
        assert_eq!(l.lap_from(35).split(' ').nth(1), Some("e0"));
    }

    #[test]
    fn small_rings_keep_four_edges() {
        let l = RingLayout::new(100.0);
        assert_eq!(l.edges, 4);
        assert_eq!(l.edge_len, 25.0);
    }
}
