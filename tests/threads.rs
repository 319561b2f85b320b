//! A step split over threads (docs/architecture.md, "Threads") equals the
//! one-thread step to the last bit: positions, speeds, accelerations,
//! headways and the collision log, on rings and straight roads, with and
//! without delays, the safety rule and noise.

use cavsim::cli::bench::{bench_ring, BENCH_LAW};
use cavsim::model::{Idm, Model, SafeSpeed, VStarSource};
use cavsim::sim::{Kind, LeaderProfile, Noise, Sim, Topology, UpdateRule, VehicleSpec};

/// Step `make()` with one thread and with `threads` chunks on a pool of two
/// workers, and require every state array and the collisions to be equal.
fn same_run(make: impl Fn() -> Sim, threads: usize, steps: usize) -> Sim {
    let mut one = make();
    for _ in 0..steps {
        one.step();
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut many = make();
    many.set_threads(threads);
    pool.install(|| {
        for _ in 0..steps {
            many.step();
        }
    });
    let bits = |xs: &[f64]| xs.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.x), bits(&many.x), "positions");
    assert_eq!(bits(&one.v), bits(&many.v), "speeds");
    assert_eq!(bits(&one.a), bits(&many.a), "accelerations");
    assert_eq!(bits(&one.h), bits(&many.h), "headways");
    assert_eq!(bits(&one.dv), bits(&many.dv), "speed differences");
    assert_eq!(one.collisions, many.collisions, "collisions");
    one
}

#[test]
fn a_delayed_ring_with_rule_and_noise_is_the_same_on_any_thread_count() {
    let n = 30_011;
    let make = || {
        let mut sim = bench_ring(n, 0.25);
        sim.set_safety(vec![SafeSpeed::new(6.0, 6.0, 1.0, 0.25, sim.dt); n]);
        let noise = Noise {
            sigma: 0.3,
            tau: 2.0,
        };
        sim.set_noise(&vec![noise; n], 7);
        sim
    };
    for threads in [2, 3, 5] {
        let sim = same_run(make, threads, 150);
        // the run went somewhere: the noise moved every driver off the
        // equilibrium the ring started in
        let v0 = bench_ring(n, 0.25).v[n / 2];
        assert!(sim.v.iter().filter(|&&v| v != v0).count() > n / 2);
    }
}

#[test]
fn collisions_are_logged_in_the_same_order_on_any_thread_count() {
    let n = 40_000;
    let make = || {
        let mut sim = bench_ring(n, 0.25);
        // every 997th driver starts 20 m/s too fast and runs into its leader
        for i in (0..n).step_by(997) {
            sim.v[i] += 20.0;
        }
        // and so does the first driver of each of the four chunks, whose
        // headway is taken after the chunks' passes
        for i in [n / 4, n / 2, 3 * n / 4] {
            sim.v[i] += 20.0;
        }
        sim
    };
    let sim = same_run(make, 4, 40);
    assert!(
        sim.collisions.len() > 30,
        "{} collisions",
        sim.collisions.len()
    );
    assert!(sim.collisions.windows(2).any(|w| w[0].t == w[1].t));
}

#[test]
fn a_straight_mixed_road_without_delays_is_the_same_on_any_thread_count() {
    let n = 25_000;
    let make = || {
        let fvdm = Model::Fvdm(BENCH_LAW);
        let idm = Model::Idm(Idm {
            v0: 20.0,
            t: 1.2,
            a: 1.0,
            b: 1.5,
            s0: 2.0,
            delta: 4.0,
        });
        let specs = (0..n)
            .map(|i| VehicleSpec {
                kind: Kind::Hdv,
                model: if i % 3 == 0 { idm } else { fvdm },
                tau: 0.0,
                length: 4.5,
                accel_min: -6.0,
                accel_max: 3.0,
                x0: -(i as f64) * 12.0,
                v0: 7.0,
            })
            .collect();
        let leader = LeaderProfile::Brake {
            speed: 7.0,
            decel: 3.0,
            start: 1.0,
            duration: 2.0,
            recovery: None,
        };
        let road = Topology::Straight { leader };
        Sim::new(road, specs, 0.1, UpdateRule::Euler, VStarSource::MeanSpeed)
    };
    let sim = same_run(make, 2, 100);
    // the run went somewhere: the drivers behind the head changed speed
    assert!(sim.v[1..50].iter().all(|&v| (v - 7.0).abs() > 0.01));
}

/// `cavsim run --threads` writes the same summary.json as one thread: the
/// step and the per-step measures split, the sums kept in vehicle order.
#[test]
fn cavsim_run_on_threads_writes_the_same_summary() {
    let dir = std::env::temp_dir().join(format!("cavsim_threads_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("big_ring.toml");
    std::fs::write(
        &scenario,
        r#"name = "big_ring"
seed = 3
[road]
type = "ring"
length = 418000.0
[time]
dt = 0.1
duration = 40.0
warmup = 5.0
[vehicles]
count = 40000
length = 4.5
[humans]
model = "fvdm"
tau = 0.25
params = { alpha = 1.0, beta = 0.2, v0 = 8.0, m = 0.15, bf = 10.0, bc = 5.0 }
safety = { decel = 6.0 }
noise = { sigma = 0.3, tau = 2.0 }
[cav]
penetration = 0.0
gains = { k1 = 0.0, k2 = 0.5, k3 = 0.1 }
[output]
trajectories = false
plots = false
"#,
    )
    .unwrap();
    let summary = |threads: &str| {
        let out = dir.join(format!("out{threads}"));
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_cavsim"))
            .args([
                "run",
                scenario.to_str().unwrap(),
                "--threads",
                threads,
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        std::fs::read_to_string(out.join("summary.json")).unwrap()
    };
    let one = summary("1");
    assert_eq!(one, summary("2"));
    assert_eq!(one, summary("3"));
    // the noise made the ring move: stops or a speed spread to measure
    let json: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert!(json["speed_std"].as_f64().unwrap() > 0.01, "{json}");
    std::fs::remove_dir_all(&dir).ok();
}
