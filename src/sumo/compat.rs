//! What a scenario must be for SUMO to drive its humans, and how cavsim is
//! made to step as SUMO does (`--sumo-compat`): shared by the three modes
//! (docs/sumo.md).

use super::files;
use crate::model::Model;
use crate::scenario::Scenario;
use anyhow::bail;

/// Make a scenario's humans update as SUMO does: Euler with the new speed,
/// and the speed change bounded below by SUMO's emergency deceleration (the
/// upper bound `accel` is never exceeded by the IDM law itself, and the
/// Krauss law, SUMO's speed law, holds every other bound of SUMO's).
pub fn apply_sumo_compat(sc: &Scenario) -> anyhow::Result<Scenario> {
    Ok(sc.with_sumo_compat(files::DEFAULT_EMERGENCY_DECEL)?)
}

/// Refuse a scenario whose humans SUMO cannot drive natively, or not as
/// cavsim would.
pub fn check_sumo_humans(sc: &Scenario, sim: &crate::sim::Sim, mode: &str) -> anyhow::Result<()> {
    if let Some(tau) = &sc.file().humans.tau {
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
    if sc.file().humans.safety != crate::scenario::SafetySpec::None
        || sc.file().humans.noise.is_some()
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
    let b = sc.build(seed.unwrap_or(sc.file().seed))?;
    if mode == "mirror" {
        return Ok(());
    }
    check_sumo_humans(sc, &b.sim, mode)
}
