//! Calibration of human drivers against measured trajectories: one model per
//! leader-follower pair, fitted by a genetic algorithm to the measured
//! headways, collected into a model inventory (`inventory.json`).

pub mod dynamics;
pub mod ensemble;

pub mod objective;
pub mod optim;
pub mod space;

use crate::data::PairTrace;
use crate::inventory::{Inventory, InventoryEntry, INVENTORY_FORMAT};
use crate::model::Model;
use crate::sim::UpdateRule;
use objective::{BatchWorkspace, Errors, Objective, Workspace, BATCH};
use optim::{GaSettings, OptResult, Optimizer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use space::ParamSpace;

/// What a fit minimises (docs/calibrate.md, "Objective").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
pub enum ObjectiveKind {
    /// The paper's mixed headway error `F_mix`.
    #[default]
    #[serde(rename = "mix")]
    #[value(name = "mix")]
    Mix,
    /// `F_mix` plus the weighted band log-gain mismatch of the replayed
    /// follower against the measured one (`dynamics::GainMatch`).
    #[serde(rename = "mix+gain")]
    #[value(name = "mix+gain")]
    MixGain,
}

/// Everything that determines a calibration run's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Settings {
    pub space: ParamSpace,
    pub ga: GaSettings,
    pub optimizer: Optimizer,
    pub rule: UpdateRule,
    pub seed: u64,
    /// Calibrate on this leading fraction of each pair and report the error
    /// on the rest (`None`: calibrate on the whole pair).
    pub validate: Option<f64>,
    /// Reject fits whose delay is at or beyond their delay margin
    /// (`Gains::delay_margin` at the mean measured headway).
    #[serde(default)]
    pub require_stable: bool,
    /// How each fit's dynamics are measured against its pair's.
    pub spectra: crate::spectra::Settings,
    pub objective: ObjectiveKind,
    /// Weight of the gain term of `mix+gain`.
    pub gain_weight: f64,
    /// Independent seeded fits per pair (`ensemble`); 1: one fit, as before.
    pub restarts: usize,
    /// Fits within this relative objective of the best join the ensemble.
    pub ensemble_tolerance: f64,
}

impl Settings {
    pub fn new(space: ParamSpace, seed: u64) -> Settings {
        Settings {
            space,
            ga: GaSettings::default(),
            optimizer: Optimizer::Ga,
            rule: UpdateRule::Ballistic,
            seed,
            validate: None,
            require_stable: false,
            spectra: crate::spectra::Settings::default(),
            objective: ObjectiveKind::Mix,
            gain_weight: 0.25,
            restarts: 1,
            ensemble_tolerance: 0.05,
        }
    }
}

/// One calibrated pair.
#[derive(Debug, Clone, PartialEq)]
pub struct PairOutcome {
    pub entry: InventoryEntry,
    /// Best and mean error per generation.
    pub history: Vec<(f64, f64)>,
}

/// The random stream of pair `index` of a run: it depends on the run's seed
/// and the pair's position in the input only, never on which thread runs it.
pub fn pair_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// Frames calibrated on when validating with fraction `f`.
pub fn split(n: usize, f: f64) -> usize {
    ((n as f64 * f).round() as usize).clamp(0, n)
}

/// Run the configured optimiser on one objective.
pub fn optimise(obj: &Objective, s: &Settings, rng: &mut ChaCha8Rng) -> OptResult {
    optimise_with(obj, s, None, rng)
}

/// [`optimise`], adding the `mix+gain` term when `gain` is given.
pub fn optimise_with(
    obj: &Objective,
    s: &Settings,
    gain: Option<&dynamics::GainMatch>,
    rng: &mut ChaCha8Rng,
) -> OptResult {
    if let Some(gm) = gain {
        return optimise_gain(obj, s, gm, rng);
    }
    let sp = &s.space;
    let mut ws = Workspace::new(sp.max_tau(), obj.dt);
    let mut batch = BatchWorkspace::new(sp.max_tau(), obj.dt);
    let dim = sp.dim();
    let h_mean = obj.s_data().iter().sum::<f64>() / obj.len() as f64;
    // candidates waiting for a full batch: (index, law, tau)
    let mut queue: Vec<(usize, Model, f64)> = Vec::with_capacity(BATCH);
    let f = |u: &[f64], out: &mut [f64]| {
        queue.clear();
        for (i, g) in u.chunks_exact(dim).enumerate() {
            let (law, tau) = sp.decode(g);
            if let Some(p) = stability_penalty(s, &law, tau, h_mean, obj.leader_length) {
                out[i] = p;
                continue;
            }
            queue.push((i, law, tau));
            if queue.len() == BATCH {
                let laws = std::array::from_fn(|l| queue[l].1);
                let taus = std::array::from_fn(|l| queue[l].2);
                let got = obj.f_mix_batch(&laws, &taus, &mut batch);
                for (q, f) in queue.iter().zip(got) {
                    out[q.0] = f;
                }
                queue.clear();
            }
        }
        for &(i, law, tau) in &queue {
            out[i] = obj.f_mix(&law, tau, &mut ws);
        }
    };
    search(s, f, rng)
}

/// The `mix+gain` search: one candidate at a time, `F_mix` and then, for a
/// collision-free follower, its band gains.
fn optimise_gain(
    obj: &Objective,
    s: &Settings,
    gm: &dynamics::GainMatch,
    rng: &mut ChaCha8Rng,
) -> OptResult {
    let mut gm = gm.clone();
    let sp = &s.space;
    let mut ws = Workspace::new(sp.max_tau(), obj.dt);
    let mut v = vec![0.0; obj.len()];
    let h_mean = obj.s_data().iter().sum::<f64>() / obj.len() as f64;
    let dim = sp.dim();
    let f = |u: &[f64], out: &mut [f64]| {
        for (i, g) in u.chunks_exact(dim).enumerate() {
            let (law, tau) = sp.decode(g);
            if let Some(p) = stability_penalty(s, &law, tau, h_mean, obj.leader_length) {
                out[i] = p;
                continue;
            }
            let mix = obj.f_mix(&law, tau, &mut ws);
            out[i] = if mix >= objective::COLLISION_PENALTY {
                mix
            } else {
                obj.replay_into(&law, tau, &mut ws, &mut v);
                mix + gm.penalty(&v)
            };
        }
    };
    search(s, f, rng)
}

/// The configured optimiser over the objective `f` of a batch of candidates.
fn search<F: FnMut(&[f64], &mut [f64])>(s: &Settings, f: F, rng: &mut ChaCha8Rng) -> OptResult {
    match s.optimizer {
        Optimizer::Ga => optim::ga(s.space.dim(), f, &s.ga, rng),
        Optimizer::De => optim::de(s.space.dim(), f, &s.ga, rng),
    }
}

/// With `--require-stable`, the score of a candidate beyond its delay
/// margin: worse than any collision penalty, and graded so that the search
/// is led back towards the stable region. `None` for a candidate to simulate.
fn stability_penalty(
    s: &Settings,
    law: &Model,
    tau: f64,
    h: f64,
    leader_length: f64,
) -> Option<f64> {
    if !s.require_stable {
        return None;
    }
    unstable_excess(law, tau, h, leader_length).map(|excess| 1e4 * (1.0 + excess))
}

/// How far `tau` is at or beyond the delay margin of `law` linearised at
/// headway `h` (s), or `None` when the driver is locally stable there.
pub fn unstable_excess(law: &Model, tau: f64, h: f64, leader_length: f64) -> Option<f64> {
    let g = InventoryEntry::gains_for(law, h, leader_length);
    let margin = g.delay_margin();
    (tau >= margin).then_some(tau - margin)
}

/// Calibrate pair number `index` of the input.
pub fn calibrate_pair(pair: &PairTrace, index: usize, s: &Settings) -> anyhow::Result<PairOutcome> {
    let n = pair.len();
    let n_cal = match s.validate {
        Some(f) => split(n, f),
        None => n,
    };
    if n_cal < 10 || (s.validate.is_some() && n - n_cal < 10) {
        anyhow::bail!(
            "pair {}: {n} frames are too few to calibrate{}",
            pair.pair_id,
            if s.validate.is_some() {
                " and validate (need 10 in each part)"
            } else {
                " (need 10)"
            }
        );
    }
    let obj = Objective::new(pair, 0, n_cal, s.rule);
    let gain = match s.objective {
        ObjectiveKind::Mix => None,
        ObjectiveKind::MixGain => {
            dynamics::GainMatch::new(&obj, &pair.v_follower[..n_cal], &s.spectra, s.gain_weight)?
        }
    };
    let mut fits = Vec::with_capacity(s.restarts.max(1));
    let mut runs = Vec::with_capacity(s.restarts.max(1));
    for k in 0..s.restarts.max(1) {
        let mut rng = ensemble::restart_rng(s.seed, index, k);
        let r = optimise_with(&obj, s, gain.as_ref(), &mut rng);
        let (law, tau) = s.space.decode(&r.best);
        let f_mix = obj.f_mix(&law, tau, &mut Workspace::new(tau, pair.dt));
        fits.push(ensemble::Fit {
            law,
            tau,
            objective: r.best_f,
            f_mix,
        });
        runs.push(r);
    }
    let b = ensemble::best(&fits);
    let r = runs.swap_remove(b);
    let (law, tau) = (fits[b].law, fits[b].tau);
    let mut ws = Workspace::new(tau, pair.dt);
    let fit = obj.evaluate(&law, tau, &mut ws);
    let val: Option<Errors> = s
        .validate
        .map(|_| Objective::new(pair, n_cal, n, s.rule).evaluate(&law, tau, &mut ws));
    let mean_headway = (0..n).map(|k| pair.headway(k)).sum::<f64>() / n as f64;
    let mean_speed = pair.v_follower.iter().sum::<f64>() / n as f64;
    let mut entry = InventoryEntry {
        pair_id: pair.pair_id.clone(),
        follower_id: pair.follower_id,
        leader_id: pair.leader_id,
        first_frame: pair.first_frame,
        frames: n,
        params: law,
        tau,
        f_mix: fit.f_mix,
        f_rel: fit.f_rel,
        f_abs: fit.f_abs,
        generations: r.generations,
        evaluations: r.evaluations,
        mean_headway,
        mean_speed,
        leader_length: pair.leader_length,
        gains: InventoryEntry::gains_for(&law, mean_headway, pair.leader_length),
        f_mix_validation: val.map(|e| e.f_mix),
        f_rel_validation: val.map(|e| e.f_rel),
        f_abs_validation: val.map(|e| e.f_abs),
        calibration_frames: s.validate.map(|_| n_cal),
        dynamics: dynamics::dynamics(pair, &law, tau, s.rule, &s.spectra)?,
        ensemble: Vec::new(),
        ensemble_unstable_share: None,
    };
    if s.restarts > 1 {
        entry.ensemble = ensemble::members(
            &fits,
            s.ensemble_tolerance,
            mean_headway,
            pair.leader_length,
        );
        entry.ensemble_unstable_share = Some(ensemble::unstable_share(&entry.ensemble));
    }
    Ok(PairOutcome {
        entry,
        history: r.history,
    })
}

/// Calibrate `pairs` (with their indices in the input) in parallel on the
/// current rayon pool; `done` is called once per finished pair, from any
/// thread. Results come back in input order.
pub fn calibrate_all(
    pairs: &[(usize, &PairTrace)],
    s: &Settings,
    done: &(dyn Fn() + Sync),
) -> Vec<anyhow::Result<PairOutcome>> {
    pairs
        .par_iter()
        // one task per pair: pairs differ in length by up to three times, and
        // work stealing balances single pairs better than rayon's halving
        .with_max_len(1)
        .map(|(i, p)| {
            let r = calibrate_pair(p, *i, s);
            done();
            r
        })
        .collect()
}

/// The inventory of a run; `extra` is merged into the recorded settings
/// (input file, loader options, ...).
pub fn inventory(
    entries: Vec<InventoryEntry>,
    s: &Settings,
    extra: serde_json::Value,
) -> Inventory {
    let mut settings = serde_json::to_value(s).unwrap_or_default();
    if let (Some(obj), serde_json::Value::Object(more)) = (settings.as_object_mut(), extra) {
        obj.extend(more);
    }
    Inventory {
        format: INVENTORY_FORMAT.to_string(),
        seed: s.seed,
        settings,
        entries,
    }
}

/// The `q`-quantile (0..1) of `xs` by linear interpolation; NaN if empty.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let r = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, w) = (r.floor() as usize, r - r.floor());
    if i + 1 < v.len() {
        v[i] + w * (v[i + 1] - v[i])
    } else {
        v[i]
    }
}
