//! The full design search of issue 5: 50 x 50 x 50 gains, 400 frequencies,
//! 100 humans (one drawn sequence from the test inventory), then the local
//! refinement. Goal: under 10 s. Run: `cargo bench --bench design_search`.

use cavsim::inventory::Inventory;
use cavsim::stability::design::{search, Problem, Settings};
use cavsim::stability::humans::humans_from_inventory;
use cavsim::stability::GainSource;
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let inv = Inventory::read(Path::new("tests/data/inventory_small.json")).unwrap();
    let pool = humans_from_inventory(&inv, GainSource::Inventory).unwrap();
    let settings = Settings {
        grid: 50,
        freqs: 400,
        humans: 100,
        draws: 1,
        ..Settings::default()
    };
    let mut g = c.benchmark_group("design");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("search_50x50x50_400w_100h", |b| {
        b.iter(|| {
            // the precomputation is part of the search
            let p = Problem::new(&pool, settings.clone());
            search(&p).0
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
