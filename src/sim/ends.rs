//! The road's ends in a step: a straight road's head moved along its
//! profile before the pass, and after it the ring's seam (vehicle 0's new
//! headway behind the last vehicle) and vehicle 0's last entries.

use super::extremes::Watch;
use super::road::check_collision;
use super::{Collision, History, Topology};

/// Move a straight road's head along its profile (exactly in speed;
/// position by the trapezoid rule, exact for piecewise-linear speed) and
/// return the first vehicle the pass drives: 1 there, 0 on a ring. The
/// head's old state is not read again: vehicle 1 reads h[1], dv[1].
#[inline(always)]
pub(super) fn move_head(
    topology: &Topology,
    x: &mut [f64],
    v: &mut [f64],
    a: &mut [f64],
    dt: f64,
    t_new: f64,
) -> usize {
    match topology {
        Topology::Ring { .. } => 0,
        Topology::Straight { leader } => {
            let v1 = leader.speed(t_new);
            a[0] = (v1 - v[0]) / dt;
            x[0] += 0.5 * (v[0] + v1) * dt;
            v[0] = v1;
            1
        }
    }
}

/// Vehicle 0's measures, if watched, and its delay-line entry, last: its
/// headway is new only once the pass and the ring's seam are done.
#[inline(always)]
pub(super) fn vehicle_zero(
    [v, h, dv, leader_len]: [&[f64]; 4],
    watch: Option<&mut Watch<'_>>,
    hist: Option<&mut History>,
) {
    if let Some(w) = watch {
        w.add(0, [v[0], h[0], dv[0], leader_len[0]]);
    }
    if let Some(hist) = hist {
        let slot = hist.next_slot();
        hist.write(slot, 0, h[0], v[0], dv[0]);
        hist.advance();
    }
}

/// Vehicle 0's new headway: behind the last vehicle across the ring's seam,
/// or none on a straight road.
#[inline(always)]
pub(super) fn close_ring(
    topology: &Topology,
    [x, v, h, dv]: [&mut [f64]; 4],
    (leader_len, in_collision, collisions): (&[f64], &mut [bool], &mut Vec<Collision>),
    t_new: f64,
) {
    let n = x.len();
    match topology {
        Topology::Ring { length } => {
            h[0] = x[n - 1] + *length - x[0];
            dv[0] = v[n - 1] - v[0];
            check_collision(
                leader_len[0],
                &mut in_collision[0],
                collisions,
                n,
                0,
                h[0],
                t_new,
            );
        }
        Topology::Straight { .. } => {
            h[0] = f64::INFINITY;
            dv[0] = 0.0;
        }
    }
}
