//! The platoon measures against independent computations: a closed form
//! for identical humans, the direct O(N) definition, grid refinement, and
//! the inventory's stored gains against its parameters.

use cavsim::inventory::{Inventory, InventoryEntry};
use cavsim::model::Gains;
use cavsim::model::{Fvdm, Model};
use cavsim::stability::design::{percentile, search, Problem, Settings};
use cavsim::stability::humans::{draw_many, humans_from_inventory};
use cavsim::stability::platoon::{counts_at, Band, PoolTable};
use cavsim::stability::tf::hdv_log_abs;
use cavsim::stability::{w0_exact, CavGains, FreqGrid, GainSource, Hearing, Human, PlatoonTable};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn inventory() -> Inventory {
    Inventory::read(Path::new("tests/data/inventory_small.json")).unwrap()
}

fn pool() -> Vec<Human> {
    humans_from_inventory(&inventory(), GainSource::Inventory).unwrap()
}

fn human(g: Gains, tau: f64) -> Human {
    Human {
        entry: 0,
        pair_id: "x".into(),
        gains: g,
        tau,
        headway: 0.0,
        model: Model::Fvdm(Fvdm {
            alpha: g.k2,
            beta: g.k3,
            v0: 1.0,
            m: 1.0,
            bf: 0.0,
            bc: 0.0,
        }),
    }
}

#[test]
fn inventory_gains_are_the_linearisation_of_its_parameters() {
    let inv = inventory();
    for e in &inv.entries {
        let g = InventoryEntry::gains_for(&e.params, e.mean_headway, e.leader_length);
        assert!((g.k1 - e.gains.k1).abs() < 1e-12, "{}", e.pair_id);
        assert_eq!((g.k2, g.k3), (e.gains.k2, e.gains.k3));
    }
    // recomputing at the mean headway reproduces the stored gains
    let a = humans_from_inventory(&inv, GainSource::Inventory).unwrap();
    for (h, e) in a.iter().zip(&inv.entries) {
        let b = humans_from_inventory(
            &inv,
            GainSource::Headway {
                headway: e.mean_headway,
            },
        )
        .unwrap();
        assert!((b[h.entry].gains.k1 - h.gains.k1).abs() < 1e-12);
    }
    // documented property of the file: every driver is string unstable
    // (with its delay) and locally stable
    for h in &a {
        assert!(w0_exact(h.gains, h.tau) > 0.0, "{}", h.pair_id);
        assert!(
            h.tau < 0.9 * cavsim::stability::delay_margin(h.gains),
            "{}",
            h.pair_id
        );
    }
}

#[test]
fn identical_humans_follow_the_closed_form() {
    // n identical humans: n_stable(w) = floor(-ln|T_A| / ln|T|) where |T| > 1
    let g = Gains {
        k1: 1.18,
        k2: 1.0,
        k3: 0.3,
    };
    let tau = 0.4;
    let h = human(g, tau);
    let humans: Vec<&Human> = (0..60).map(|_| &h).collect();
    let cav = CavGains::new(0.0, 1.5, 1.0, 0.0);
    let eta: f64 = 1.5;
    let w0 = w0_exact(g, tau);
    let mut min_s = usize::MAX;
    let mut min_e = usize::MAX;
    for i in 1..2000 {
        let w = w0 * i as f64 / 2000.0;
        let l = hdv_log_abs(g, tau, w);
        assert!(l > 0.0);
        let cs = ((-cav.log_abs(w) / l).floor() as usize).min(60);
        let ce = if cav.log_abs_one_minus(w) > eta.ln() {
            0
        } else {
            (((eta.ln() - cav.log_abs_one_minus(w)) / l).floor() as usize).min(60)
        };
        assert_eq!(
            counts_at(&humans, &cav, eta, w, &Hearing::Constant),
            (cs, ce),
            "w {w}"
        );
        min_s = min_s.min(cs);
        min_e = min_e.min(ce);
    }
    // the tabulated minimum over its own grid agrees with this dense scan
    let pool = vec![h.clone()];
    let grid = FreqGrid::new(w0, 800);
    let t = PlatoonTable::new(&PoolTable::new(&pool, grid), &[0; 60]);
    let m = t.measures(&cav, eta);
    assert_eq!((m.n_stable, m.n_se), (min_s, min_e));
    assert!(min_s < 60 && min_e < 60, "the case must not saturate");
}

#[test]
fn counting_stops_at_the_first_break() {
    // human A amplifies at w, human B damps: prefix products go above the
    // bound at A's position and come back under it after the Bs
    let a = Gains {
        k1: 1.69,
        k2: 1.2,
        k3: 0.1,
    };
    let b = Gains {
        k1: 0.3,
        k2: 1.5,
        k3: 0.5,
    };
    let (ha, hb) = (human(a, 0.4), human(b, 0.2));
    let w = 1.6;
    let (la, lb) = (hdv_log_abs(a, 0.4, w), hdv_log_abs(b, 0.2, w));
    assert!(la > 0.5 && lb < -0.1, "{la} {lb}");
    let cav = CavGains::new(0.0, 1.5, 1.0, 0.0);
    let c = -cav.log_abs(w);
    assert!(
        la < c && 2.0 * la > c,
        "one A passes, two do not: la {la} lb {lb} c {c}"
    );
    // A, A, B, B, B, B, ...: sums la, 2la (> c, break), then falling under c
    let mut seq: Vec<&Human> = vec![&ha, &ha];
    seq.extend(std::iter::repeat_n(&hb, 10));
    assert!(2.0 * la + 10.0 * lb < c);
    assert_eq!(counts_at(&seq, &cav, 10.0, w, &Hearing::Constant).0, 1);
    // the table agrees at this frequency
    let pool = vec![ha.clone(), hb.clone()];
    let grid = FreqGrid {
        top: w,
        points: vec![w],
    };
    let idx: Vec<usize> = std::iter::once(0)
        .chain(std::iter::once(0))
        .chain(std::iter::repeat_n(1, 10))
        .collect();
    let t = PlatoonTable::new(&PoolTable::new(&pool, grid), &idx);
    assert_eq!(t.measures(&cav, 10.0).n_stable, 1);
}

#[test]
fn fast_table_equals_the_direct_definition() {
    let pool = pool();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let top = FreqGrid::band_top(&pool, Band::Union);
    let grid = FreqGrid::new(top, 150);
    let pt = PoolTable::new(&pool, grid.clone());
    for trial in 0..40 {
        let seq = draw_many(&pool, 30, 1, trial).remove(0);
        let t = PlatoonTable::new(&pt, &seq);
        let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
        let cav = CavGains::new(
            rng.random_range(0.0..1.5),
            rng.random_range(0.0..3.0),
            rng.random_range(0.0..3.0),
            0.0,
        );
        let eta = rng.random_range(0.5..4.0);
        let m = t.measures(&cav, eta);
        let direct = grid
            .points
            .iter()
            .map(|&w| counts_at(&humans, &cav, eta, w, &Hearing::Constant))
            .fold((usize::MAX, usize::MAX), |a, b| {
                (a.0.min(b.0), a.1.min(b.1))
            });
        assert_eq!((m.n_stable, m.n_se), direct, "trial {trial}, {cav:?}");
        assert!(m.n_stable_frac >= m.n_stable as f64 - 1e-9 || m.n_stable == 0);
        assert!(m.n_stable_frac < m.n_stable as f64 + 1.0);
    }
}

#[test]
fn refining_the_frequency_grid_does_not_change_n_star() {
    let pool = pool();
    let seqs = draw_many(&pool, 100, 6, 3);
    let top = FreqGrid::band_top(&pool, Band::Union);
    let tables = |m: usize| {
        let pt = PoolTable::new(&pool, FreqGrid::new(top, m));
        seqs.iter()
            .map(|s| PlatoonTable::new(&pt, s))
            .collect::<Vec<_>>()
    };
    let (coarse, fine) = (tables(400), tables(6400));
    let mut checked = 0;
    for k1 in [0.0, 0.2, 0.5, 1.0] {
        for k2 in [0.5, 1.5, 3.0] {
            for k3 in [0.5, 1.5, 3.0] {
                let cav = CavGains::new(k1, k2, k3, 0.0);
                if cav.condition() < 0.0 {
                    continue;
                }
                for (a, b) in coarse.iter().zip(&fine) {
                    let (ma, mb) = (a.measures(&cav, 2.0), b.measures(&cav, 2.0));
                    assert_eq!((ma.n_stable, ma.n_se), (mb.n_stable, mb.n_se), "{cav:?}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 150);
}

#[test]
fn search_finds_the_grid_maximum_and_refinement_only_improves() {
    let pool = pool();
    let s = Settings {
        grid: 10,
        freqs: 200,
        humans: 40,
        draws: 3,
        percentile: 0.0,
        seed: 9,
        ..Settings::default()
    };
    let p = Problem::new(&pool, s);
    let (o, scores) = search(&p);
    let best_grid = scores
        .iter()
        .map(|s| s.score)
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(o.grid_score.score, best_grid);
    assert!(o.score.score >= o.grid_score.score);
    assert!(p.cav(o.best).condition() >= 0.0);
    // the robust objective at p0 is the worst draw, recomputed by hand
    let worst = p
        .measures(o.best)
        .iter()
        .map(|m| m.n_stable_frac.min(m.n_se_frac))
        .fold(f64::INFINITY, f64::min);
    assert!((o.score.score - worst).abs() < 1e-12);
    assert_eq!(percentile(vec![3.0, 1.0, 2.0], 50.0), 2.0);
    assert_eq!(percentile(vec![0.0, 10.0], 25.0), 2.5);
}

#[test]
fn infeasible_gains_are_never_chosen() {
    // k1 large with small damping violates Eq. 33 and would amplify most
    let pool = pool();
    let s = Settings {
        grid: 8,
        freqs: 100,
        humans: 20,
        ..Settings::default()
    };
    let p = Problem::new(&pool, s);
    let sc = p.score([2.0, 0.0, 0.0]);
    assert!(!sc.feasible && sc.score == f64::NEG_INFINITY);
    let (o, _) = search(&p);
    assert!(p.cav(o.best).condition() >= 0.0);
}

#[test]
fn resonance_peaks_are_found_and_put_on_the_grid() {
    use cavsim::stability::platoon::peak_frequency;
    let pool = pool();
    for h in &pool {
        let w = peak_frequency(h).expect("every test driver amplifies somewhere");
        // an independent dense scan finds no higher value
        let best = (1..200_000)
            .map(|i| i as f64 * 2e-5 * 4.0)
            .map(|x| hdv_log_abs(h.gains, h.tau, x))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            hdv_log_abs(h.gains, h.tau, w) >= best - 1e-9,
            "{}",
            h.pair_id
        );
    }
    // a string-stable driver has no peak above 1
    let stable = human(
        Gains {
            k1: 0.5,
            k2: 2.0,
            k3: 1.0,
        },
        0.0,
    );
    assert!(peak_frequency(&stable).is_none());
    let g = FreqGrid::for_pool(&pool, Band::Union, 50);
    for h in &pool {
        let w = peak_frequency(h).unwrap();
        assert!(g.points.contains(&w));
    }
    assert!(g.points.windows(2).all(|p| p[0] < p[1]));
}

#[test]
fn a_gap_free_cav_gets_no_free_pass_once_it_hears_its_leader() {
    // k1 = k3 = 0: with a constant v* nothing passes the CAV (T_A = 0) and
    // every drawn human counts; heard, it passes its leader through the
    // first-order lag k2 / (s + k2), and the count is what that lag allows
    let pool = pool();
    let seq = draw_many(&pool, 100, 1, 3).remove(0);
    let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
    let grid = FreqGrid::for_pool(&pool, Band::Union, 400);
    let table = PlatoonTable::new(&PoolTable::new(&pool, grid.clone()), &seq);
    let leader = Hearing::Leader {
        delay: 0.0,
        filter: 0.0,
    };
    for k2 in [0.2, 0.5, 1.0] {
        let cav = CavGains::new(0.0, k2, 0.0, 0.0);
        let paper = table.measures(&cav, 2.0);
        assert_eq!(paper.n_stable, 100);
        let heard = table.measures_heard(&cav, 2.0, &leader);
        // independently: the first human whose running sum of ln|T_i|
        // exceeds -ln|T_A| = ln(sqrt(w^2 + k2^2) / k2), at each frequency
        let direct = grid
            .points
            .iter()
            .map(|&w| {
                let mut s = -0.5 * ((w * w + k2 * k2) / (k2 * k2)).ln();
                humans
                    .iter()
                    .position(|h| {
                        s += hdv_log_abs(h.gains, h.tau, w);
                        s > 0.0
                    })
                    .unwrap_or(100)
            })
            .min()
            .unwrap();
        eprintln!(
            "k2 {k2}: n*_stable heard {} (direct {direct}), constant v* {}",
            heard.n_stable, paper.n_stable
        );
        assert_eq!(heard.n_stable, direct);
        assert!(heard.n_stable < 100, "k2 {k2}: still saturated");
    }
}

#[test]
fn a_design_over_speeds_scores_each_triple_at_its_worst_speed() {
    let inv = inventory();
    let at = |v: f64| humans_from_inventory(&inv, GainSource::Speed { speed: v }).unwrap();
    let s = Settings {
        grid: 6,
        freqs: 100,
        humans: 20,
        draws: 3,
        refine: false,
        ..Settings::default()
    };
    let (a, b) = (at(6.0), at(10.0));
    let mut both = Problem::new(&a, s.clone());
    both.others = vec![Problem::new(&b, s.clone())];
    let (alone_a, alone_b) = (Problem::new(&a, s.clone()), Problem::new(&b, s));
    let mut differ = 0;
    for k in [
        [0.0, 0.5, 0.2],
        [0.0, 2.0, 1.0],
        [0.3, 1.0, 0.8],
        [0.1, 3.0, 3.0],
    ] {
        let (sa, sb) = (alone_a.score(k).score, alone_b.score(k).score);
        assert_eq!(both.score(k).score, sa.min(sb), "{k:?}");
        differ += (sa != sb) as usize;
    }
    // the two speeds are different operating points for these drivers
    assert!(differ > 0);
}

#[test]
fn the_paper_objective_still_gives_k1_zero_and_k2_near_eta_k3() {
    // the paper's optimum on the string-unstable test inventory (results/design.md)
    let pool = pool();
    for eta in [1.0, 2.0] {
        let s = Settings {
            grid: 25,
            eta,
            ..Settings::default()
        };
        assert_eq!(s.hearing, Hearing::Constant);
        let (o, _) = search(&Problem::new(&pool, s));
        let ratio = o.best[1] / o.best[2];
        eprintln!("eta {eta}: best {:?}, k2/k3 {ratio:.3}", o.best);
        assert_eq!(o.best[0], 0.0);
        assert!(
            (ratio / eta - 1.0).abs() < 0.25,
            "eta {eta}: k2/k3 = {ratio}"
        );
    }
}

#[test]
fn a_gain_box_with_a_lower_end_and_the_constant_spacing_limit() {
    // v* heard from the leader at once (F = 1): T_A = (k1 + (k2 + k3) s) /
    // (s^2 + K s + k1), K = k2 + k3 + k1 lambda2, so |T_A(jw)| <= 1 at
    // every w iff (k2 + k3 + k1 lambda2)^2 - (k2 + k3)^2 >= 2 k1: with
    // lambda2 = 0 no k1 > 0 passes (constant spacing is never string
    // stable), with a time headway it depends on the gains
    let pool = pool();
    let leader = Hearing::Leader {
        delay: 0.0,
        filter: 0.0,
    };
    let closed_form = |k: [f64; 3], l2: f64| {
        let c = k[1] + k[2];
        (c + k[0] * l2).powi(2) - c * c >= 2.0 * k[0]
    };
    let settings = |l2: f64| Settings {
        grid: 6,
        freqs: 100,
        humans: 20,
        k_min: [0.05, 0.0, 0.0],
        lambda2: l2,
        hearing: leader,
        ..Settings::default()
    };
    let p0 = Problem::new(&pool, settings(0.0));
    assert!(p0.grid_scores().iter().all(|s| !s.feasible));
    let p1 = Problem::new(&pool, settings(1.0));
    for k in [
        [0.5, 1.0, 1.0],
        [0.5, 0.1, 0.1],
        [1.0, 0.2, 0.2],
        [2.0, 4.0, 4.0],
        [0.05, 0.0, 0.5],
        [0.05, 0.01, 0.01],
    ] {
        assert_eq!(p1.cav_stable(k), closed_form(k, 1.0), "{k:?}");
        assert!(!p0.cav_stable(k), "{k:?}");
    }
    // the axes start at k_min, and the search and its refinement stay in the box
    assert_eq!(p1.axis(0)[0], 0.05);
    let (o, _) = search(&p1);
    for (d, lo) in [0.05, 0.0, 0.0].iter().enumerate() {
        assert!(o.best[d] >= *lo && o.best_k1_zero[d] >= *lo, "{:?}", o.best);
    }
    assert_eq!(o.best_k1_zero[0], 0.05);
}
