//! `cavsim bench`: vehicle-steps per second of the stepping loop, on one
//! core or split over threads.

use super::baseline::Naive;
use crate::model::{Model, SafeSpeed, VStarSource};
use crate::sim::{Kind, Noise, Sim, Topology, UpdateRule, VehicleSpec};
use std::time::Instant;

#[derive(clap::Args, Debug)]
#[command(group = clap::ArgGroup::new("extras").args(["safety", "noise"]).multiple(true))]
pub struct BenchArgs {
    /// Ring sizes to measure.
    #[arg(long, value_delimiter = ',', default_values_t = vec![22usize, 1_000, 100_000])]
    pub sizes: Vec<usize>,
    /// Reaction delay of every human (s); 0.25 is not a multiple of dt, so
    /// the interpolating delay line is exercised.
    #[arg(long, default_value_t = 0.25)]
    pub tau: f64,
    /// Approximate seconds of stepping per repetition.
    #[arg(long, default_value_t = 0.5)]
    pub seconds: f64,
    /// Fixed number of steps per repetition instead of a time budget (for
    /// instruction counting under callgrind).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Cap every human by the shipped scenarios' safety rule (decel and
    /// leader_decel 6 m/s^2, min_gap 1 m; docs/safety.md), to measure its
    /// cost in the loop.
    #[arg(long)]
    pub safety: bool,
    /// Add every human an Ornstein-Uhlenbeck acceleration noise (sigma
    /// 0.2 m/s^2, correlation time 2 s; docs/safety.md), to measure its cost.
    #[arg(long)]
    pub noise: bool,
    /// Step each ring in this many chunks on as many threads (rings of at
    /// least 20,000 vehicles; the run is the same whatever the count).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Also time the naive loop of the same ring (cli/baseline.rs) and
    /// give the engine's speed-up over it.
    #[arg(long)]
    pub baseline: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Measure what `--safety` and `--noise` cost: the ring with them
    /// against the same ring without, in interleaved pairs of repetitions
    /// (cli/bench_cost.rs).
    #[arg(long, requires = "extras", conflicts_with = "baseline")]
    pub cost: bool,
    /// With `--cost`, the pairs of repetitions per size.
    #[arg(long, default_value_t = 12, requires = "cost", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub pairs: u32,
}

/// The bench ring's law.
pub use crate::model::BENCH_LAW;

/// The Sugiyama-ring humans (scenarios/sugiyama_ring.toml) at the same
/// density on a ring of `n` vehicles, with a small perturbation.
pub fn bench_ring(n: usize, tau: f64) -> Sim {
    let law = BENCH_LAW;
    let h = 230.0 / 22.0;
    let specs = (0..n)
        .map(|i| VehicleSpec {
            kind: Kind::Hdv,
            model: Model::Fvdm(law),
            tau,
            length: 4.5,
            accel_min: f64::NEG_INFINITY,
            accel_max: f64::INFINITY,
            x0: -(i as f64) * h + if i == 0 { 0.5 } else { 0.0 },
            v0: law.ov(h),
        })
        .collect();
    Sim::new(
        Topology::Ring {
            length: h * n as f64,
        },
        specs,
        0.1,
        UpdateRule::Ballistic,
        VStarSource::MeanSpeed,
    )
}

#[derive(serde::Serialize)]
pub struct BenchRow {
    pub vehicles: usize,
    pub steps: u64,
    pub repetitions: usize,
    /// Median over repetitions (vehicle-steps per second).
    pub vehicle_steps_per_s: f64,
    pub best_vehicle_steps_per_s: f64,
    /// With `--baseline`: the naive loop's median and the engine's
    /// speed-up over it (ratio of medians).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub naive_vehicle_steps_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speedup: Option<f64>,
}

/// Median and best vehicle-steps per second of `step` over `n` vehicles:
/// `fixed` steps once, or five repetitions of about `seconds` each.
fn rate(
    n: usize,
    (fixed, seconds): (Option<u64>, f64),
    mut step: impl FnMut(),
) -> (u64, usize, f64, f64) {
    let (steps, reps) = match fixed {
        Some(s) => (s, 1),
        None => (steps_for(seconds, &mut step), 5),
    };
    let mut rates: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..steps {
                step();
            }
            (n as u64 * steps) as f64 / t.elapsed().as_secs_f64()
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    (steps, reps, rates[reps / 2], rates[reps - 1])
}

/// The bench ring of `n` on `args.threads` threads, with the safety rule
/// and noise if `(safety, noise)` say so.
pub fn configured_ring(args: &BenchArgs, n: usize, (safety, noise): (bool, bool)) -> Sim {
    let mut sim = bench_ring(n, args.tau);
    sim.set_threads(args.threads);
    if safety {
        sim.set_safety(vec![SafeSpeed::new(6.0, 6.0, 1.0, args.tau, sim.dt); n]);
    }
    if noise {
        let noise = Noise {
            sigma: 0.2,
            tau: 2.0,
        };
        sim.set_noise(&vec![noise; n], 1);
    }
    sim
}

pub fn measure(args: &BenchArgs, n: usize) -> BenchRow {
    let (tau, seconds, fixed_steps) = (args.tau, args.seconds, args.steps);
    let mut sim = configured_ring(args, n, (args.safety, args.noise));
    let (steps, reps, median, best) = rate(n, (fixed_steps, seconds), || sim.step());
    assert!(sim.x.iter().all(|x| x.is_finite()));
    let naive = args.baseline.then(|| {
        let fresh = bench_ring(n, tau);
        let Topology::Ring { length: ring } = fresh.topology else {
            unreachable!("the bench road is a ring")
        };
        let mut naive = Naive::new(&fresh.x, &fresh.v, (BENCH_LAW, tau), ring, fresh.dt);
        drop(fresh);
        let (.., m, _) = rate(n, (fixed_steps, seconds), || naive.step());
        assert!(naive.x.iter().all(|x| x.is_finite()));
        m
    });
    BenchRow {
        vehicles: n,
        steps,
        repetitions: reps,
        vehicle_steps_per_s: median,
        best_vehicle_steps_per_s: best,
        naive_vehicle_steps_per_s: naive,
        speedup: naive.map(|m| median / m),
    }
}

/// How many steps of `step` take about `seconds` (at least 10), from
/// 0.05 s of them.
pub fn steps_for(seconds: f64, mut step: impl FnMut()) -> u64 {
    let t0 = Instant::now();
    let mut probe = 0u64;
    while t0.elapsed().as_secs_f64() < 0.05 {
        step();
        probe += 1;
    }
    let per_step = t0.elapsed().as_secs_f64() / probe as f64;
    ((seconds / per_step) as u64).max(10)
}

/// The JSON document of a bench: what was measured (`benchmark`), the
/// ring's settings from `args`, `rows` and the provenance.
pub fn print_json(
    args: &BenchArgs,
    benchmark: &str,
    rows: &impl serde::Serialize,
) -> anyhow::Result<()> {
    let json = serde_json::json!({
        "benchmark": benchmark,
        "tau": args.tau,
        "dt": 0.1,
        "safety": args.safety,
        "noise": args.noise,
        "noise_seed": args.noise.then_some(1),
        "threads": args.threads,
        "rows": rows,
    });
    let json = crate::report::with_provenance(&json)?;
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}

pub fn execute(args: &BenchArgs) -> anyhow::Result<()> {
    let pool = (args.threads > 1).then_some(args.threads);
    let rows: Vec<BenchRow> = super::on_threads(pool, || {
        args.sizes.iter().map(|&n| measure(args, n)).collect()
    })?;
    if args.json {
        print_json(args, "ring of FVDM humans with reaction delay", &rows)?;
    } else {
        println!(
            "ring of FVDM humans, tau = {} s, dt = 0.1 s, safety rule {}, noise {}, {}",
            args.tau,
            if args.safety { "on" } else { "off" },
            if args.noise { "on" } else { "off" },
            match args.threads {
                1 => "one thread".to_string(),
                k => format!("{k} threads"),
            }
        );
        println!(
            "{:>10} {:>12} {:>22} {:>22}{}",
            "vehicles",
            "steps",
            "veh-steps/s (median)",
            "veh-steps/s (best)",
            if args.baseline {
                "     naive (median)  speed-up"
            } else {
                ""
            }
        );
        for r in &rows {
            let naive = match (r.naive_vehicle_steps_per_s, r.speedup) {
                (Some(m), Some(x)) => format!(" {:>16.1} M {:>8.2}x", m / 1e6, x),
                _ => String::new(),
            };
            println!(
                "{:>10} {:>12} {:>19.1} M {:>19.1} M{naive}",
                r.vehicles,
                r.steps,
                r.vehicle_steps_per_s / 1e6,
                r.best_vehicle_steps_per_s / 1e6
            );
        }
    }
    Ok(())
}
