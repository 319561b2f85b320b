//! The naive loop `cavsim bench --baseline` times (src/cli/baseline.rs) is
//! a second implementation of the bench ring: it must drive the same
//! trajectories as the engine, or the speed-up it reports compares
//! different work.

use cavsim::cli::baseline::Naive;
use cavsim::cli::bench::{bench_ring, BENCH_LAW};
use cavsim::sim::Topology;

#[test]
fn the_naive_loop_drives_the_engines_trajectories() {
    // 0.25 s interpolates between stored steps, 0.3 s reads one exactly
    for tau in [0.25, 0.3] {
        let mut sim = bench_ring(40, tau);
        let Topology::Ring { length } = sim.topology else {
            unreachable!()
        };
        let mut naive = Naive::new(&sim.x, &sim.v, (BENCH_LAW, tau), length, sim.dt);
        let mut spread = 0.0f64;
        for _ in 0..600 {
            sim.step();
            naive.step();
            let dx = sim.x.iter().zip(&naive.x).map(|(a, b)| (a - b).abs());
            let dv = sim.v.iter().zip(&naive.v).map(|(a, b)| (a - b).abs());
            // libm's tanh and the engine's one-exp tanh differ by ~1e-15,
            // amplified by the unstable ring over 60 s
            assert!(dx.chain(dv).all(|d| d < 1e-6), "tau {tau}");
            let v0 = sim.v[0];
            spread = spread.max(sim.v.iter().fold(0.0f64, |m, v| m.max((v - v0).abs())));
        }
        // the perturbation grew: the two followed a moving ring, not a uniform one
        assert!(spread > 1e-3, "tau {tau}: spread {spread}");
    }
}
