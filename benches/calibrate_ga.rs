//! One 600-frame I-80 pair through a full GA run (1,000 generations of 50,
//! the stall rule switched off: 48,050 evaluations), and a single objective
//! evaluation. `cargo bench --bench calibrate_ga`.

#[path = "../tests/common/mod.rs"]
mod common;

use cavsim::calibrate::objective::{Objective, Workspace};
use cavsim::calibrate::space::{ModelKind, ParamSpace};
use cavsim::calibrate::{optimise, pair_rng, Settings};
use cavsim::sim::UpdateRule;
use criterion::{criterion_group, criterion_main, Criterion};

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

criterion_group!(benches, bench);
criterion_main!(benches);
