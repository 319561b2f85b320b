//! Properties of the readers: a pair file survives a write and a read
//! unchanged, and no reader panics on a damaged file — each returns rows
//! it can stand behind (finite, ordered) or an error.

use cavsim::data::pairfile::{read_pairs_from, write_pairs};
use cavsim::scenario::Scenario;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read_pairs(text: &str, skip_bad: bool) -> anyhow::Result<cavsim::data::pairfile::PairFile> {
    read_pairs_from(text.as_bytes(), Path::new("p.csv"), skip_bad)
}

/// A damage to a text: at a fraction of its length, delete a byte, replace
/// it, or insert one of the characters readers trip over.
#[derive(Debug, Clone)]
enum Damage {
    Delete(f64),
    Replace(f64, u8),
    Insert(f64, &'static str),
}

fn damage() -> impl Strategy<Value = Damage> {
    let bytes = prop::sample::select(b",.-e\n\"x0 9".to_vec());
    let inserts = prop::sample::select(vec![
        ",", "\n", "nan", "inf", "-", "1e308", "\"", "{", "]", "=", "\u{00e9}", "",
    ]);
    prop_oneof![
        (0.0..1.0f64).prop_map(Damage::Delete),
        (0.0..1.0f64, bytes).prop_map(|(f, b)| Damage::Replace(f, b)),
        (0.0..1.0f64, inserts).prop_map(|(f, s)| Damage::Insert(f, s)),
    ]
}

fn apply(text: &str, ds: &[Damage]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for d in ds {
        let at = |f: f64, n: usize| ((f * n as f64) as usize).min(n.saturating_sub(1));
        match *d {
            Damage::Delete(f) if !b.is_empty() => {
                b.remove(at(f, b.len()));
            }
            Damage::Replace(f, c) if !b.is_empty() => {
                let i = at(f, b.len());
                b[i] = c;
            }
            Damage::Insert(f, s) => {
                let i = at(f, b.len() + 1);
                b.splice(i..i, s.bytes());
            }
            _ => {}
        }
    }
    b
}

fn head(path: &str, lines: usize) -> String {
    let text = std::fs::read_to_string(repo().join(path)).unwrap();
    text.lines().take(lines).map(|l| format!("{l}\n")).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// write(read(text)) is a fixed point, and the values read back are
    /// the written ones to the file's five decimals (in feet).
    #[test]
    fn pair_files_round_trip(
        start in 0u32..10_000,
        xs in prop::collection::vec((0.0..3000.0f64, 0.0..100.0f64, -10.0..10.0f64), 2..40),
        gap in 5.0..300.0f64,
    ) {
        let mut text = String::from(
            "pair_id,period,follower_id,leader_id,lane_id,t,x_follower,v_follower,a_follower,x_leader,v_leader,a_leader,leader_length,spacing,dv\n",
        );
        for (k, &(x, v, a)) in xs.iter().enumerate() {
            let t = (start as usize + k) as f64 * 0.1;
            text.push_str(&format!(
                "p1,per,2,1,3,{t:.5},{x:.5},{v:.5},{a:.5},{:.5},{v:.5},{a:.5},15.00000,{:.5},0.00000\n",
                x + gap,
                gap - 15.0
            ));
        }
        let once = read_pairs(&text, false).unwrap();
        prop_assert_eq!(once.pairs.len(), 1);
        let p = &once.pairs[0];
        prop_assert_eq!(p.len(), xs.len());
        for (k, &(x, v, _)) in xs.iter().enumerate() {
            prop_assert!((p.x_follower[k] / 0.3048 - x).abs() < 1e-4);
            prop_assert!((p.v_follower[k] / 0.3048 - v).abs() < 1e-4);
        }
        let t1 = write_pairs(&once.pairs, &once.periods);
        let twice = read_pairs(&t1, false).unwrap();
        prop_assert_eq!(write_pairs(&twice.pairs, &twice.periods), t1);
    }

    /// A damaged pair file gives an error, or (skipping bad rows) pairs
    /// whose every value is finite and whose times increase.
    #[test]
    fn damaged_pair_files_never_panic(ds in prop::collection::vec(damage(), 1..6), skip in any::<bool>()) {
        let base = head("tests/data/calibrate/i80_pairs_extract.csv", 40);
        let text = String::from_utf8_lossy(&apply(&base, &ds)).into_owned();
        if let Ok(f) = read_pairs(&text, skip) {
            for p in &f.pairs {
                for v in [&p.t, &p.x_follower, &p.v_follower, &p.x_leader, &p.v_leader] {
                    prop_assert!(v.iter().all(|x| x.is_finite()), "{}", p.pair_id);
                }
                prop_assert!(p.t.windows(2).all(|w| w[1] > w[0]));
            }
        }
    }

    /// A damaged leader trace gives an error or times that increase and
    /// finite speeds of at least zero.
    #[test]
    fn damaged_traces_never_panic(ds in prop::collection::vec(damage(), 1..6)) {
        let base = "t,v\n0,10\n1,9.5\n2,8\n3.5,8.25\n";
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("trace.csv");
        std::fs::write(&p, apply(base, &ds)).unwrap();
        if let Ok((t, v)) = cavsim::scenario::read_trace(&p) {
            prop_assert!(t.windows(2).all(|w| w[1] > w[0]));
            prop_assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
        }
    }

    /// Damaged sweep rows (a resumed or merged sweep.csv) give an error or
    /// rows of finite numbers.
    #[test]
    fn damaged_sweep_rows_never_panic(ds in prop::collection::vec(damage(), 1..6), truncate in any::<bool>()) {
        let base = head("results/sweep_ring_sweep/sweep.csv", 6);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sweep.csv");
        std::fs::write(&p, apply(&base, &ds)).unwrap();
        if let Ok(rows) = cavsim::sweep::read_rows(&p, truncate) {
            for r in rows {
                prop_assert!(r.rate.is_finite());
                prop_assert!(r.values.iter().flatten().all(|x| x.is_finite()));
            }
        }
    }

    /// A damaged inventory is refused or read; never a panic.
    #[test]
    fn damaged_inventories_never_panic(ds in prop::collection::vec(damage(), 1..4)) {
        let base = std::fs::read_to_string(repo().join("tests/data/inventory_small.json")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("inv.json");
        std::fs::write(&p, apply(&base, &ds)).unwrap();
        let _ = cavsim::inventory::Inventory::read(&p);
    }

    /// A damaged scenario is refused with a message naming the file, or
    /// validated; never a panic.
    #[test]
    fn damaged_scenarios_never_panic(ds in prop::collection::vec(damage(), 1..4)) {
        let base = std::fs::read_to_string(repo().join("scenarios/sugiyama_ring.toml")).unwrap();
        let text = String::from_utf8_lossy(&apply(&base, &ds)).into_owned();
        if let Err(e) = Scenario::parse(&text, Path::new("damaged.toml")) {
            prop_assert!(e.to_string().contains("damaged.toml"), "{}", e);
        }
    }
}
