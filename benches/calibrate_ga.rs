//! One 600-frame I-80 pair through a full GA run (1,000 generations of 50,
//! the stall rule switched off: 48,050 evaluations), and a single objective
//! evaluation. `cargo bench --bench calibrate_ga`.
//!
//! The machine is shared, so wall-clock times include waiting for a core;
//! before the criterion runs, the on-CPU time of the calibrating thread
//! (Linux `/proc/thread-self/schedstat`) is printed as well.

#[path = "../tests/common/mod.rs"]
mod common;

use cavsim::calibrate::objective::{Objective, Workspace};
use cavsim::calibrate::space::{ModelKind, ParamSpace};
use cavsim::calibrate::{optimise, pair_rng, Settings};
use cavsim::sim::UpdateRule;
use criterion::{criterion_group, Criterion};

fn pair600() -> cavsim::data::PairTrace {
    let mut p = common::read_pairs("i80_pairs_extract.csv").swap_remove(0);
    for v in [
        &mut p.t,
        &mut p.x_follower,
        &mut p.v_follower,
        &mut p.a_follower,
        &mut p.x_leader,
        &mut p.v_leader,
        &mut p.a_leader,
    ] {
        v.truncate(600);
    }
    p
}

fn bench(c: &mut Criterion) {
    let pair = pair600();
    let obj = Objective::new(&pair, 0, pair.len(), UpdateRule::Ballistic);
    let mut g = c.benchmark_group("calibrate");
    g.sample_size(10);
    for (name, tau) in [("fvdm_tau_free", None), ("fvdm_tau_0", Some(0.0))] {
        let mut s = Settings::new(ParamSpace::new(ModelKind::Fvdm, tau), 1);
        s.ga.stall_generations = usize::MAX;
        g.bench_function(format!("ga_full_1000_generations_600_frames/{name}"), |b| {
            b.iter(|| optimise(&obj, &s, &mut pair_rng(1, 0)).best_f)
        });
    }
    let sp = ParamSpace::new(ModelKind::Fvdm, None);
    let (law, _) = sp.decode(&[0.2, 0.1, 0.6, 0.2, 0.1, 0.7, 0.25]);
    let mut ws = Workspace::new(2.0, pair.dt);
    for tau in [0.0, 0.5, 0.45] {
        g.bench_function(format!("one_evaluation_600_frames/tau_{tau}"), |b| {
            b.iter(|| obj.f_mix(&law, tau, &mut ws))
        });
    }
    g.finish();
}

/// Nanoseconds this thread has spent on a CPU, if the kernel says.
fn on_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn cpu_report() {
    let pair = pair600();
    let obj = Objective::new(&pair, 0, pair.len(), UpdateRule::Ballistic);
    for (name, tau) in [("tau free", None), ("tau = 0", Some(0.0))] {
        let mut s = Settings::new(ParamSpace::new(ModelKind::Fvdm, tau), 1);
        s.ga.stall_generations = usize::MAX;
        let mut cpu = Vec::new();
        let mut wall = Vec::new();
        let mut evals = 0;
        for _ in 0..3 {
            let (c0, t0) = (on_cpu_ns(), std::time::Instant::now());
            let r = optimise(&obj, &s, &mut pair_rng(1, 0));
            wall.push(t0.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (c0, on_cpu_ns()) {
                cpu.push((b - a) as f64 * 1e-9);
            }
            evals = r.evaluations;
        }
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "full GA, 600 frames, FVDM {name}: {evals} evaluations, best of 3: {:.3} s on CPU, {:.3} s wall",
            min(&cpu),
            min(&wall)
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    cpu_report();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
