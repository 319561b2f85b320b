//! What a scenario becomes for one seed: where the CAVs go, each vehicle's
//! drawn law and delay, and the initial state (common speed, headways, the
//! perturbation). Every draw of `build` comes from one ChaCha8 stream of the
//! seed in a fixed order (placement, then the humans front to back), so a
//! seed gives the same vehicles on every run.

use super::equilibria::{solve_speed, Equilibria, Near};
use super::schema::*;
use super::{draw, realism};
use super::{Instance, Scenario, ScenarioError};
use crate::model::{CavController, Model, VStarSource};
use crate::sim::{road, Fleet, Kind, LeaderProfile, Sim, Topology, VehicleSpec};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::borrow::Cow;

/// The vehicle that vehicle `i` of `n` follows (`sim::road`).
fn leader(i: usize, n: usize, ring: bool) -> Option<usize> {
    road::leader(ring, n, i)
}

/// For each vehicle, its place behind the nearest CAV ahead in following
/// order (1 directly behind it, `usize::MAX` with no CAV ahead). Two passes,
/// so that on a ring the count carries over the wrap.
fn since_cav(is_cav: &[bool], ring: bool) -> Vec<usize> {
    let n = is_cav.len();
    let mut since = vec![usize::MAX; n];
    for _ in 0..2 {
        for i in 0..n {
            let Some(lead) = leader(i, n, ring) else {
                continue;
            };
            since[i] = if is_cav[lead] {
                1
            } else {
                since[lead].saturating_add(1)
            };
        }
    }
    since
}

/// The humans' drivers drawn so far whose draw needed no random number
/// after the pick of their law: by inventory entry (times `stride`, plus the
/// ensemble member), or 0 for a law of fixed parameters.
struct Known {
    stride: usize,
    driver: Vec<Option<u32>>,
}

impl Known {
    fn new(sc: &Scenario) -> Known {
        let (entries, stride) = match &sc.inventory {
            Some(inv) if sc.ensemble => {
                let most = inv.entries.iter().map(|e| e.ensemble.len()).max();
                (inv.entries.len(), most.unwrap_or(0).max(1))
            }
            Some(inv) => (inv.entries.len(), 1),
            None => (1, 1),
        };
        Known {
            stride,
            driver: vec![None; entries * stride],
        }
    }
}

impl Scenario {
    /// The CAV law with its gains (target headway filled in by `build`).
    fn cav_law(&self) -> Option<CavController> {
        let c = self.file.cav.as_ref()?;
        let g = match (&c.gains, &self.design_gains) {
            (Some(g), _) => crate::model::Gains {
                k1: g.k1,
                k2: g.k2,
                k3: g.k3,
            },
            (None, Some(g)) => *g,
            _ => return None,
        };
        Some(CavController {
            k1: g.k1,
            k2: g.k2,
            k3: g.k3,
            lambda2: c.lambda2,
            lambda3: c.lambda3.unwrap_or(f64::NAN),
        })
    }

    /// Draw everything for `seed` and set up the simulation.
    pub fn build(&self, seed: u64) -> Result<Instance, ScenarioError> {
        let f = &self.file;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let placement = f.cav.as_ref().map(|c| c.placement).unwrap_or_default();
        let cav_idx = draw::place(self.eligible(), self.cav_count(), placement, &mut rng);
        let mut fleet = self.draw_fleet(&cav_idx, &mut rng);
        let v_star_source = f.cav.as_ref().map(|c| c.v_star).unwrap_or_default();
        let topology = match &f.road {
            Road::Ring { length } => Topology::Ring { length: *length },
            Road::Straight => Topology::Straight {
                leader: f.leader.clone().unwrap(),
            },
        };
        self.initial_state(&mut fleet, &topology, v_star_source)?;
        let mut sim = Sim::of_fleet(topology, &fleet, f.time.dt, f.time.update, v_star_source);
        self.attach_realism(&mut sim, &fleet, seed);
        sim.prepare();
        Ok(Instance {
            sim,
            seed,
            duration: f.time.duration,
            warmup: f.time.warmup,
            interval: f.output.interval,
            trajectories: f.output.trajectories,
            plots: f.output.plots,
            cav_indices: cav_idx,
        })
    }

    /// Every vehicle's driver, not yet placed: the CAVs at `cav_idx` (a
    /// driver each, as each gets its own target headway), the humans drawn
    /// front to back.
    fn draw_fleet(&self, cav_idx: &[usize], rng: &mut ChaCha8Rng) -> Fleet {
        let n = self.vehicle_count();
        let mut is_cav = vec![false; n];
        for &i in cav_idx {
            is_cav[i] = true;
        }
        // none without CAVs (a million places were 8 MB)
        let since_cav = (!cav_idx.is_empty()).then(|| since_cav(&is_cav, self.is_ring()));
        let h = &self.file.humans;
        let law = h
            .model
            .as_deref()
            .map(|name| draw::LawDraw::new(name, &h.params));
        let mut fleet = Fleet::with_capacity(n);
        let mut known = Known::new(self);
        for i in 0..n {
            let d = if is_cav[i] {
                fleet.add_driver(self.cav_spec())
            } else {
                let since = since_cav.as_ref().map_or(usize::MAX, |s| s[i]);
                self.human_driver(since, law.as_ref(), rng, &mut fleet, &mut known)
            };
            fleet.push(d, 0.0, 0.0);
        }
        fleet
    }

    fn cav_spec(&self) -> VehicleSpec {
        let f = &self.file;
        let c = f.cav.as_ref().unwrap();
        VehicleSpec {
            kind: Kind::Cav,
            model: Model::Cav(self.cav_law().unwrap()),
            tau: c.tau,
            length: f.vehicles.cav_length.unwrap_or(f.vehicles.length),
            accel_min: c.accel_min,
            accel_max: c.accel_max,
            x0: 0.0,
            v0: 0.0,
        }
    }

    /// A human `since_cav` places behind the nearest CAV ahead (see
    /// [`since_cav`]): its law and delay, with the `humans.behind_cav`
    /// overrides when it is close enough. Its driver in `fleet`: one drawn
    /// before if every draw after the pick of its law needs no random
    /// number (`known`), else a new one.
    fn human_driver(
        &self,
        since_cav: usize,
        law: Option<&draw::LawDraw>,
        rng: &mut ChaCha8Rng,
        fleet: &mut Fleet,
        known: &mut Known,
    ) -> usize {
        let h = &self.file.humans;
        let (law, tau, key) = self.human_law(law, known.stride, rng);
        // a driver drawn before if nothing after the pick needs a draw: no
        // delay drawn, no overrides behind a CAV
        let behind = h.behind_cav.as_ref().filter(|b| since_cav <= b.count);
        let tau_fixed = h.tau.as_ref().is_none_or(|s| draw::fixed(s).is_some());
        let key = key.filter(|_| tau_fixed && behind.is_none());
        if let Some(d) = key.and_then(|k| known.driver[k]) {
            // the law not copied: a copy through the stack waited on its
            // stores (a twentieth of a million drivers' set-up)
            return d as usize;
        }
        let (mut model, mut tau) = (law.into_owned(), tau);
        if let Some(spec) = &h.tau {
            tau = draw::sample(spec, rng).max(0.0);
        }
        if let Some(b) = behind {
            draw::apply_overrides(&mut model, &b.params, rng);
            if let Some(spec) = &b.tau {
                tau = draw::sample(spec, rng).max(0.0);
            }
        }
        let d = fleet.add_driver(VehicleSpec {
            kind: Kind::Hdv,
            model,
            tau,
            length: self.file.vehicles.length,
            accel_min: h.accel_min,
            accel_max: h.accel_max,
            x0: 0.0,
            v0: 0.0,
        });
        if let Some(k) = key {
            known.driver[k] = Some(d as u32);
        }
        d
    }

    /// A human's law and delay: an inventory driver (its best fit, or one of
    /// its ensemble's), or `law` drawn from `humans.params` with no delay.
    /// With them, the law's place in [`Known`] (entry times `stride` plus
    /// member; 0 for a law of fixed parameters), if it has one.
    fn human_law<'a>(
        &'a self,
        law: Option<&'a draw::LawDraw>,
        stride: usize,
        rng: &mut ChaCha8Rng,
    ) -> (Cow<'a, Model>, f64, Option<usize>) {
        match &self.inventory {
            Some(inv) => {
                let k = draw::pick_index(inv.entries.len(), rng);
                let e = &inv.entries[k];
                if self.ensemble {
                    let j = draw::pick_index(e.ensemble.len(), rng);
                    let m = &e.ensemble[j];
                    (Cow::Borrowed(&m.params), m.tau, Some(k * stride + j))
                } else {
                    (Cow::Borrowed(&e.params), e.tau, Some(k))
                }
            }
            None => {
                let law = law.expect("humans.model or an inventory");
                match law.fixed_law() {
                    Some(m) => (Cow::Borrowed(m), 0.0, Some(0)),
                    None => (Cow::Owned(law.draw(rng)), 0.0, None),
                }
            }
        }
    }

    /// Initial positions and speeds (and the CAVs' default target headway).
    fn initial_state(
        &self,
        fleet: &mut Fleet,
        topology: &Topology,
        vsrc: VStarSource,
    ) -> Result<(), ScenarioError> {
        let n = fleet.len();
        let ring = matches!(topology, Topology::Ring { .. });
        let eq = Equilibria::new(fleet, ring, vsrc.fixed());
        let (v_common, heads) = match topology {
            Topology::Ring { length } => self.ring_start(&eq, *length),
            Topology::Straight { leader } => self.straight_start(&eq, leader)?,
        };
        // each vehicle placed `heads[i]` behind its leader, at the common
        // speed; a CAV's target headway set on its own driver
        let mut x0 = 0.0;
        for (i, &head) in heads.iter().enumerate() {
            let d = fleet.of[i] as usize;
            if let Model::Cav(c) = &mut fleet.drivers[d].model {
                if c.lambda3.is_nan() {
                    let h = if leader(i, n, ring).is_none() {
                        0.0
                    } else {
                        head
                    };
                    c.lambda3 = h - c.lambda2 * v_common;
                }
            }
            if i > 0 {
                x0 -= head;
            }
            (fleet.x0[i], fleet.v0[i]) = (x0, v_common);
        }
        if let Some(p) = &self.file.initial.perturbation {
            fleet.x0[p.vehicle] += p.dx;
            fleet.v0[p.vehicle] = (fleet.v0[p.vehicle] + p.dv).max(0.0);
        }
        Ok(())
    }

    /// A ring's common speed (`initial.speed`, or the speed at which the
    /// mean equilibrium headway fills the ring) and headways (uniform, or
    /// each vehicle's equilibrium headway rescaled to close the ring
    /// exactly).
    fn ring_start(&self, eq: &Equilibria, length: f64) -> (f64, Vec<f64>) {
        let n = eq.fleet.len();
        let init = &self.file.initial;
        let target = length / n as f64;
        let v = match &init.speed {
            Some(SpeedInit::Value(v)) => *v,
            // no vehicle has an equilibrium law (only gap-free CAVs):
            // the speed the scenario's humans would have
            _ if (0..n).all(|i| eq.headway(i, 1.0).is_none()) => match eq.fixed_vstar {
                Some(v) => v,
                None => self.reference_human_speed(target),
            },
            _ => solve_speed(Near { eq, target }, target),
        };
        let equilibrium = init.spacing == Some(Spacing::Named(SpacingRule::Equilibrium));
        // the mean, for vehicles without an equilibrium of their own: once
        let mean = std::cell::OnceCell::new();
        // one vector of a million headways, rescaled in place
        let mut heads = if equilibrium {
            eq.headways(v)
                .map(|h| {
                    h.or_else(|| *mean.get_or_init(|| eq.mean(v)))
                        .unwrap_or(target)
                })
                .collect::<Vec<f64>>()
        } else {
            vec![target; n]
        };
        let total: f64 = heads.iter().sum();
        for h in &mut heads {
            *h = *h * length / total;
        }
        (v, heads)
    }

    /// A straight platoon's common speed (`initial.speed`, or the leader
    /// profile's) and headways (`initial.spacing` in metres, or each
    /// vehicle's equilibrium headway at that speed).
    fn straight_start(
        &self,
        eq: &Equilibria,
        profile: &LeaderProfile,
    ) -> Result<(f64, Vec<f64>), ScenarioError> {
        let init = &self.file.initial;
        let v = match &init.speed {
            Some(SpeedInit::Value(v)) => *v,
            _ => profile.initial_speed(),
        };
        let mean = std::cell::OnceCell::new();
        let heads = (0..eq.fleet.len())
            .map(|i| match init.spacing {
                Some(Spacing::Headway(h)) => Ok(h),
                _ if i == 0 => Ok(f64::INFINITY),
                _ => eq
                    .headway(i, v)
                    .or_else(|| *mean.get_or_init(|| eq.mean(v)))
                    .map(|h| h.max(self.start_floor(eq.fleet, i, v)))
                    .ok_or_else(|| {
                        self.err(
                            "initial.spacing",
                            format!("no equilibrium headway exists at the leader's speed {v} m/s: give a headway in metres"),
                        )
                    }),
            })
            .collect::<Result<Vec<f64>, _>>()?;
        Ok((v, heads))
    }

    /// The smallest equilibrium start of vehicle `i` behind vehicle `i - 1`
    /// at speed `v` that its safety rule allows: below it the rule would
    /// brake from the first step, or the platoon would start overlapping
    /// where a law's equilibrium at a near standstill is shorter than a car
    /// (docs/safety.md, "Starting gaps").
    fn start_floor(&self, fleet: &Fleet, i: usize, v: f64) -> f64 {
        let f = &self.file;
        let me = fleet.spec(i);
        let rule = match me.kind {
            Kind::Cav => f.cav.as_ref().map(|c| &c.safety),
            _ => Some(&f.humans.safety),
        };
        let gap = rule.map_or(0.0, |r| realism::start_gap(r, v, me.tau, f.time.dt));
        fleet.spec(i - 1).length + gap
    }

    /// Equilibrium speed at headway `h` of the scenario's typical human: the
    /// mean over the inventory, or the central value of each parameter.
    fn reference_human_speed(&self, h: f64) -> f64 {
        let l = self.file.vehicles.length;
        if let Some(inv) = &self.inventory {
            let s: f64 = inv
                .entries
                .iter()
                .map(|e| e.params.equilibrium_speed(h, l, 0.0))
                .sum();
            return s / inv.entries.len() as f64;
        }
        let central: std::collections::BTreeMap<String, ParamSpec> = self
            .file
            .humans
            .params
            .iter()
            .map(|(k, p)| {
                let c = match p {
                    ParamSpec::Fixed(x) => *x,
                    ParamSpec::Dist(Dist::Normal { mean, min, max, .. }) => mean.clamp(*min, *max),
                    ParamSpec::Dist(Dist::Uniform { low, high }) => 0.5 * (low + high),
                    ParamSpec::Dist(Dist::Lognormal { median, .. }) => *median,
                };
                (k.clone(), ParamSpec::Fixed(c))
            })
            .collect();
        let name = self.file.humans.model.as_deref().unwrap_or("fvdm");
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        draw::model(name, &central, &mut rng).equilibrium_speed(h, l, 0.0)
    }
}
