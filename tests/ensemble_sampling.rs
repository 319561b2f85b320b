//! Scenarios drawing humans from calibration ensembles (`humans.sampling`).
mod common;

use cavsim::inventory::Member;
use cavsim::inventory::{Inventory, INVENTORY_FORMAT};
use cavsim::model::{Fvdm, Model};
use cavsim::scenario::Scenario;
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

fn member(restart: usize, alpha: f64, tau: f64) -> Member {
    Member {
        restart,
        params: Model::Fvdm(law(alpha)),
        tau,
        objective: 0.1,
        f_mix: 0.1,
        long_wave_unstable: false,
        within_delay_margin: tau < 1.0,
    }
}

#[test]
fn ensemble_sampling_draws_members_and_best_sampling_the_best() {
    let tmp = tempfile::tempdir().unwrap();
    // one driver whose best fit is alpha = 2; its ensemble holds two other fits
    let mut e = fvdm_entry("d", law(2.0), 0.2, 12.0);
    e.ensemble = vec![member(1, 1.1, 0.3), member(2, 1.3, 3.0)];
    let inv = Inventory {
        format: INVENTORY_FORMAT.into(),
        seed: 0,
        settings: serde_json::Value::Null,
        entries: vec![e],
    };
    std::fs::write(
        tmp.path().join("inv.json"),
        serde_json::to_string(&inv).unwrap(),
    )
    .unwrap();
    let laws = |sampling: &str, stable_only: bool| -> Vec<(f64, f64)> {
        let text = format!(
            "[road]\ntype = \"ring\"\nlength = 400.0\n[time]\ndt = 0.1\nduration = 1.0\n[vehicles]\ncount = 30\n[humans]\ninventory = \"inv.json\"\nsampling = \"{sampling}\"\nstable_only = {stable_only}\n"
        );
        let path = tmp.path().join("s.toml");
        std::fs::write(&path, text).unwrap();
        let b = Scenario::load(&path).unwrap().build(3).unwrap();
        (0..30)
            .map(|i| match b.sim.model(i) {
                Model::Fvdm(f) => (f.alpha, (b.sim.delay_of(i) * 1e6).round() / 1e6),
                _ => unreachable!(),
            })
            .collect()
    };
    assert!(laws("best", false).iter().all(|&l| l == (2.0, 0.2)));
    let drawn = laws("ensemble", false);
    assert!(drawn.iter().all(|&l| l == (1.1, 0.3) || l == (1.3, 3.0)));
    assert!(
        drawn.contains(&(1.1, 0.3)) && drawn.contains(&(1.3, 3.0)),
        "{drawn:?}"
    );
    // stable_only keeps the members within their delay margin
    assert!(laws("ensemble", true).iter().all(|&l| l == (1.1, 0.3)));
}
