//! sEMA kernel and the smoothing of whole trajectories.

use cavsim::data::ngsim::read_trajectories;
use cavsim::data::pairs::smooth_trajectory;
use cavsim::data::sema::{differentiate, sema};
use cavsim::data::{Format, Sema};
use std::path::Path;

const US101: &str = "tests/data/ngsim/us101_0750_veh200plus.csv";

#[test]
fn kernel_matches_hand_computed_case() {
    // A unit impulse at k = 4 (1-based) of N = 7, Delta = 1 (3 Delta = 3).
    // k = 4: D = min(3, 3, 3) = 3 -> 1 / (1 + 2e^-1 + 2e^-2 + 2e^-3) = 0.474833
    // k = 3, 5: D = 2 -> e^-1 / (1 + 2e^-1 + 2e^-2) = 0.183350
    // k = 2, 6: D = 1, window misses the impulse -> 0; k = 1, 7: D = 0 -> z.
    let z = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let s = sema(&z, 1.0);
    let want = [0.0, 0.0, 0.183350, 0.474833, 0.183350, 0.0, 0.0];
    for (k, (a, b)) in s.iter().zip(want).enumerate() {
        assert!((a - b).abs() < 1e-6, "k = {}: {a} vs {b}", k + 1);
    }
    // The ends keep their raw values (zero-width window).
    let z = [5.0, 1.0, 2.0, 3.0, 9.0];
    let s = sema(&z, 2.0);
    assert_eq!((s[0], s[4]), (5.0, 9.0));
    // k = 2: D = 1 -> (1 + e^-0.5 (5 + 2)) / (1 + 2 e^-0.5)
    let w = (-0.5f64).exp();
    assert!((s[1] - (1.0 + w * 7.0) / (1.0 + 2.0 * w)).abs() < 1e-12);
}

#[test]
fn constant_speed_is_unchanged_at_the_ends_too() {
    let dt = 0.1;
    let x: Vec<f64> = (0..200).map(|k| 37.0 + 13.5 * k as f64 * dt).collect();
    let s = Sema::default().smooth(&x, dt);
    for (k, &xk) in x.iter().enumerate() {
        assert!((s.x[k] - xk).abs() < 1e-9, "x at {k}");
        assert!((s.v[k] - 13.5).abs() < 1e-9, "v at {k}: {}", s.v[k]);
        assert!(s.a[k].abs() < 1e-7, "a at {k}: {}", s.a[k]);
    }
}

#[test]
fn differences_are_exact_for_a_parabola() {
    // x = 2 t^2: v = 4 t, a = 4 (central differences are exact inside).
    let dt = 0.1;
    let x: Vec<f64> = (0..20).map(|k| 2.0 * (k as f64 * dt).powi(2)).collect();
    let (v, a) = differentiate(&x, dt);
    for k in 1..19 {
        assert!((v[k] - 4.0 * k as f64 * dt).abs() < 1e-9);
        assert!((a[k] - 4.0).abs() < 1e-9);
    }
}

#[test]
fn smoothed_speeds_integrate_to_smoothed_positions() {
    // The integral of the smoothed speed, started at the smoothed position,
    // against the smoothed position. Speeds and positions are smoothed with
    // different widths (1 s and 0.5 s) of the raw, noisy data, so they do
    // not match exactly; the drift must stay well under a metre over
    // trajectories ~45 s and ~600 m long (raw position noise is ~1 m).
    let rr = read_trajectories(Path::new(US101), Format::Auto, false, &|_| true).unwrap();
    let sema = Sema::default();
    let (mut sum2, mut n) = (0.0, 0usize);
    for t in &rr.trajectories {
        let s = smooth_trajectory(t, &sema, 0.1);
        for seg in s.segments() {
            let r = &s.rows[seg];
            assert!(r.len() > 200);
            let mut x = r[0].local_y;
            let mut worst: f64 = 0.0;
            for k in 1..r.len() {
                x += 0.5 * (r[k - 1].v + r[k].v) * 0.1;
                let d = x - r[k].local_y;
                worst = worst.max(d.abs());
                sum2 += d * d;
                n += 1;
            }
            assert!(worst < 1.0, "vehicle {}: drift {worst} m", t.vehicle);
        }
    }
    let rms = (sum2 / n as f64).sqrt();
    assert!(rms < 0.4, "rms drift {rms} m");
}
