//! The engine: vehicle state as flat arrays, reaction-delay buffers, the
//! fixed-step integrator, on the road of `road` (who follows whom, where a
//! collision begins). Positions are front bumpers and are kept unwrapped
//! (a ring position is reduced modulo the length only for output), so that
//! headways stay exact for any number of laps.

mod bounds;
mod caps;
mod columns;
mod driver;
mod ends;
mod external;
mod extremes;
mod flags;
mod fleet;
mod history;
pub mod integrate;
mod lanes;
mod laws;
pub mod leader;
pub mod local;
pub mod metrics;
mod modes;
mod normals;
mod pages;
mod parallel;
mod pass;
pub mod road;
pub mod run;
mod runs;
mod state;
mod stream;
mod update4;
mod vstar;

pub use bounds::bound;
pub(crate) use bounds::{bound4, bound4_inside, inside_lanes4};
pub use driver::Noise;
pub use fleet::Fleet;
pub use history::{Delay, History};
pub use integrate::UpdateRule;
pub use leader::LeaderProfile;
pub use pages::HugePages;
pub use road::{Collision, LaneShapes, RoadLayout, Topology};
pub use state::State;
pub use vstar::VStarFeed;

use crate::model::{Model, VStarSource};
use extremes::Watch;
use pass::{Hits, Pass};
use road::check_collision;
use serde::{Deserialize, Serialize};

/// Human-driven or automated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Hdv,
    Cav,
}

impl Kind {
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Hdv => "hdv",
            Kind::Cav => "cav",
        }
    }
}

/// Everything the engine needs to know about one vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpec {
    pub kind: Kind,
    pub model: Model,
    /// Reaction (HDV) or communication/actuation (CAV) delay (s).
    pub tau: f64,
    /// Vehicle length (m).
    pub length: f64,
    /// Acceleration bounds applied after the law (m/s^2); infinite = none.
    pub accel_min: f64,
    pub accel_max: f64,
    pub x0: f64,
    pub v0: f64,
}

pub struct Sim {
    pub n: usize,
    pub dt: f64,
    /// Time of the current state (s).
    pub t: f64,
    pub steps: u64,
    pub topology: Topology,
    pub rule: UpdateRule,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    /// Acceleration applied in the last step.
    pub a: Vec<f64>,
    /// Headway (front to front) and speed difference of the current state;
    /// `h[0]` of a straight platoon is infinite.
    pub h: Vec<f64>,
    pub dv: Vec<f64>,
    pub kind: Vec<Kind>,
    pub length: Vec<f64>,
    leader_len: Vec<f64>,
    model: Vec<Model>,
    /// `Model::constant_behind` of each vehicle, computed once.
    constant_behind: Vec<f64>,
    delay: Vec<Delay>,
    a_lo: Vec<f64>,
    a_hi: Vec<f64>,
    hist: Option<History>,
    v_star_feed: VStarFeed,
    /// The `v*` each CAV was given in the last step (humans: unused).
    v_star: Vec<f64>,
    in_collision: Vec<bool>,
    pub collisions: Vec<Collision>,
    /// SUMO's lane look-ahead (`--sumo-compat` runs only; see `lanes`).
    view: Option<RoadLayout>,
    /// Safety rules and driver noise (off unless set).
    extras: driver::Extras,
    /// The CAVs' accelerations imposed for the next step (off unless set).
    external: external::External,
    /// Chunks a step of a large road is split into (`set_threads`).
    threads: usize,
    /// Runs of one kind of driver (`runs`); empty until found
    /// ([`Sim::prepare`]), and again when the safety rules change.
    runs: Vec<u8>,
    /// Whether FVDM drivers share the road with drivers of other laws
    /// (`laws`).
    mixed: bool,
}

impl Sim {
    pub fn new(
        topology: Topology,
        vehicles: Vec<VehicleSpec>,
        dt: f64,
        rule: UpdateRule,
        v_star_source: VStarSource,
    ) -> Sim {
        let fleet = Fleet::from_specs(vehicles);
        Sim::of_fleet(topology, &fleet, dt, rule, v_star_source)
    }

    /// [`Sim::new`] of a fleet's vehicles.
    pub fn of_fleet(
        topology: Topology,
        fleet: &Fleet,
        dt: f64,
        rule: UpdateRule,
        v_star_source: VStarSource,
    ) -> Sim {
        let n = fleet.len();
        assert!(n > 0, "a simulation needs at least one vehicle");
        let c = columns::Columns::of(fleet, topology.is_ring(), dt);
        let max_delay = c
            .delay
            .iter()
            .copied()
            .max_by(|a, b| (a.steps as f64 + a.frac).total_cmp(&(b.steps as f64 + b.frac)))
            .unwrap();
        let any_delay = c.delay.iter().any(|d| d.steps > 0 || d.frac > 0.0);
        let mixed = c.fvdm > 0 && c.fvdm < n;
        let mut sim = Sim {
            n,
            dt,
            t: 0.0,
            steps: 0,
            rule,
            x: c.x,
            v: c.v,
            a: vec![0.0; n],
            h: vec![0.0; n],
            dv: vec![0.0; n],
            kind: c.kind,
            length: c.length,
            leader_len: c.leader_len,
            model: c.model,
            constant_behind: c.constant_behind,
            delay: c.delay,
            a_lo: c.a_lo,
            a_hi: c.a_hi,
            hist: if any_delay {
                Some(History::new(n, max_delay))
            } else {
                None
            },
            v_star_feed: VStarFeed::new(v_star_source, c.cavs.clone(), dt),
            v_star: vec![0.0; n],
            in_collision: vec![false; n],
            collisions: Vec::with_capacity(64),
            view: None,
            extras: driver::Extras::off(n),
            external: external::External::new(c.cavs),
            threads: 1,
            runs: Vec::new(),
            mixed,
            topology,
        };
        sim.perceive();
        if let Some(hist) = sim.hist.as_mut() {
            hist.fill(&sim.h, &sim.v, &sim.dv);
        }
        sim
    }

    /// Make the humans react to the vehicles SUMO's drivers see (its lane
    /// look-ahead, `lanes`) instead of their leader alone; `None` restores the
    /// normal law. For reproducing SUMO only.
    pub fn set_lane_view(&mut self, view: Option<RoadLayout>) {
        self.view = view;
    }

    /// Step roads of at least `parallel::MIN_VEHICLES` vehicles in
    /// `threads` chunks on rayon's current pool (1: one thread). The run is
    /// the same whatever the count (docs/architecture.md, "Threads").
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// The chunks a step is split into ([`Sim::set_threads`]).
    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn model(&self, i: usize) -> &Model {
        &self.model[i]
    }

    /// Reaction delay of vehicle `i` (s).
    pub fn delay_of(&self, i: usize) -> f64 {
        self.delay[i].seconds(self.dt)
    }

    /// Vehicle `i`'s delay line: its delay in steps and fraction.
    pub fn delay(&self, i: usize) -> Delay {
        self.delay[i]
    }

    /// Vehicle `i`'s acceleration bounds `(accel_min, accel_max)`.
    pub fn bounds(&self, i: usize) -> (f64, f64) {
        (self.a_lo[i], self.a_hi[i])
    }

    /// Where the CAVs' `v*` comes from.
    pub fn v_star_source(&self) -> VStarSource {
        self.v_star_feed.source()
    }

    /// The `v*` CAV `i` was given in the last step.
    pub fn v_star_of(&self, i: usize) -> f64 {
        self.v_star[i]
    }

    pub fn leader_len(&self, i: usize) -> f64 {
        self.leader_len[i]
    }

    /// Index of the vehicle that `i` follows, if any.
    pub fn leader_of(&self, i: usize) -> Option<usize> {
        road::leader(self.topology.is_ring(), self.n, i)
    }

    /// Position for output: reduced onto `[0, L)` on a ring.
    pub fn position(&self, i: usize) -> f64 {
        self.state().position(i)
    }

    /// Find the runs of one driver ([`runs::runs`]) now, if the drivers
    /// changed since they were last found, rather than at the next step: a
    /// set-up that changes the drivers after [`Sim::new`] (their safety
    /// rules) finds them once.
    pub fn prepare(&mut self) {
        if self.runs.len() != self.n {
            self.renew_runs();
        }
    }

    /// [`runs::runs`] of the present drivers.
    fn renew_runs(&mut self) {
        let law = |i: usize| &self.model[i];
        self.runs = runs::runs(self.n, law, |i| runs::Driver {
            constant: self.constant_behind[i],
            delay: self.delay[i],
            bounds: (self.a_lo[i], self.a_hi[i]),
            leader_len: self.leader_len[i],
            safety: &self.extras.safety[i],
        });
    }

    /// Headways and speed differences of the current state, and collision
    /// bookkeeping. Runs once per step.
    fn perceive(&mut self) {
        let n = self.n;
        match self.topology {
            Topology::Ring { length } => {
                self.h[0] = self.x[n - 1] + length - self.x[0];
                self.dv[0] = self.v[n - 1] - self.v[0];
            }
            Topology::Straight { .. } => {
                self.h[0] = f64::INFINITY;
                self.dv[0] = 0.0;
            }
        }
        for i in 1..n {
            (self.h[i], self.dv[i]) = road::sense(&self.x, &self.v, i);
        }
        for i in 0..n {
            let (ll, was) = (&self.leader_len, &mut self.in_collision[i]);
            check_collision(ll[i], was, &mut self.collisions, n, i, self.h[i], self.t);
        }
    }

    /// Advance one step of `dt`. One fused pass per vehicle: delayed inputs,
    /// law, update, then the new headway (its leader, `i - 1`, is already
    /// updated), so the state is read and written once.
    pub fn step(&mut self) {
        self.step_in::<false>(None)
    }

    /// The time the next step reaches (s).
    fn next_t(&self) -> f64 {
        (self.steps + 1) as f64 * self.dt
    }

    /// [`Sim::step`], taking the new state's per-vehicle measures in the
    /// update pass (`metrics::Observer::watch`).
    fn step_watched(&mut self, watch: Watch<'_>) {
        self.step_in::<true>(Some(watch))
    }

    /// The step, `WATCHED` or not: two copies of the code, so that the
    /// plain step's has no trace of the watch (one copy with a branch on
    /// it made the sweeps' steps 6 % slower).
    fn step_in<const WATCHED: bool>(&mut self, watch: Option<Watch<'_>>) {
        self.prepare();
        let mut watch = if WATCHED { watch } else { None };
        self.v_star_feed.update(&self.v, &self.h, &mut self.v_star);
        let (n, dt, t_new) = (self.n, self.dt, self.next_t());
        let Sim {
            x,
            v,
            a,
            h,
            dv,
            leader_len,
            model,
            constant_behind,
            delay,
            a_lo,
            a_hi,
            hist,
            in_collision,
            collisions,
            topology,
            rule,
            v_star,
            length,
            kind,
            view,
            extras,
            external,
            threads,
            runs,
            mixed,
            ..
        } = self;
        let (x, v, a, h, dv) = (
            &mut x[..n],
            &mut v[..n],
            &mut a[..n],
            &mut h[..n],
            &mut dv[..n],
        );
        let (leader_len, model, constant_behind, delay) = (
            &leader_len[..n],
            &model[..n],
            &constant_behind[..n],
            &delay[..n],
        );
        let (a_lo, a_hi) = (&a_lo[..n], &a_hi[..n]);
        let in_collision = &mut in_collision[..n];
        let (length, kind) = (&length[..n], &kind[..n]);
        let rule = *rule;
        let v_star = &v_star[..n];
        let first = ends::move_head(topology, x, v, a, dt, t_new);
        let mut pass = Pass {
            x,
            v,
            a,
            h,
            dv,
            leader_len,
            model,
            constant_behind,
            delay,
            a_lo,
            a_hi,
            safety: &extras.safety[..n],
            xi: &extras.xi[..n],
            runs: &runs[..n],
            mixed: *mixed,
            v_star,
            dt,
        };
        // monomorphised (`Pass::run_any`): no per-vehicle branch, and an empty
        // hook without a view or imposed accelerations
        let none = |_: lanes::ViewIn<'_>| {};
        let (cap, noisy) = (extras.on, extras.noisy());
        let hits = Hits {
            in_collision: &mut *in_collision,
            collisions: &mut *collisions,
            t_new,
            watch: watch.as_mut().map(Watch::reborrow),
        };
        let on = (hist.as_mut(), hits);
        match view.as_ref() {
            // the CAVs' imposed accelerations: out of line, as SUMO's view
            None if external.on => pass = pass.run_imposed(first, on, rule, (cap, noisy), external),
            None if *threads > 1 && n >= parallel::MIN_VEHICLES => {
                pass = parallel::run(pass, first, on, (rule, *threads), (cap, noisy))
            }
            None => pass.run_any::<WATCHED>(first, on, rule, (cap, noisy), none),
            Some(view) => {
                pass = pass.run_viewed(first, on, rule, |st| {
                    view.constrain(st, length, kind, first)
                })
            }
        }
        let Pass { x, v, h, dv, .. } = pass;
        let collide = (leader_len, in_collision, collisions);
        ends::close_ring(topology, [x, v, h, dv], collide, t_new);
        ends::vehicle_zero([v, h, dv, leader_len], watch.as_mut(), hist.as_mut());
        self.end_step(t_new);
    }

    /// What follows every step's pass: the noise terms advance (every law
    /// has read them), imposed accelerations end (they hold for one step)
    /// and the clock moves on.
    fn end_step(&mut self, t_new: f64) {
        self.extras.advance_noise();
        self.external.on = false;
        self.steps += 1;
        self.t = t_new;
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod watched_tests;
