//! `cavsim bench --cost`: the ring with the safety rule (or noise) against
//! the same ring without, in interleaved pairs; the median ratio lies in
//! its interval, whose coverage is the binomial one for the pairs' count.

use std::process::Command;

fn cavsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_cost_is_a_median_ratio_in_its_interval() {
    let o = cavsim(&[
        "bench", "--cost", "--safety", "--noise", "--sizes", "22,40", "--steps", "200", "--pairs",
        "5", "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["provenance"]["cavsim_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(
        (v["safety"].as_bool(), v["noise_seed"].as_u64()),
        (Some(true), Some(1))
    );
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (r, n) in rows.iter().zip([22, 40]) {
        let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k}: {r}"));
        assert_eq!(
            (r["vehicles"].as_u64(), r["pairs"].as_u64()),
            (Some(n), Some(5))
        );
        assert_eq!(r["steps"].as_u64(), Some(200));
        assert!(
            f("ratio_low") <= f("ratio") && f("ratio") <= f("ratio_high"),
            "{r}"
        );
        // both rings ran
        assert!(
            f("ratio") > 0.0 && f("plain_vehicle_steps_per_s") > 0.0,
            "{r}"
        );
        // 5 pairs: the range, covering 1 - 2 / 32
        assert!((f("coverage") - 30.0 / 32.0).abs() < 1e-12, "{r}");
    }
}

#[test]
fn the_cost_of_nothing_is_refused() {
    let o = cavsim(&["bench", "--cost", "--sizes", "22"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--safety") && err.contains("--noise"), "{err}");
    let o = cavsim(&["bench", "--pairs", "3", "--safety"]);
    assert_eq!(o.status.code(), Some(2), "--pairs without --cost");
    let o = cavsim(&["bench", "--cost", "--safety", "--baseline"]);
    assert_eq!(o.status.code(), Some(2), "--cost with --baseline");
}
