//! `stability`/`design --ensemble`: humans drawn from calibration ensembles,
//! every driver weighing the same whatever its ensemble's size.
mod common;

use cavsim::inventory::Member;
use cavsim::inventory::{Inventory, INVENTORY_FORMAT};
use cavsim::model::{Fvdm, Model};
use cavsim::stability::humans::{draw_many, humans_or_skipped};
use cavsim::stability::GainSource;
use common::fvdm_entry;

fn law(alpha: f64) -> Fvdm {
    Fvdm {
        alpha,
        beta: 0.5,
        v0: 10.0,
        m: 0.15,
        bf: 10.0,
        bc: 7.0,
    }
}

fn member(restart: usize, alpha: f64) -> Member {
    Member {
        restart,
        params: Model::Fvdm(law(alpha)),
        tau: 0.2,
        objective: 0.1,
        f_mix: 0.1,
        long_wave_unstable: false,
        within_delay_margin: true,
    }
}

fn inventory() -> Inventory {
    let mut a = fvdm_entry("a", law(1.0), 0.2, 12.0);
    a.ensemble = vec![member(0, 1.0)];
    let mut b = fvdm_entry("b", law(2.0), 0.2, 12.0);
    b.ensemble = vec![member(0, 2.0), member(2, 2.5), member(3, 3.0)];
    Inventory {
        format: INVENTORY_FORMAT.into(),
        seed: 0,
        settings: serde_json::Value::Null,
        entries: vec![a, b],
    }
}

#[test]
fn every_driver_weighs_the_same_and_members_share_its_draws() {
    let (pool, skipped) = humans_or_skipped(&inventory(), GainSource::Inventory, true).unwrap();
    assert!(skipped.is_empty());
    let ids: Vec<&str> = pool.iter().map(|h| h.pair_id.as_str()).collect();
    assert_eq!(ids, ["a#0", "b#0", "b#2", "b#3"]);
    // each member's gains are its own law's at the driver's mean headway
    assert!((pool[3].gains.k2 - 3.0).abs() < 1e-12);
    let seqs = draw_many(&pool, 100, 40, 9);
    let n = (100 * 40) as f64;
    let share_a = seqs.iter().flatten().filter(|&&k| k == 0).count() as f64 / n;
    let share_b3 = seqs.iter().flatten().filter(|&&k| k == 3).count() as f64 / n;
    // driver a: 1/2 (not 1/4); each of b's three members: 1/6 (sd ~0.008 and ~0.006)
    assert!((share_a - 0.5).abs() < 0.03, "{share_a}");
    assert!((share_b3 - 1.0 / 6.0).abs() < 0.025, "{share_b3}");
    // without ensembles the pool is the best fits, as before
    let (best, _) = humans_or_skipped(&inventory(), GainSource::Inventory, false).unwrap();
    assert_eq!(best.len(), 2);
    // an inventory without ensembles says what to do
    let mut inv = inventory();
    inv.entries[1].ensemble.clear();
    let e = humans_or_skipped(&inv, GainSource::Inventory, true)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("entries[1] (b): key `ensemble`: missing; calibrate with --restarts"),
        "{e}"
    );
}
