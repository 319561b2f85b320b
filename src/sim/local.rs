//! Local stability of one linearised driver behind a steady leader, as the
//! engine steps it (docs/calibrate.md, "Stable at the step"). The delay
//! margin (`Gains::delay_margin`) is a statement about the differential
//! equation; at dt = 0.1 s a stiff fit (large `k2 + k3`) can ring or
//! diverge although its delay is within that margin.

use super::integrate::UpdateRule;
use super::Delay;
use crate::model::Gains;

/// The per-step growth factor of the slowest-decaying mode (the spectral
/// radius of the linearised one-step map): the driver's headway and speed
/// deviations `dh`, `dv` behind a leader at constant speed, its law
/// `a = k1 dh - k2 dv + k3 ddv` read `tau` late from the interpolated
/// history (`ddv = -dv`), stepped by `rule`. Below 1 the engine's driver
/// settles; at or above 1 it oscillates ever more (or drifts, 1 exactly, when
/// `k1 = 0` leaves the headway free). Found by power iteration: the
/// deviation's norm, renormalised, over 4,000 steps after 1,000 settling.
pub fn step_radius(g: Gains, tau: f64, dt: f64, rule: UpdateRule) -> f64 {
    let d = Delay::new(tau.max(0.0), dt);
    let len = d.steps + 2;
    // ring buffer of (dh, dv), newest at `head`
    let mut hist = vec![(1.0f64, 0.3f64); len];
    let mut head = 0;
    let (k1, c) = (g.k1, g.k2 + g.k3);
    let mut log_growth = 0.0;
    let (settle, measure) = (1000, 4000);
    for n in 0..settle + measure {
        let at = |k: usize| hist[(head + len - k) % len];
        let (a0, a1) = (at(d.steps), at(d.steps + 1));
        let (h_d, v_d) = (a0.0 + d.frac * (a1.0 - a0.0), a0.1 + d.frac * (a1.1 - a0.1));
        let a = k1 * h_d - c * v_d;
        let (h, v) = hist[head];
        let next = match rule {
            UpdateRule::Ballistic => (h - v * dt - 0.5 * a * dt * dt, v + a * dt),
            UpdateRule::Euler => (h - (v + a * dt) * dt, v + a * dt),
        };
        head = (head + 1) % len;
        hist[head] = next;
        if n % 25 == 24 {
            let norm = hist
                .iter()
                .fold(0.0f64, |m, p| m.max(p.0.abs()).max(p.1.abs()));
            if !(norm.is_finite() && norm > 0.0) {
                return if norm == 0.0 { 0.0 } else { f64::INFINITY };
            }
            hist.iter_mut().for_each(|p| *p = (p.0 / norm, p.1 / norm));
            if n >= settle {
                log_growth += norm.ln();
            }
        }
    }
    // the norm taken after the last step is the growth over `measure` steps
    (log_growth / measure as f64).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spectral radius of a 2x2 matrix [[a, b], [c, d]], in closed form.
    fn radius2(a: f64, b: f64, c: f64, d: f64) -> f64 {
        let (tr, det) = (a + d, a * d - b * c);
        let disc = tr * tr - 4.0 * det;
        if disc < 0.0 {
            det.sqrt()
        } else {
            (0.5 * (tr.abs() + disc.sqrt())).max(0.5 * (tr.abs() - disc.sqrt()).abs())
        }
    }

    fn gains(k1: f64, c: f64) -> Gains {
        Gains {
            k1,
            k2: 0.75 * c,
            k3: 0.25 * c,
        }
    }

    #[test]
    fn without_delay_the_radius_is_that_of_the_two_by_two_step() {
        let dt = 0.1;
        for (k1, c) in [(1.0, 1.0), (1.0, 2.0), (0.3, 0.5), (4.0, 9.0), (30.0, 4.0)] {
            // Euler: v' = v + dt (k1 h - c v), h' = h - dt v'
            let e = radius2(
                1.0 - dt * dt * k1,
                -dt * (1.0 - c * dt),
                dt * k1,
                1.0 - c * dt,
            );
            let got = step_radius(gains(k1, c), 0.0, dt, UpdateRule::Euler);
            assert!((got - e).abs() < 2e-3, "Euler {k1} {c}: {got} against {e}");
            // ballistic: h' = h - v dt - a dt^2 / 2, v' = v + a dt
            let b = radius2(
                1.0 - 0.5 * k1 * dt * dt,
                -dt + 0.5 * c * dt * dt,
                k1 * dt,
                1.0 - c * dt,
            );
            let got = step_radius(gains(k1, c), 0.0, dt, UpdateRule::Ballistic);
            assert!(
                (got - b).abs() < 2e-3,
                "ballistic {k1} {c}: {got} against {b}"
            );
        }
    }

    #[test]
    fn one_step_of_delay_makes_a_stiff_driver_diverge() {
        // k1 = 0, tau = dt, Euler: v_{n+1} = v_n - c dt v_{n-1}, roots of
        // z^2 - z + c dt: |z| = sqrt(c dt) when complex; above the headway's
        // neutral mode (1) once c dt > 1
        let dt = 0.1;
        for cdt in [1.21, 1.44, 2.0] {
            let got = step_radius(gains(0.0, cdt / dt), dt, dt, UpdateRule::Euler);
            assert!((got - cdt.sqrt()).abs() < 2e-3, "{cdt}: {got}");
        }
        // a delay within the continuous margin, stable at a fine step, is
        // unstable at 0.1 s when the driver is stiff
        let g = Gains {
            k1: 4.8,
            k2: 9.3,
            k3: 1.1,
        };
        assert!(0.1 < g.delay_margin());
        assert!(step_radius(g, 0.1, 0.001, UpdateRule::Ballistic) < 1.0);
        assert!(step_radius(g, 0.1, 0.1, UpdateRule::Ballistic) > 1.0);
    }
}
