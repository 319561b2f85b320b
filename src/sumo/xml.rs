//! The XML of SUMO's input files (docs/sumo.md, "The SUMO files" and "Ring
//! construction"), one function per file, written with quick-xml; the
//! network goes through netconvert.

use super::files::{layout_for, vid, Driver, Options, Routes, Written};
use super::locate::SumoInstall;
use crate::model::Model;
use crate::sim::{Kind, RoadLayout, Sim};
use anyhow::{bail, Context};
use quick_xml::Writer;
use std::io;
use std::path::{Path, PathBuf};

/// Write every SUMO input file of a scenario, ring or straight, into
/// `dir`. `drivers[i]` says who moves vehicle `i`; vehicles that SUMO drives
/// must have IDM or Krauss laws.
pub fn write_inputs(
    dir: &Path,
    name: &str,
    sim: &Sim,
    drivers: &[Driver],
    emergency: &[f64],
    sumo: &SumoInstall,
    opt: &Options,
) -> anyhow::Result<Written> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let layout = layout_for(sim, drivers, opt)?;
    let lane_speed = lane_speed(sim);
    write_network(dir, &layout, lane_speed, sumo)?;
    write_additional(dir, &layout)?;
    let (types, type_of) = vehicle_types(sim, drivers, emergency)?;
    write_routes(dir, sim, &layout, &types, &type_of, lane_speed)?;
    let (cfg, fcd, emissions) = write_config(dir, name, sim.dt, opt)?;
    Ok(Written {
        dir: dir.to_path_buf(),
        cfg,
        layout,
        fcd,
        emissions,
        emergency_decel: emergency.to_vec(),
    })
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
pub(super) struct VType {
    driver: Driver,
    kind: Kind,
    model: Model,
    length: f64,
    emergency_decel: f64,
    /// The braking a Krauss follower assumes of this vehicle (SUMO's
    /// `apparentDecel`), when one may follow it.
    apparent_decel: Option<f64>,
}

/// The lane speed limit: at least 30 m/s, and above every SUMO driver's
/// maximum speed.
pub(super) fn lane_speed(sim: &Sim) -> f64 {
    let max_speed = (0..sim.n)
        .filter_map(|i| match sim.model(i) {
            Model::Idm(m) => Some(m.v0),
            Model::Krauss(m) => Some(m.max_speed),
            _ => None,
        })
        .fold(30.0f64, f64::max);
    max_speed.max(30.0)
}

/// `ring.nod.xml` and `ring.edg.xml` (ring: nodes on a circle, arcs with
/// exact lengths; straight: nodes on a line), then `ring.net.xml` by netconvert.
pub(super) fn write_network(
    dir: &Path,
    layout: &RoadLayout,
    lane_speed: f64,
    sumo: &SumoInstall,
) -> anyhow::Result<()> {
    let ring = layout.ring;
    // ring: nodes on a circle, arcs between them with exact lengths;
    // straight: nodes on a line
    let e = layout.edges;
    let point = |u: f64| layout.point(u);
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
                let m = RoadLayout::SHAPE_POINTS;
                let shape = (0..=m)
                    .map(|j| {
                        let (x, y) = point(k as f64 + j as f64 / m as f64);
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

    Ok(())
}

/// `ring.add.xml`: the routes (`files::Routes`), and on a ring a rerouter
/// on each route's first edge that gives it to every vehicle entering there.
pub(super) fn write_additional(dir: &Path, layout: &RoadLayout) -> anyhow::Result<()> {
    let routes = Routes::new(layout);
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 4);
    w.create_element("additional")
        .write_inner_content(|w| {
            for j in 0..routes.count() {
                let (id, _, edges) = routes.route(j);
                w.create_element("route")
                    .with_attributes([("id", id.as_str()), ("edges", edges.as_str())])
                    .write_empty()?;
            }
            for j in (0..routes.count()).filter(|_| layout.ring) {
                let (id, first, _) = routes.route(j);
                w.create_element("rerouter")
                    .with_attributes([
                        ("id", format!("rr_{j}").as_str()),
                        ("edges", format!("e{first}").as_str()),
                    ])
                    .write_inner_content(|w| {
                        w.create_element("interval")
                            .with_attributes([("begin", "0"), ("end", "1e9")])
                            .write_inner_content(|w| {
                                w.create_element("routeProbReroute")
                                    .with_attributes([("id", id.as_str()), ("probability", "1")])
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

    Ok(())
}

/// One vehicle type per distinct (driver, model, length, emergency decel),
/// and each vehicle's type.
pub(super) fn vehicle_types(
    sim: &Sim,
    drivers: &[Driver],
    emergency: &[f64],
) -> anyhow::Result<(Vec<VType>, Vec<usize>)> {
    let n = sim.n;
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
    Ok((types, type_of))
}

/// `ring.rou.xml`: the vehicle types and the vehicles at their exact
/// positions and speeds.
pub(super) fn write_routes(
    dir: &Path,
    sim: &Sim,
    layout: &RoadLayout,
    types: &[VType],
    type_of: &[usize],
    lane_speed: f64,
) -> anyhow::Result<()> {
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
            let routes = Routes::new(layout);
            for (i, ty) in type_of.iter().enumerate() {
                let (k, pos) = layout.place(sim.x[i]);
                let (route, at) = routes.start(k);
                w.create_element("vehicle")
                    .with_attributes([
                        ("id", vid(i).as_str()),
                        ("type", format!("t{ty}").as_str()),
                        ("route", route.as_str()),
                        ("departEdge", at.to_string().as_str()),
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

    Ok(())
}

/// `<name>.sumocfg`; returns the paths of the FCD and emission outputs it
/// asks for.
pub(super) fn write_config(
    dir: &Path,
    name: &str,
    dt: f64,
    opt: &Options,
) -> anyhow::Result<(PathBuf, Option<PathBuf>, Option<PathBuf>)> {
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
                opt_el(w, "step-length", &num(dt))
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
    Ok((cfg, fcd, emissions))
}
