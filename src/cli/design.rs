//! `cavsim design`: search the CAV gains that maximise `n*_stable` and
//! `n*_s/e`, write `design.json` and the plots.

use super::stability::{check_eta, GainArgs};
use super::{hearing, Objective};
use crate::report::plot::{heatmap, lines, lines_scaled, Series};
use crate::report::write_json;
use crate::stability::design::{self, Problem, Settings};
use crate::stability::platoon::{counts_at, Band};
use crate::stability::tf::hdv_t;
use crate::stability::variance::VarianceSettings;
use crate::stability::{CavGains, Hearing, Human};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct DesignArgs {
    #[command(flatten)]
    pub humans_from: GainArgs,
    /// `eta = Delta / beta_d`: headway margin over the head's disturbance
    /// amplitude (position, m / m).
    #[arg(long, default_value_t = 2.0)]
    pub eta: f64,
    /// Output file (read by a scenario's `[cav] design = "..."`).
    #[arg(long, default_value = "out/design.json")]
    pub out: PathBuf,
    /// Folder for the heatmaps and |T(jw)| curves.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Upper ends of the k1, k2, k3 axes, comma-separated (k1 in 1/s^2, k2 and
    /// k3 in 1/s; the CAV law of docs/model.md).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "K1,K2,K3",
        default_value = "2,4,4"
    )]
    pub k_max: Vec<f64>,
    /// Lower ends of the k1, k2, k3 axes, e.g. `0.05,0,0` to keep a gap term
    /// (a ring needs one to keep its flow; results/design.md).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "K1,K2,K3",
        default_value = "0,0,0"
    )]
    pub k_min: Vec<f64>,
    /// Grid points per gain axis.
    #[arg(long, default_value_t = 50)]
    pub grid: usize,
    /// Frequencies in the band.
    #[arg(long, default_value_t = 400)]
    pub freqs: usize,
    /// Frequency band of the counts: union = (0, max_i w0_i], every frequency at
    /// which some human amplifies; eq30 = (0, min_i w0_i], only where all do (Eq. 30).
    #[arg(long, value_enum, default_value_t = Band::Union)]
    pub band: Band,
    /// Humans behind the CAV per drawn sequence.
    #[arg(long, default_value_t = 100)]
    pub humans: usize,
    /// Sequences the objective is evaluated on (robust objective when > 1).
    #[arg(long, default_value_t = 1)]
    pub draws: usize,
    /// Percentile of the per-draw scores that is maximised.
    #[arg(long, default_value_t = 10.0)]
    pub percentile: f64,
    /// Fresh sequences for the reported distribution of n* at the optimum.
    #[arg(long, default_value_t = 200)]
    pub report_draws: usize,
    /// Seed of the drawn human sequences (recorded in design.json).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// CAV time headway lambda2 (s).
    #[arg(long, default_value_t = 0.0)]
    pub lambda2: f64,
    /// Skip the local refinement after the grid.
    #[arg(long)]
    pub no_refine: bool,
    /// `paper`: the CAV's v* a given constant (Eq. 26); `heard`: v* heard
    /// from the vehicles ahead as --v-star says (docs/stability.md, "v*
    /// heard from ahead"), so the head's disturbance reaches it through v*.
    #[arg(long, value_enum, default_value_t = Objective::Paper)]
    pub objective: Objective,
    /// For `--objective heard`: the keys of a scenario's cav.v_star, e.g.
    /// 'source = "ahead", count = 10, range = 200, delay = 0.5, filter = 2';
    /// default: the leader's speed, without delay or filter.
    #[arg(long, value_name = "KEYS")]
    pub v_star: Option<String>,
    /// Variance objective: the head's speed std in the band (m/s; default
    /// the median I-80 leader's over 0.05-1 rad/s, results/dynamics).
    #[arg(long, default_value_t = 1.7)]
    pub head_std: f64,
    /// Variance objective: each human's acceleration noise, std (m/s^2) and
    /// correlation time (s), as a scenario's humans.noise.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.2, 2.0])]
    pub noise: Vec<f64>,
    /// Variance objective: the band (rad/s) whose variance is counted.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.05, 1.0])]
    pub variance_band: Vec<f64>,
    /// Variance objective: a human is counted while its band variance is at
    /// most this multiple of the head's.
    #[arg(long, default_value_t = 1.0)]
    pub variance_ratio: f64,
    /// Design for the worst of these common speeds (m/s): every human's
    /// gains recomputed at its equilibrium for each (as --speed does).
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["speed", "headway"])]
    pub speeds: Vec<f64>,
    /// Print design.json on stdout (the report goes to stderr).
    #[arg(long)]
    pub json: bool,
}

impl DesignArgs {
    fn settings(&self) -> anyhow::Result<Settings> {
        check_eta(self.eta)?;
        for (name, n) in [
            ("--grid", self.grid),
            ("--freqs", self.freqs),
            ("--humans", self.humans),
            ("--draws", self.draws),
            ("--report-draws", self.report_draws),
        ] {
            let min = if name == "--grid" { 2 } else { 1 };
            // the search evaluates grid^3 gains over freqs and humans
            let max = if name == "--grid" { 200 } else { 100_000 };
            if n < min || n > max {
                anyhow::bail!("{name}: must be in [{min}, {max}], found {n}");
            }
        }
        if self.k_max.len() != 3 {
            anyhow::bail!("--k-max: expected three values, found {}", self.k_max.len());
        }
        if self.k_max.iter().any(|k| !(*k > 0.0 && k.is_finite())) {
            anyhow::bail!(
                "--k-max: every upper end must be positive, found {:?}",
                self.k_max
            );
        }
        if self.k_min.len() != 3 {
            anyhow::bail!("--k-min: expected three values, found {}", self.k_min.len());
        }
        if let Some(d) = (0..3).find(|&d| !(self.k_min[d] >= 0.0 && self.k_min[d] < self.k_max[d]))
        {
            anyhow::bail!(
                "--k-min: every lower end must be >= 0 and below its --k-max, found {} against {} for k{}",
                self.k_min[d],
                self.k_max[d],
                d + 1
            );
        }
        if !(0.0..=100.0).contains(&self.percentile) {
            anyhow::bail!(
                "--percentile: must be in [0, 100], found {}",
                self.percentile
            );
        }
        if !(self.lambda2 >= 0.0 && self.lambda2.is_finite()) {
            anyhow::bail!("--lambda2: must be >= 0, found {}", self.lambda2);
        }
        Ok(Settings {
            k_max: [self.k_max[0], self.k_max[1], self.k_max[2]],
            k_min: [self.k_min[0], self.k_min[1], self.k_min[2]],
            grid: self.grid,
            freqs: self.freqs,
            band: self.band,
            humans: self.humans,
            draws: self.draws,
            percentile: self.percentile,
            seed: self.seed,
            eta: self.eta,
            lambda2: self.lambda2,
            refine: !self.no_refine,
            hearing: hearing(self.objective, self.v_star.as_deref())?,
            variance: self.variance()?,
        })
    }

    fn variance(&self) -> anyhow::Result<Option<VarianceSettings>> {
        if self.objective != Objective::Variance {
            return Ok(None);
        }
        let (n, b) = (&self.noise, &self.variance_band);
        if n.len() != 2 || !(n[0] >= 0.0 && n[1] > 0.0 && n[0].is_finite() && n[1].is_finite()) {
            anyhow::bail!("--noise: expected sigma >= 0 and tau > 0 (two numbers), found {n:?}");
        }
        if b.len() != 2 || !(b[0] > 0.0 && b[1] > b[0] && b[1].is_finite()) {
            anyhow::bail!("--variance-band: expected 0 < lo < hi (rad/s), found {b:?}");
        }
        if !(self.head_std > 0.0 && self.head_std.is_finite()) {
            anyhow::bail!("--head-std: must be > 0 m/s, found {}", self.head_std);
        }
        if !(self.variance_ratio > 0.0 && self.variance_ratio.is_finite()) {
            anyhow::bail!(
                "--variance-ratio: must be > 0, found {}",
                self.variance_ratio
            );
        }
        Ok(Some(VarianceSettings {
            band: [b[0], b[1]],
            head_std: self.head_std,
            sigma: n[0],
            tau_n: n[1],
            ratio: self.variance_ratio,
            ..VarianceSettings::default()
        }))
    }
}

pub fn execute(args: &DesignArgs) -> anyhow::Result<()> {
    let json = super::json::JsonOut::start(args.json)?;
    let settings = args.settings()?;
    if let Some(v) = args.speeds.iter().find(|v| !(**v >= 0.0 && v.is_finite())) {
        anyhow::bail!("--speeds: every speed must be >= 0 m/s, found {v}");
    }
    let at = |speed: Option<f64>| {
        let mut g = args.humans_from.clone();
        if speed.is_some() {
            g.speed = speed;
        }
        g
    };
    let from = at(args.speeds.first().copied());
    let (pool, excluded) = from.pool()?;
    let others = args
        .speeds
        .iter()
        .skip(1)
        .map(|&v| Ok(at(Some(v)).pool()?.0));
    let others: Vec<Vec<Human>> = others.collect::<anyhow::Result<_>>()?;
    let (mut rep, problem, _) = crate::stability::design_report::run(
        &pool,
        settings,
        args.report_draws,
        &args.humans_from.inventory.display().to_string(),
        from.source()?,
        &others,
    );
    if rep.on_box_edge.iter().any(|&e| e) {
        println!(
            "warning: the optimum sits on the upper end of the gain box ({:?} of k1, k2, k3 at --k-max {:?}): the box, not the objective, set it; extend --k-max or state the actuator limit that bounds it",
            rep.on_box_edge, rep.settings.k_max
        );
    }
    if !args.speeds.is_empty() {
        for (v, s) in args.speeds.iter().zip(&rep.operating_points) {
            println!(
                "  at {v} m/s: score {:.2}, n*_stable {}, n*_s/e {}",
                s.score, s.n_stable, s.n_se
            );
        }
    }
    if let Some(dir) = &args.plots {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("{}: cannot create plot folder: {e}", dir.display()))?;
        plots(
            dir,
            &pool,
            &problem,
            [rep.gains.k1, rep.gains.k2, rep.gains.k3],
        )?;
    }
    rep.excluded_locally_unstable = excluded;
    let constant = rep.settings.hearing == Hearing::Constant;
    if constant && rep.gains.k1 == 0.0 && rep.gains.k3 == 0.0 {
        println!("warning: with k1 = k3 = 0 the CAV ignores its leader (T_A = 0): the objective is saturated on the design draws and the smallest gains won the tie; use more --draws or a lower --percentile");
    }
    let all = rep.settings.humans as f64;
    let saturated = match rep.settings.variance {
        Some(_) => rep.score >= all,
        None => rep.n_stable >= all && rep.n_se >= all,
    };
    if !constant && saturated {
        println!("warning: the optimum keeps every drawn human: the objective is saturated (these drivers barely amplify), and the smallest gains won the tie");
    }
    if rep.band.w0_union == 0.0 {
        println!("no human of the inventory amplifies at any frequency: every gain triple keeps all of them (the search has nothing to optimise)");
    }
    write_json(&args.out, &rep)?;
    let g = &rep.gains;
    println!(
        "best gains k1 {:.4}, k2 {:.4}, k3 {:.4} (Eq. 33 = {:.4}): n*_stable {}, n*_s/e {} of {} humans (eta {}, {} draw(s), p{})",
        g.k1, g.k2, g.k3, rep.eq33, rep.n_stable, rep.n_se, rep.settings.humans, rep.eta, rep.settings.draws, rep.settings.percentile
    );
    if let Some(v) = &rep.settings.variance {
        println!(
            "variance objective: score {:.2} = p{} over the draws of min(humans whose band variance stays at most {} times the head's, n*_s/e) (head {:.2} m/s std in {}-{} rad/s, noise sigma {} m/s^2, {} s)",
            rep.score, rep.settings.percentile, v.ratio, v.head_std, v.band[0], v.band[1], v.sigma, v.tau_n
        );
    }
    let z = &rep.k1_zero;
    println!(
        "best with k1 = {}: k2 {:.4}, k3 {:.4}, k2/k3 = {:.3} (eta {}), n*_stable {}, n*_s/e {}",
        rep.settings.k_min[0],
        z.gains.k2,
        z.gains.k3,
        z.k2_over_k3,
        rep.eta,
        z.score.n_stable,
        z.score.n_se
    );
    let d = &rep.distribution;
    println!(
        "over {} fresh draws: n*_stable min {} p10 {} median {} max {}; n*_s/e min {} p10 {} median {} max {}",
        d.draws, d.n_stable.min, d.n_stable.p10, d.n_stable.median, d.n_stable.max, d.n_se.min, d.n_se.p10, d.n_se.median, d.n_se.max
    );
    println!("search {:.2} s; wrote {}", rep.seconds, args.out.display());
    json.print(&rep)
}

/// Figure 8 (heatmaps over each pair of gains, the third at its optimum)
/// and the |T(jw)| curves.
fn plots(dir: &Path, pool: &[Human], p: &Problem, best: [f64; 3]) -> anyhow::Result<()> {
    heatmaps(dir, p, best)?;
    let cav = p.cav(best);
    transfer_plot(dir, pool, p, &cav)?;
    counts_plot(dir, pool, p, &cav)
}

/// For each pair of gains, the third at its optimum: heatmaps of the
/// counts and of the search's score over the pair's grid.
fn heatmaps(dir: &Path, p: &Problem, best: [f64; 3]) -> anyhow::Result<()> {
    let names = ["k1", "k2", "k3"];
    let labels = [
        "gap gain k1 (1/s^2)",
        "speed gain k2 (1/s)",
        "relative-speed gain k3 (1/s)",
    ];
    for (a, b) in [(0usize, 1usize), (0, 2), (1, 2)] {
        let (xs, ys) = (p.axis(a), p.axis(b));
        let cells: Vec<Vec<design::Score>> = ys
            .iter()
            .map(|&y| {
                xs.iter()
                    .map(|&x| {
                        let mut k = best;
                        k[a] = x;
                        k[b] = y;
                        p.score(k)
                    })
                    .collect()
            })
            .collect();
        let third = 3 - a - b;
        for (what, f) in [
            (
                "n_stable",
                (|s: &design::Score| s.n_stable) as fn(&design::Score) -> f64,
            ),
            ("n_se", |s: &design::Score| s.n_se),
            // the maximised combination: both stabilised and within bounds
            ("n_min", |s: &design::Score| s.n_stable.min(s.n_se)),
            // what the search maximises (the variance objective's count, or
            // n_min with its fractional tie-break)
            ("score", |s: &design::Score| s.score),
        ] {
            let z: Vec<Vec<f64>> = cells
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|s| if s.feasible { f(s) } else { f64::NAN })
                        .collect()
                })
                .collect();
            heatmap(
                &dir.join(format!("heatmap_{what}_{}_{}.svg", names[a], names[b])),
                &format!(
                    "{what} at {} = {:.2} (grey: Eq. 33 violated)",
                    names[third], best[third]
                ),
                labels[a],
                labels[b],
                &if what == "score" {
                    "score".to_string()
                } else {
                    format!("{what} (humans)")
                },
                &xs,
                &ys,
                &z,
            )?;
        }
    }
    Ok(())
}

/// |T(jw)| of the CAV, the first few distinct humans of the first draw
/// and the platoon product up to n*_stable and one more.
fn transfer_plot(dir: &Path, pool: &[Human], p: &Problem, cav: &CavGains) -> anyhow::Result<()> {
    let hear = &p.settings.hearing;
    let top = p.grid.top.max(0.1);
    let ws: Vec<f64> = (1..=600).map(|i| 1.5 * top * i as f64 / 600.0).collect();
    // a log axis drops zeros: a CAV that passes nothing on says so
    let zero = ws.iter().all(|&w| cav.t_with(w, hear).norm() == 0.0);
    let mut series = vec![
        Series::new(
            if zero {
                "|T_A| = 0 at every w (not drawn)"
            } else {
                "|T_A|"
            },
            ws.iter()
                .map(|&w| (w, cav.t_with(w, hear).norm()))
                .collect(),
        ),
        Series::new(
            "|1 - T_A|",
            ws.iter()
                .map(|&w| (w, (1.0 - cav.t_with(w, hear)).norm()))
                .collect(),
        ),
    ];
    let seq = &p.sequences[0];
    let mut shown: Vec<usize> = Vec::new();
    for &e in seq {
        if !shown.contains(&e) && shown.len() < 4 {
            shown.push(e);
            let h = &pool[e];
            series.push(Series::new(
                format!("|T| {} (tau {:.2} s)", h.pair_id, h.tau),
                ws.iter()
                    .map(|&w| (w, hdv_t(h.gains, h.tau, w).norm()))
                    .collect(),
            ));
        }
    }
    let m = p.tables[0].measures_heard(cav, p.settings.eta, hear);
    let mut counts = vec![m.n_stable, (m.n_stable + 1).min(seq.len())];
    counts.dedup();
    for n in counts {
        series.push(Series::new(
            if zero {
                format!("|T_A prod T_i|, {n} humans: 0 with T_A (not drawn)")
            } else {
                format!("|T_A prod T_i|, {n} humans")
            },
            ws.iter()
                .map(|&w| {
                    let prod = seq[..n].iter().fold(cav.t_with(w, hear), |acc, &e| {
                        acc * hdv_t(pool[e].gains, pool[e].tau, w)
                    });
                    (w, prod.norm())
                })
                .collect(),
        ));
    }
    lines_scaled(
        &dir.join("transfer.svg"),
        "Frequency responses at the designed gains",
        "angular frequency w (rad/s)",
        "gain |T(jw)|",
        &series,
        true,
    )
}

/// n_stable(w) and n_s/e(w) of the first draw behind the CAV.
fn counts_plot(dir: &Path, pool: &[Human], p: &Problem, cav: &CavGains) -> anyhow::Result<()> {
    let hear = &p.settings.hearing;
    let seq = &p.sequences[0];
    let humans: Vec<&Human> = seq.iter().map(|&e| &pool[e]).collect();
    let pts: Vec<(f64, (usize, usize))> = p
        .grid
        .points
        .iter()
        .map(|&w| (w, counts_at(&humans, cav, p.settings.eta, w, hear)))
        .collect();
    lines(
        &dir.join("counts.svg"),
        "Counts per frequency at the designed gains (first draw)",
        "angular frequency w (rad/s)",
        "humans counted (n)",
        &[
            Series::new(
                "n_stable(w)",
                pts.iter().map(|(w, c)| (*w, c.0 as f64)).collect(),
            ),
            Series::new(
                "n_s/e(w)",
                pts.iter().map(|(w, c)| (*w, c.1 as f64)).collect(),
            ),
        ],
    )
}
