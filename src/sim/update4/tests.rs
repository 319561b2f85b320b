//! The four-lane update pass against the scalar one.

use super::super::integrate::{ballistic_to, euler_to};
use super::super::road::{check_collision, sense};
use super::*;
use rand::{Rng, SeedableRng};

/// A random road of `n` vehicles: headways around the leader length,
/// some overlapping, accelerations that stop some vehicles within the
/// step, and random overlap flags from the last check.
fn road(rng: &mut impl Rng, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<bool>) {
    let mut x = vec![0.0; n];
    for i in 1..n {
        x[i] = x[i - 1] - rng.random_range(2.0..9.0);
    }
    let v = (0..n).map(|_| rng.random_range(0.0..3.0)).collect();
    let a = (0..n).map(|_| rng.random_range(-40.0..10.0)).collect();
    let was = (0..n).map(|_| rng.random::<bool>()).collect();
    (x, v, a, was)
}

/// `integrate`'s rule for `updates::<BALLISTIC>`.
fn scalar<const BALLISTIC: bool>(x: f64, v: f64, a: f64, dt: f64) -> (f64, f64) {
    if BALLISTIC {
        ballistic_to(x, v, a, v + a * dt, dt)
    } else {
        euler_to(x, v + a * dt, dt)
    }
}

#[test]
fn four_at_a_time_is_the_scalar_pass() {
    same_as_scalar::<true>();
}

#[test]
fn four_euler_updates_at_a_time_are_the_scalar_pass() {
    same_as_scalar::<false>();
}

fn same_as_scalar<const BALLISTIC: bool>() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let (dt, t_new) = (0.1, 3.0);
    let (mut stops, mut events, mut measured) = (0, 0, 0);
    for n in [2, 5, 9, 30, 31, 64, 65] {
        for _ in 0..300 {
            let (x0, v0, a, was0) = road(&mut rng, n);
            let ll = vec![4.5; n];
            // the scalar pass: vehicles 1.. after vehicle 0's update
            let (mut x, mut v, mut was) = (x0.clone(), v0.clone(), was0.clone());
            let (mut h, mut dv) = (vec![0.0; n], vec![0.0; n]);
            let (mut rows, mut hits) = (vec![[0.0; 3]; n], Vec::new());
            // the observer's flags, and the measures of vehicles 1..
            // one by one, in a list to cut at the four-lane pass's end
            let stopped0: Vec<bool> = (0..n).map(|_| rng.random::<bool>()).collect();
            let mut stopped = stopped0.clone();
            let mut seen = vec![Totals::NONE];
            for i in 0..n {
                (x[i], v[i]) = scalar::<BALLISTIC>(x[i], v[i], a[i], dt);
                if i == 0 {
                    continue;
                }
                (h[i], dv[i]) = sense(&x, &v, i);
                check_collision(ll[i], &mut was[i], &mut hits, n, i, h[i], t_new);
                rows[i] = [h[i], v[i], dv[i]];
                let mut t = *seen.last().unwrap();
                t.add([v[i], h[i], dv[i], ll[i]], &mut stopped[i]);
                seen.push(t);
            }
            stops += v.iter().filter(|&&v| v == 0.0).count();
            events += hits.len();
            // the four-lane pass, vehicle 0 updated first
            let (mut x4, mut v4, mut was4) = (x0.clone(), v0.clone(), was0.clone());
            (x4[0], v4[0]) = scalar::<BALLISTIC>(x4[0], v4[0], a[0], dt);
            let (mut h4, mut dv4) = (vec![0.0; n], vec![0.0; n]);
            let (mut rows4, mut hits4) = (vec![[0.0; 3]; n], Vec::new());
            let mut stopped4 = stopped0.clone();
            let u = Updates {
                x: &mut x4,
                v: &mut v4,
                a: &a,
                out: Sensed {
                    h: &mut h4,
                    dv: &mut dv4,
                    leader_len: &ll,
                    in_collision: &mut was4,
                    collisions: &mut hits4,
                    rows: Some(&mut rows4),
                    stream: false,
                    stopped: Some(&mut stopped4),
                    base: 0,
                    n,
                    t_new,
                },
                dt,
            };
            let (done, seen4) = updates::<BALLISTIC, true>(u, 1);
            assert_eq!(done, if cfg!(lanes4) { 1 + (n - 1) / 4 * 4 } else { 1 });
            // the scalar pass's rows past `done` are not the vector's
            let bits = |s: &[f64]| s[..done].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&x4), bits(&x));
            assert_eq!(bits(&v4), bits(&v));
            assert_eq!(bits(&h4), bits(&h));
            assert_eq!(bits(&dv4), bits(&dv));
            assert_eq!(was4[..done], was[..done]);
            assert_eq!(rows4[..done], rows[..done]);
            assert_eq!(stopped4[..done], stopped[..done]);
            assert_eq!(stopped4[done..], stopped0[done..]);
            assert_eq!(seen4, seen[done - 1]);
            measured += usize::from(seen4.min_ttc.is_finite()) + seen4.stops;
            let before = |c: &&Collision| c.follower < done;
            let hits: Vec<_> = hits.iter().filter(before).collect();
            assert_eq!(hits4.iter().collect::<Vec<_>>(), hits);
        }
    }
    // vehicles stopped within the step and collisions both met
    assert!(
        stops > 1000 && events > 1000,
        "{stops} stops, {events} collisions"
    );
    // and stops and closing pairs among the four-lane pass's measures
    assert!(!cfg!(lanes4) || measured > 1000, "{measured} measures");
}
