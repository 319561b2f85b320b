//! Set-up of a long ring: `Scenario::build` (drawing a million drivers from
//! the 172-fit I-80 inventory, placing them at the speed whose mean
//! equilibrium headway fills the ring, and allocating the engine) for the
//! shipped `scenarios/ring_i80.toml` at its density, scaled to N vehicles;
//! and the same for the shipped Sugiyama ring of one kind of driver.
//! Goal (issue 18): linear in N, under 0.2 s at 10^6.
//! Run: `cargo bench --bench scenario_setup`.

use cavsim::scenario::Scenario;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::path::Path;
use std::time::Duration;

/// As the `cavsim` binary: large blocks on transparent huge pages.
#[global_allocator]
static ALLOC: cavsim::sim::HugePages = cavsim::sim::HugePages;

/// `file` scaled from `count` vehicles on `length` metres to `n` at its
/// density, without trajectories.
fn scaled(file: &str, (count, length): (usize, f64), n: usize) -> Scenario {
    let path = Path::new(file);
    let text = std::fs::read_to_string(path).unwrap();
    // the trajectories of a million vehicles are not kept
    let text = match text.contains("[output]") {
        true => text,
        false => text + "\n[output]\ntrajectories = false\n",
    };
    let scaled = text
        .replace(&format!("count = {count}\n"), &format!("count = {n}\n"))
        .replace(
            &format!("length = {length:.1}\n"),
            &format!("length = {:.6}\n", length / count as f64 * n as f64),
        )
        .replace("trajectories = true\n", "trajectories = false\n");
    assert_ne!(text, scaled, "{file}: count and length");
    Scenario::parse(&scaled, path).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("setup");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    // the shipped ring of 100 drivers drawn from the I-80 inventory, with
    // their safety rules and noise; and the 22-car Sugiyama ring of one
    // driver (its safety rule on)
    let rings = [
        ("ring_i80", "scenarios/ring_i80.toml", (100, 1420.0)),
        ("sugiyama", "scenarios/sugiyama_ring.toml", (22, 230.0)),
    ];
    for (name, file, at) in rings {
        for n in [10_000usize, 100_000, 1_000_000] {
            let sc = scaled(file, at, n);
            g.bench_with_input(BenchmarkId::new(name, n), &sc, |b, sc| {
                b.iter(|| sc.build(1).unwrap().sim.n)
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
