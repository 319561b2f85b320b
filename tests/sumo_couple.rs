//! `cavsim sumo couple` against real SUMO: SUMO's IDM humans, cavsim's CAV.

mod sumo_support;

use cavsim::scenario::Scenario;
use cavsim::sumo::couple::{couple, CoupleOptions};
use sumo_support::*;

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn coupled_ring_stays_closed_for_300_s_and_matches_cavsim() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&scenario("idm_ring_one_cav.toml")).unwrap();
    let opt = CoupleOptions {
        sumo_compat: true,
        ..Default::default()
    };
    let r = couple(&sc, &opt, &sumo, dir.path()).unwrap();
    let c = &r.run;
    assert_eq!(c.duration, 300.0);
    assert_eq!(c.steps, 3000);
    assert_eq!(c.min_vehicles_seen, 22, "a vehicle left the ring");
    assert_eq!(c.sumo_collisions, 0);
    assert_eq!(c.sumo_teleports, 0);
    assert_eq!(c.coupled.collisions, 0);
    assert!(c.coupled.min_headway > 5.0, "{}", c.coupled.min_headway);
    // with SUMO's update in cavsim the two runs are the same computation:
    // the setSpeed command adds no delay beyond the Euler step
    let (v, x) = (
        c.speed_rmse_vs_cavsim.unwrap(),
        c.position_rmse_vs_cavsim.unwrap(),
    );
    assert!(v < 1e-9 && x < 1e-9, "speed {v}, position {x}");
    // and the CAV damps the wave that the humans alone build up
    let humans = c.humans_only.as_ref().unwrap();
    assert!(humans.stops > 10 && humans.speed_std > 1.0);
    assert!(
        c.coupled.stops == 0 && c.coupled.speed_std < 0.05,
        "{:?}",
        c.coupled
    );
    // the recorded trajectories: 3001 records of 22 vehicles
    let csv = std::fs::read_to_string(dir.path().join("coupled_trajectories.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3001 * 22);
    assert!(dir.path().join("couple.json").is_file());
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn coupled_ring_with_a_v_star_heard_from_ahead_matches_cavsim() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = scenario("idm_ring_one_cav.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace(
        r#"v_star = { source = "mean_speed" }"#,
        r#"v_star = { source = "ahead", count = 5, range = 80.0, delay = 0.5, filter = 1.0 }"#,
    );
    assert!(text.contains("ahead"));
    let sc = Scenario::parse(&text, &path).unwrap();
    let opt = CoupleOptions {
        sumo_compat: true,
        ..Default::default()
    };
    let c = couple(&sc, &opt, &sumo, dir.path()).unwrap().run;
    assert_eq!(c.min_vehicles_seen, 22, "a vehicle left the ring");
    // the same feed on both sides: the coupled run is cavsim's computation
    let (v, x) = (
        c.speed_rmse_vs_cavsim.unwrap(),
        c.position_rmse_vs_cavsim.unwrap(),
    );
    assert!(v < 1e-9 && x < 1e-9, "speed {v}, position {x}");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn couple_refuses_fvdm_humans() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&scenario("sugiyama_ring.toml")).unwrap();
    let err = couple(&sc, &CoupleOptions::default(), &sumo, dir.path()).unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains("FVDM") && msg.contains("mirror"), "{msg}");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn raw_client_gives_the_same_coupled_run_as_traci_rs() {
    let Some(sumo) = sumo() else { return };
    let sc = Scenario::load(&scenario("idm_ring_one_cav.toml")).unwrap();
    let run = |client| {
        let dir = tempfile::tempdir().unwrap();
        let opt = CoupleOptions {
            client,
            duration: Some(60.0),
            references: false,
            fcd: false,
            ..Default::default()
        };
        let r = couple(&sc, &opt, &sumo, dir.path()).unwrap();
        assert_eq!(r.run.min_vehicles_seen, 22);
        std::fs::read_to_string(dir.path().join("coupled_trajectories.csv")).unwrap()
    };
    use cavsim::sumo::traci::Client;
    let a = run(Client::TraciRs);
    let b = run(Client::Raw);
    assert_eq!(a.lines().count(), 1 + 601 * 22);
    assert!(a == b, "the two TraCI clients disagree");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn coupled_straight_platoon_with_cavs_matches_cavsim() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let extra = "[cav]\ncount = 2\ngains = { k1 = 0.05, k2 = 1.0, k3 = 0.5 }\nlambda2 = 1.0\n";
    let sc = Scenario::load(&straight_idm(dir.path(), extra)).unwrap();
    let opt = CoupleOptions {
        sumo_compat: true,
        ..Default::default()
    };
    let r = couple(&sc, &opt, &sumo, &dir.path().join("out")).unwrap();
    let c = &r.run;
    assert_eq!(c.cav_indices.len(), 2);
    assert_eq!(
        (c.min_vehicles_seen, c.sumo_collisions, c.sumo_teleports),
        (11, 0, 0)
    );
    let (v, x) = (
        c.speed_rmse_vs_cavsim.unwrap(),
        c.position_rmse_vs_cavsim.unwrap(),
    );
    assert!(v < 1e-9 && x < 1e-8, "speed {v}, position {x}");
}
