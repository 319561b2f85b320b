//! Linear theory against the time domain: a straight platoon (head, CAV,
//! drawn humans) driven by a small sinusoidal head at a frequency in the
//! unstable band. The measured steady speed amplitudes must match
//! `|T_A| prod |T_i|`, the count of humans whose amplitude stays at or below
//! the head's must equal `n_stable(w)`, and the headway of a CAV behind
//! `n` humans must stay within `h* +- Delta` exactly when `n <= n_s/e(w)`.

use cavsim::inventory::Inventory;
use cavsim::model::{CavController, Model, VStarSource};
use cavsim::sim::{Kind, LeaderProfile, Sim, Topology, UpdateRule, VehicleSpec};
use cavsim::stability::design::{Problem, Settings};
use cavsim::stability::humans::{draw_many, humans_from_inventory};
use cavsim::stability::platoon::counts_at;
use cavsim::stability::tf::{hdv_log_abs, hdv_t};
use cavsim::stability::{CavGains, FreqGrid, GainSource, Hearing, Human};
use num_complex::Complex64;
use std::f64::consts::PI;
use std::path::Path;

const V_BASE: f64 = 8.0;
/// Largest step; the step used divides the period exactly.
const DT_MAX: f64 = 0.001;
const H_CAV: f64 = 20.0;

fn pool() -> Vec<Human> {
    let inv = Inventory::read(Path::new("tests/data/inventory_small.json")).unwrap();
    // every human at its own equilibrium headway for the head's speed
    humans_from_inventory(&inv, GainSource::Speed { speed: V_BASE }).unwrap()
}

/// One follower of the platoon: a human of the pool or the CAV.
#[derive(Clone, Copy)]
enum Veh<'a> {
    Human(&'a Human),
    Cav(CavGains),
}

/// Head (cosine-phase sine of amplitude `amp` m/s, so that the head's
/// position deviation `amp/w sin(w t)` has zero mean) then `order`, each at
/// its equilibrium headway.
fn step_for(w: f64) -> f64 {
    let period = 2.0 * PI / w;
    period / (period / DT_MAX).ceil()
}

fn platoon(order: &[Veh], w: f64, amp: f64) -> Sim {
    platoon_with(order, w, amp, VStarSource::Fixed { value: V_BASE })
}

fn platoon_with(order: &[Veh], w: f64, amp: f64, v_star: VStarSource) -> Sim {
    let period = 2.0 * PI / w;
    let head = LeaderProfile::Sine {
        speed: V_BASE,
        amplitude: amp,
        period,
        start: -period / 4.0,
    };
    let mut specs = vec![VehicleSpec {
        kind: Kind::Hdv,
        model: Model::Cav(CavController {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            lambda2: 0.0,
            lambda3: 0.0,
        }),
        tau: 0.0,
        length: 4.5,
        accel_min: f64::NEG_INFINITY,
        accel_max: f64::INFINITY,
        x0: 0.0,
        v0: V_BASE + amp,
    }];
    let mut x = 0.0;
    for v in order {
        let (kind, model, tau, h) = match v {
            Veh::Human(h) => (Kind::Hdv, h.model, h.tau, h.headway),
            Veh::Cav(g) => (
                Kind::Cav,
                Model::Cav(CavController {
                    k1: g.k1,
                    k2: g.k2,
                    k3: g.k3,
                    lambda2: 0.0,
                    lambda3: H_CAV,
                }),
                0.0,
                H_CAV,
            ),
        };
        x -= h;
        specs.push(VehicleSpec {
            kind,
            model,
            tau,
            length: 4.5,
            accel_min: f64::NEG_INFINITY,
            accel_max: f64::INFINITY,
            x0: x,
            v0: V_BASE,
        });
    }
    Sim::new(
        Topology::Straight { leader: head },
        specs,
        step_for(w),
        UpdateRule::Ballistic,
        v_star,
    )
}

struct Measured {
    /// Speed amplitude at `w` of every vehicle (0 = head).
    speed_amp: Vec<f64>,
    /// Headway amplitude at `w` and largest deviation from the initial
    /// (equilibrium) headway over the window.
    headway_amp: Vec<f64>,
    headway_dev: Vec<f64>,
}

/// Run `warm` periods of transient, then project speeds and headways on
/// `e^{-j w t}` over `window` whole periods.
fn measure(mut sim: Sim, w: f64, warm: usize, window: usize) -> Measured {
    let n = sim.n;
    let h0 = sim.h.clone();
    let dt = sim.dt;
    let steps_per = |p: usize| (p as f64 * 2.0 * PI / w / dt).round() as usize;
    for _ in 0..steps_per(warm) {
        sim.step();
    }
    let m = steps_per(window);
    let mut sv = vec![Complex64::new(0.0, 0.0); n];
    let mut sh = vec![Complex64::new(0.0, 0.0); n];
    let mut dev = vec![0.0f64; n];
    for _ in 0..m {
        sim.step();
        let e = Complex64::from_polar(1.0, -w * sim.t);
        for i in 0..n {
            sv[i] += e * sim.v[i];
            if i > 0 {
                sh[i] += e * sim.h[i];
                dev[i] = dev[i].max((sim.h[i] - h0[i]).abs());
            }
        }
        assert!(sim.collisions.is_empty());
    }
    // the window is a whole number of periods (the step divides the
    // period), so the constant parts drop out of the projection
    Measured {
        speed_amp: sv.iter().map(|s| 2.0 * s.norm() / m as f64).collect(),
        headway_amp: sh.iter().map(|s| 2.0 * s.norm() / m as f64).collect(),
        headway_dev: dev,
    }
}

/// Design gains for `seq` on a coarse grid (the full search is tested
/// elsewhere).
fn designed(pool: &[Human], seq: &[usize], eta: f64) -> CavGains {
    let s = Settings {
        grid: 12,
        freqs: 200,
        humans: seq.len(),
        eta,
        ..Settings::default()
    };
    let p = Problem::with_sequences(pool, s, vec![seq.to_vec()]);
    let (o, _) = cavsim::stability::design::search(&p);
    p.cav(o.best)
}

/// A frequency in the unstable band where `n_stable(w)` is as small as
/// possible while every prefix product stays at least 6 % away from 1 (so
/// that the discrete simulation cannot flip the count), with room behind.
fn pick_frequency(humans: &[&Human], top: f64, log_bound: impl Fn(f64) -> f64) -> (f64, usize) {
    let mut best: Option<(usize, f64, f64)> = None;
    for i in 1..400 {
        let w = top * i as f64 / 400.0;
        let mut s = log_bound(w);
        let mut margin = s.abs();
        let mut count = None;
        for (k, h) in humans.iter().enumerate() {
            s += hdv_log_abs(h.gains, h.tau, w);
            if count.is_none() {
                margin = margin.min(s.abs());
                if s > 0.0 {
                    count = Some(k);
                }
            }
        }
        let Some(c) = count else { continue };
        if margin < 0.06 || c == 0 {
            continue;
        }
        if best.is_none_or(|b| (c, -margin) < (b.0, -b.1)) {
            best = Some((c, margin, w));
        }
    }
    let b = best.expect("no frequency with a clear count");
    (b.2, b.0)
}

fn predicted_ratio(cav: &CavGains, humans: &[&Human], upto: usize, w: f64) -> f64 {
    humans[..upto]
        .iter()
        .fold(cav.t(w), |acc, h| acc * hdv_t(h.gains, h.tau, w))
        .norm()
}

/// The same with every delay lengthened by `extra`: the ballistic step
/// holds each acceleration for one step, a delay of half a step.
fn predicted_ratio_delayed(
    cav: &CavGains,
    humans: &[&Human],
    upto: usize,
    w: f64,
    extra: f64,
) -> f64 {
    let g = cavsim::model::Gains {
        k1: cav.k1,
        k2: cav.k2 + cav.k1 * cav.lambda2,
        k3: cav.k3,
    };
    humans[..upto]
        .iter()
        .fold(hdv_t(g, extra, w), |acc, h| {
            acc * hdv_t(h.gains, h.tau + extra, w)
        })
        .norm()
}

fn check_stable_count(cav: CavGains, seq_len: usize, seed: u64) {
    let pool = pool();
    let seq = draw_many(&pool, seq_len, 1, seed).remove(0);
    let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
    let top = FreqGrid::band_top(&pool, cavsim::stability::platoon::Band::Union);
    let (w, n_pred_scan) = pick_frequency(&humans, top, |w| cav.log_abs(w));
    let (n_pred, _) = counts_at(&humans, &cav, 2.0, w, &Hearing::Constant);
    assert_eq!(n_pred, n_pred_scan);
    let mut order = vec![Veh::Cav(cav)];
    order.extend(humans.iter().map(|h| Veh::Human(h)));
    let amp = 0.01;
    let m = measure(platoon(&order, w, amp), w, 120, 40);
    let head = m.speed_amp[0];
    assert!((head - amp).abs() < 1e-3 * amp, "head amplitude {head}");
    let mut worst: f64 = 0.0;
    let mut worst_half_step: f64 = 0.0;
    let dt = step_for(w);
    for i in 1..m.speed_amp.len() {
        let pred = predicted_ratio(&cav, &humans, i - 1, w);
        let pred_half = predicted_ratio_delayed(&cav, &humans, i - 1, w, dt / 2.0);
        let meas = m.speed_amp[i] / head;
        let rel = (meas - pred).abs() / pred;
        let rel_half = (meas - pred_half).abs() / pred_half;
        worst = worst.max(rel);
        worst_half_step = worst_half_step.max(rel_half);
        eprintln!("w {w:.4}: vehicle {i}: measured ratio {meas:.5}, predicted {pred:.5} (rel {rel:.2e}); with dt/2 more delay {pred_half:.5} (rel {rel_half:.2e})");
        assert!(rel < 0.03, "vehicle {i}: measured {meas}, predicted {pred}");
    }
    // what remains is the step's half-step delay: accounting for it leaves
    // an order-dt^2 residual
    assert!(
        worst_half_step < 0.1 * worst.max(1e-3),
        "{worst_half_step} vs {worst}"
    );
    // humans behind the CAV (vehicles 2..) counted until the first whose
    // amplitude exceeds the head's
    let n_meas = m.speed_amp[2..].iter().take_while(|&&a| a <= head).count();
    eprintln!(
        "gains {:?}: w {w:.4} rad/s, n_stable predicted {n_pred}, measured {n_meas}, worst ratio error {worst:.2e} ({worst_half_step:.2e} with the half-step delay)",
        [cav.k1, cav.k2, cav.k3]
    );
    assert_eq!(n_meas, n_pred);
    // headways of the humans behind the CAV: |T_A prod_{j<i} T_j| |1 - T_i| beta_d
    let eta = 2.0;
    let beta_d = amp / w;
    let delta = eta * beta_d;
    let (_, n_se) = counts_at(&humans, &cav, eta, w, &Hearing::Constant);
    let cav_h = (1.0 - cav.t(w)).norm() * beta_d;
    eprintln!(
        "  CAV headway amplitude {:.5} m (predicted {cav_h:.5}), Delta = eta beta_d = {delta:.5} m, n_s/e(w) = {n_se}",
        m.headway_amp[1]
    );
    assert!((m.headway_amp[1] - cav_h).abs() < 0.03 * cav_h);
    for i in 1..=humans.len() {
        let h = humans[i - 1];
        let up = humans[..i - 1]
            .iter()
            .fold(cav.t(w), |acc, g| acc * hdv_t(g.gains, g.tau, w));
        let p = (up * (1.0 - hdv_t(h.gains, h.tau, w))).norm() * beta_d;
        let q = m.headway_amp[i + 1];
        eprintln!(
            "  human {i}: headway amplitude {q:.5} m (predicted {p:.5}), max deviation {:.5} m, within Delta: {}{}",
            m.headway_dev[i + 1],
            m.headway_dev[i + 1] <= delta,
            if i <= n_se { " (counted in n_s/e)" } else { "" }
        );
        assert!((q - p).abs() < 0.03 * p);
        if i <= n_se {
            // not implied by Eq. 40 in general (it bounds the headway of a
            // CAV behind the humans), observed here: see results/design.md
            assert!(m.headway_dev[i + 1] <= delta, "human {i} left the bounds");
        }
    }
}

#[test]
fn designed_cav_amplitudes_and_count_match_theory() {
    let pool = pool();
    let seq = draw_many(&pool, 8, 1, 7).remove(0);
    let cav = designed(&pool, &seq, 2.0);
    assert!(cav.condition() >= 0.0);
    check_stable_count(cav, 8, 7);
}

#[test]
fn gap_regulating_cav_amplitudes_and_count_match_theory() {
    // k1 > 0: the CAV also holds its gap; Eq. 33 holds (2.72 > 0)
    let cav = CavGains::new(0.4, 1.2, 0.8, 0.0);
    assert!(cav.condition() > 0.0);
    check_stable_count(cav, 8, 11);
}

#[test]
fn cav_headway_behind_humans_respects_eq40() {
    // Eq. 40 bounds |1 - T_A| prod_{i<=n} |T_i| beta_d: the headway of a
    // CAV that receives the head's disturbance through n humans. Check it
    // as such: head, humans 1..n, CAV, for n = n_s/e(w) (inside the bounds)
    // and n_s/e(w) + 1 (outside).
    let pool = pool();
    let eta = 2.0;
    let seq = draw_many(&pool, 8, 1, 7).remove(0);
    let cav = designed(&pool, &seq, eta);
    let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
    let top = FreqGrid::band_top(&pool, cavsim::stability::platoon::Band::Union);
    let (w, n_se) = pick_frequency(&humans, top, |w| cav.log_abs_one_minus(w) - eta.ln());
    assert_eq!(counts_at(&humans, &cav, eta, w, &Hearing::Constant).1, n_se);
    // linear regime: a small disturbance with the bounds scaled to it
    let amp = 0.01;
    let beta_d = amp / w;
    let delta = eta * beta_d;
    for (n, inside) in [(n_se, true), (n_se + 1, false)] {
        let mut order: Vec<Veh> = humans[..n].iter().map(|h| Veh::Human(h)).collect();
        order.push(Veh::Cav(cav));
        let m = measure(platoon(&order, w, amp), w, 120, 40);
        let last = order.len();
        let through: Complex64 = humans[..n].iter().fold(Complex64::new(1.0, 0.0), |acc, h| {
            acc * hdv_t(h.gains, h.tau, w)
        });
        let pred = (1.0 - cav.t(w)).norm() * through.norm() * beta_d;
        let meas = m.headway_amp[last];
        eprintln!(
            "w {w:.4}: CAV behind {n} humans: headway amplitude {meas:.5} m (predicted {pred:.5}), max deviation {:.5} m, Delta {delta:.5} m",
            m.headway_dev[last]
        );
        assert!((meas - pred).abs() < 0.03 * pred);
        assert_eq!(m.headway_dev[last] <= delta, inside, "n = {n}");
        // the humans' own headways against linear theory:
        // |prod_{j<i} T_j| |1 - T_i| beta_d
        for i in 1..=n {
            let h = humans[i - 1];
            let up: Complex64 = humans[..i - 1]
                .iter()
                .fold(Complex64::new(1.0, 0.0), |acc, g| {
                    acc * hdv_t(g.gains, g.tau, w)
                });
            let p = (up * (1.0 - hdv_t(h.gains, h.tau, w))).norm() * beta_d;
            let q = m.headway_amp[i];
            eprintln!(
                "  human {i}: headway amplitude {q:.5} (predicted {p:.5}), max deviation {:.5}, within Delta: {}",
                m.headway_dev[i],
                m.headway_dev[i] <= delta
            );
            assert!((q - p).abs() < 0.03 * p);
        }
    }
}

#[test]
fn delay_margin_separates_decaying_from_growing_followers() {
    // one human behind a steady head, headway displaced by 0.1 m: the
    // closed-form delay margin must split decay from growth
    let pool = pool();
    let h = &pool[0];
    let margin = cavsim::stability::delay_margin(h.gains);
    let run = |tau: f64| {
        let mut hh = h.clone();
        hh.tau = tau;
        let mut sim = Sim::new(
            Topology::Straight {
                leader: LeaderProfile::Constant { speed: V_BASE },
            },
            vec![
                VehicleSpec {
                    kind: Kind::Hdv,
                    model: hh.model,
                    tau: 0.0,
                    length: 4.5,
                    accel_min: f64::NEG_INFINITY,
                    accel_max: f64::INFINITY,
                    x0: 0.0,
                    v0: V_BASE,
                },
                VehicleSpec {
                    kind: Kind::Hdv,
                    model: hh.model,
                    tau,
                    length: 4.5,
                    accel_min: f64::NEG_INFINITY,
                    accel_max: f64::INFINITY,
                    x0: -hh.headway - 0.1,
                    v0: V_BASE,
                },
            ],
            0.001,
            UpdateRule::Ballistic,
            VStarSource::Fixed { value: V_BASE },
        );
        let dev = |s: &Sim| (s.h[1] - hh.headway).abs();
        let mut early: f64 = 0.0;
        let mut late: f64 = 0.0;
        for k in 0..120_000 {
            sim.step();
            if (10_000..30_000).contains(&k) {
                early = early.max(dev(&sim));
            }
            if k >= 100_000 {
                late = late.max(dev(&sim));
            }
        }
        late / early
    };
    assert!(
        run(0.9 * margin) < 0.5,
        "below the margin the follower settles"
    );
    assert!(run(1.1 * margin) > 2.0, "beyond it the oscillation grows");
}

#[test]
fn idm_humans_follow_their_numeric_linearisation() {
    // the transfer function holds for any law linearised to (k1, k2, k3):
    // delayed IDM drivers with gains from `Model::gains_at`
    let mk = |v0: f64, t: f64, a: f64, tau: f64| {
        let model = Model::Idm(cavsim::model::Idm {
            v0,
            t,
            a,
            b: 1.5,
            s0: 2.0,
            delta: 4.0,
        });
        let h = model.equilibrium_headway(V_BASE, 4.5, V_BASE).unwrap();
        Human {
            entry: 0,
            pair_id: "idm".into(),
            gains: model.gains_at(h, 4.5, V_BASE, V_BASE),
            tau,
            headway: h,
            model,
        }
    };
    let humans = [
        mk(15.0, 1.2, 1.0, 0.5),
        mk(12.0, 1.0, 0.8, 0.7),
        mk(18.0, 1.5, 1.4, 0.3),
    ];
    let refs: Vec<&Human> = humans.iter().collect();
    let cav = CavGains::new(0.3, 1.0, 0.6, 0.0);
    let mut order = vec![Veh::Cav(cav)];
    order.extend(refs.iter().map(|h| Veh::Human(h)));
    for w in [0.3, 0.8] {
        let m = measure(platoon(&order, w, 0.01), w, 60, 20);
        let dt = step_for(w);
        for i in 1..m.speed_amp.len() {
            let meas = m.speed_amp[i] / m.speed_amp[0];
            let pred = predicted_ratio_delayed(&cav, &refs, i - 1, w, dt / 2.0);
            eprintln!("IDM w {w}: vehicle {i}: measured {meas:.5}, predicted {pred:.5}");
            assert!((meas - pred).abs() < 1e-3 * pred, "w {w}, vehicle {i}");
        }
    }
}

#[test]
fn heard_v_star_amplitudes_match_the_v_star_aware_transfer_function() {
    // a CAV that hears its leader's speed 0.3 s late through a 1 s filter
    // (docs/stability.md, "v* heard from ahead"), then four humans
    let (delay, filter) = (0.3, 1.0);
    let heard = VStarSource::Ahead {
        count: 1,
        range: 1e4,
        delay,
        filter,
    };
    let hearing = Hearing::of(&heard);
    let cav = CavGains::new(0.1, 0.8, 0.3, 0.0);
    let pool = pool();
    let seq = draw_many(&pool, 4, 1, 5).remove(0);
    let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
    let top = FreqGrid::band_top(&pool, cavsim::stability::platoon::Band::Union);
    let mut order = vec![Veh::Cav(cav)];
    order.extend(humans.iter().map(|h| Veh::Human(h)));
    let amp = 0.01;
    for frac in [0.2, 0.5, 0.8] {
        let w = frac * top;
        let m = measure(platoon_with(&order, w, amp, heard), w, 120, 40);
        let head = m.speed_amp[0];
        let mut t = cav.t_with(w, &hearing);
        // the constant-v* theory is far off here: the test can tell them apart
        let paper = cav.t(w).norm();
        assert!(
            (t.norm() - paper).abs() > 0.05 * paper,
            "w {w}: {} vs {paper}",
            t.norm()
        );
        for i in 1..m.speed_amp.len() {
            if i > 1 {
                let h = humans[i - 2];
                t *= hdv_t(h.gains, h.tau, w);
            }
            let meas = m.speed_amp[i] / head;
            let rel = (meas - t.norm()).abs() / t.norm();
            eprintln!(
                "w {w:.4}: vehicle {i}: measured {meas:.5}, predicted {:.5} (rel {rel:.2e})",
                t.norm()
            );
            assert!(
                rel < 0.02,
                "w {w}, vehicle {i}: measured {meas}, predicted {}",
                t.norm()
            );
        }
    }
}
