//! `cavsim sumo mirror` against real SUMO: cavsim's FVDM ring (a law SUMO
//! does not have) replayed in SUMO, with SUMO's emission model.

mod sumo_support;

use cavsim::scenario::Scenario;
use cavsim::sumo::mirror::{mirror, MirrorOptions};
use sumo_support::*;

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn mirrored_fvdm_ring_follows_cavsim_and_gets_sumo_emissions() {
    let Some(sumo) = sumo() else { return };
    let wave_dir = tempfile::tempdir().unwrap();
    let sc = Scenario::load(&scenario("sugiyama_ring.toml")).unwrap();
    let wave = mirror(&sc, &MirrorOptions::default(), &sumo, wave_dir.path())
        .unwrap()
        .run;
    // SUMO carries exactly cavsim's speeds; positions too, except for one
    // step where a ballistic correction would cross an edge boundary
    assert_eq!(wave.speed_rmse, 0.0);
    assert!(wave.position_rmse < 1e-3, "{}", wave.position_rmse);
    assert!(wave.position_max_abs < 0.1, "{}", wave.position_max_abs);
    assert_eq!(wave.per_vehicle.len(), 22);
    // SUMO's distance (the sum of its speeds) is what cavsim drove: 300 s
    // at the mean speed of all samples, close to the post-warm-up mean
    let km_expected = 22.0 * 300.0 * wave.cavsim.mean_speed / 1000.0;
    assert!(
        (wave.vehicle_km - km_expected).abs() < 0.05 * km_expected,
        "{}",
        wave.vehicle_km
    );
    for v in &wave.per_vehicle {
        assert!(v.fuel_g_per_km > 20.0 && v.fuel_g_per_km < 500.0, "{v:?}");
        // CO2 from petrol: about 3.1 g per g of fuel
        let ratio = v.co2_g / v.fuel_g;
        assert!((2.9..3.3).contains(&ratio), "{ratio}");
    }
    assert!(wave_dir.path().join("sumo").join("emissions.xml").is_file());
    assert!(wave_dir.path().join("mirror.json").is_file());

    // the same ring without the perturbation stays uniform at nearly the
    // same mean speed (the unstable mode grows from rounding only, so the
    // cars differ by parts per million): every car burns the same, and less
    // than in the wave
    let uni_dir = tempfile::tempdir().unwrap();
    let p = scenario_variant(uni_dir.path(), "sugiyama_ring.toml", |t| {
        t.replace("perturbation = { vehicle = 0, dx = 0.5 }", "")
    });
    let uni = mirror(
        &Scenario::load(&p).unwrap(),
        &MirrorOptions::default(),
        &sumo,
        uni_dir.path(),
    )
    .unwrap()
    .run;
    assert!(uni.position_max_abs < 1e-6);
    let f0 = uni.per_vehicle[0].fuel_g_per_km;
    assert!(uni
        .per_vehicle
        .iter()
        .all(|v| (v.fuel_g_per_km - f0).abs() < 1e-4 * f0));
    assert!((uni.cavsim.mean_speed - wave.cavsim.mean_speed).abs() < 0.1);
    assert!(
        wave.fuel_g_per_vkm > 1.2 * uni.fuel_g_per_vkm,
        "stop-and-go {} vs uniform {} g/km",
        wave.fuel_g_per_vkm,
        uni.fuel_g_per_vkm
    );
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn mirrored_straight_platoon_follows_its_leader_profile() {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("straight.toml");
    std::fs::write(
        &p,
        r#"
name = "straight_brake"
seed = 1
[road]
type = "straight"
[time]
dt = 0.1
duration = 120.0
[vehicles]
count = 10
length = 4.5
[initial]
spacing = "equilibrium"
[humans]
model = "fvdm"
params = { alpha = 0.8, beta = 0.3, v0 = 12.0, m = 0.15, bf = 10.0, bc = 7.0 }
[leader]
profile = "brake"
speed = 10.0
decel = 2.0
start = 20.0
duration = 3.0
recovery = 5.0
"#,
    )
    .unwrap();
    let sc = Scenario::load(&p).unwrap();
    let r = mirror(&sc, &MirrorOptions::default(), &sumo, dir.path())
        .unwrap()
        .run;
    assert_eq!(r.vehicles, 11);
    assert_eq!(r.speed_rmse, 0.0);
    assert!(r.position_rmse < 1e-4 && r.position_max_abs < 0.05, "{r:?}");
    // the head drove its profile: 10 m/s except for the braking episode
    let head = &r.per_vehicle[0];
    assert!((head.distance_km - 1.2).abs() < 0.03, "{head:?}");
    assert!(r.per_vehicle.iter().all(|v| v.fuel_g > 0.0));
    // compare refuses a straight road and points to mirror
    let err = cavsim::sumo::compat::precheck(&sc, None, "compare")
        .unwrap_err()
        .to_string();
    assert!(err.contains("mirror"), "{err}");
}
