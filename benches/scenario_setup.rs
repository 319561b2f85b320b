//! Set-up of a long ring: `Scenario::build` (drawing a million drivers from
//! the 172-fit I-80 inventory, placing them at the speed whose mean
//! equilibrium headway fills the ring, and allocating the engine) for the
//! shipped `scenarios/ring_i80.toml` at its density, scaled to N vehicles.
//! Goal (issue 18): linear in N, under 0.2 s at 10^6.
//! Run: `cargo bench --bench scenario_setup`.

use cavsim::scenario::Scenario;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::path::Path;
use std::time::Duration;

/// As the `cavsim` binary: large blocks on transparent huge pages.
#[global_allocator]
static ALLOC: cavsim::sim::HugePages = cavsim::sim::HugePages;

fn bench(c: &mut Criterion) {
    let path = Path::new("scenarios/ring_i80.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let mut g = c.benchmark_group("setup");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for n in [10_000usize, 100_000, 1_000_000] {
        // the shipped ring is 100 vehicles on 1,420 m
        let scaled = text
            .replace("count = 100\n", &format!("count = {n}\n"))
            .replace(
                "length = 1420.0\n",
                &format!("length = {:.1}\n", 14.2 * n as f64),
            );
        let sc = Scenario::parse(&scaled, path).unwrap();
        g.bench_with_input(BenchmarkId::new("ring_i80", n), &sc, |b, sc| {
            b.iter(|| sc.build(1).unwrap().sim.n)
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
