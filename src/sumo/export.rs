//! `cavsim sumo export`: a scenario's SUMO files (network through
//! netconvert, vehicle types, routes, `.sumocfg`) without running SUMO, so
//! that `sumo-gui -c` opens the scenario (docs/sumo.md, "Export").

use super::files::{self, Driver, Options, Written};
use super::locate::SumoInstall;
use super::xml;
use crate::model::Model;
use crate::scenario::Scenario;
use crate::sim::{Kind, Topology};
use std::path::Path;

/// What was exported: the files, and how many vehicles SUMO drives itself.
pub struct Exported {
    pub written: Written,
    pub vehicles: usize,
    pub sumo_driven: usize,
}

/// Write the SUMO files of `sc` (drawn with `seed`) into `dir`. SUMO's own
/// IDM or Krauss drives the humans with those laws; the CAVs, a straight
/// road's head and humans of other laws are the vehicles cavsim would
/// drive over TraCI, and SUMO moves them by its default model when the
/// files are opened alone.
pub fn export(
    sc: &Scenario,
    seed: u64,
    sumo: &SumoInstall,
    dir: &Path,
) -> anyhow::Result<Exported> {
    let b = sc.build(seed)?;
    let sim = &b.sim;
    let head = matches!(sim.topology, Topology::Straight { .. });
    let drivers: Vec<Driver> = (0..sim.n)
        .map(|i| match (sim.kind[i], sim.model(i)) {
            _ if i == 0 && head => Driver::Traci,
            (Kind::Hdv, Model::Idm(_) | Model::Krauss(_)) => Driver::Sumo,
            _ => Driver::Traci,
        })
        .collect();
    let emergency = files::emergency_decels(sim);
    let opt = Options {
        end: b.duration + sim.dt,
        fcd: false,
        emissions: false,
        precision: 8,
        seed,
    };
    let written = xml::write_inputs(dir, &sc.name, sim, &drivers, &emergency, sumo, &opt)?;
    Ok(Exported {
        written,
        vehicles: sim.n,
        sumo_driven: drivers.iter().filter(|d| **d == Driver::Sumo).count(),
    })
}
