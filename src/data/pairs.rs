//! Smoothing of whole trajectories and leader-follower pair extraction from
//! NGSIM rows.

use super::ngsim::Trajectory;
use super::sema::Sema;
use super::PairTrace;
use std::collections::HashMap;

/// The trajectory with `Local_Y`, `v_Vel` and `v_Acc` replaced by their sEMA
/// smoothing of the positions; each run of consecutive frames is smoothed on
/// its own (a missing frame is a gap the kernel must not bridge).
pub fn smooth_trajectory(traj: &Trajectory, sema: &Sema, dt: f64) -> Trajectory {
    let mut out = traj.clone();
    for seg in traj.segments() {
        let x: Vec<f64> = traj.rows[seg.clone()].iter().map(|r| r.local_y).collect();
        let s = sema.smooth(&x, dt);
        for (k, row) in out.rows[seg].iter_mut().enumerate() {
            row.local_y = s.x[k];
            row.v = s.v[k];
            row.a = s.a[k];
        }
    }
    out
}

/// Accelerations differentiated from the raw positions (per run of
/// consecutive frames), in row order.
pub fn raw_accelerations(traj: &Trajectory, dt: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(traj.rows.len());
    for seg in traj.segments() {
        let x: Vec<f64> = traj.rows[seg].iter().map(|r| r.local_y).collect();
        out.extend(super::sema::differentiate(&x, dt).1);
    }
    out
}

/// Speeds differentiated from the raw positions, in row order.
pub fn raw_speeds(traj: &Trajectory, dt: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(traj.rows.len());
    for seg in traj.segments() {
        let x: Vec<f64> = traj.rows[seg].iter().map(|r| r.local_y).collect();
        out.extend(super::sema::differentiate(&x, dt).0);
    }
    out
}

/// A leader-follower run before conversion: follower, leader, lane and the
/// row indices in each trajectory.
struct Run {
    follower: usize,
    leader: usize,
    lane: i64,
    f_rows: Vec<usize>,
    l_rows: Vec<usize>,
}

/// All runs where the follower's `Preceding` is the leader and both are in
/// the same lane, over consecutive frames; a lane change, a change of
/// leader or a frame missing in either trajectory ends a run. Runs shorter
/// than `min_frames` are dropped. Positions, speeds and accelerations are
/// taken from the trajectories as given (smooth them first).
pub fn extract_pairs(trajs: &[Trajectory], min_frames: usize, dt: f64) -> Vec<PairTrace> {
    let by_id: HashMap<i64, usize> = trajs
        .iter()
        .enumerate()
        .map(|(i, t)| (t.vehicle, i))
        .collect();
    let mut out = Vec::new();
    for (fi, f) in trajs.iter().enumerate() {
        let mut run: Option<Run> = None;
        let mut prev_frame = i64::MIN;
        for (k, row) in f.rows.iter().enumerate() {
            let link = (row.preceding != 0)
                .then(|| by_id.get(&row.preceding))
                .flatten()
                .and_then(|&li| trajs[li].index_of(row.frame).map(|lk| (li, lk)))
                .filter(|&(li, lk)| trajs[li].rows[lk].lane == row.lane);
            let continues = match (&run, link) {
                (Some(r), Some((li, _))) => {
                    r.leader == li && r.lane == row.lane && row.frame == prev_frame + 1
                }
                _ => false,
            };
            if !continues {
                if let Some(r) = run.take() {
                    finish(trajs, r, min_frames, dt, &mut out);
                }
                if let Some((li, _)) = link {
                    run = Some(Run {
                        follower: fi,
                        leader: li,
                        lane: row.lane,
                        f_rows: Vec::new(),
                        l_rows: Vec::new(),
                    });
                }
            }
            if let (Some(r), Some((_, lk))) = (run.as_mut(), link) {
                r.f_rows.push(k);
                r.l_rows.push(lk);
            }
            prev_frame = row.frame;
        }
        if let Some(r) = run.take() {
            finish(trajs, r, min_frames, dt, &mut out);
        }
    }
    out
}

fn finish(trajs: &[Trajectory], r: Run, min_frames: usize, dt: f64, out: &mut Vec<PairTrace>) {
    if r.f_rows.len() < min_frames.max(1) {
        return;
    }
    let f = &trajs[r.follower];
    let l = &trajs[r.leader];
    let fr = |k: usize| &f.rows[r.f_rows[k]];
    let lr = |k: usize| &l.rows[r.l_rows[k]];
    let n = r.f_rows.len();
    let first_frame = fr(0).frame;
    out.push(PairTrace {
        pair_id: format!("f{}_l{}_{}", f.vehicle, l.vehicle, first_frame),
        follower_id: f.vehicle,
        leader_id: l.vehicle,
        lane: r.lane,
        period: String::new(),
        first_frame,
        dt,
        t: (0..n).map(|k| fr(k).frame as f64 * dt).collect(),
        x_follower: (0..n).map(|k| fr(k).local_y).collect(),
        v_follower: (0..n).map(|k| fr(k).v).collect(),
        a_follower: (0..n).map(|k| fr(k).a).collect(),
        x_leader: (0..n).map(|k| lr(k).local_y).collect(),
        v_leader: (0..n).map(|k| lr(k).v).collect(),
        a_leader: (0..n).map(|k| lr(k).a).collect(),
        leader_length: lr(0).length,
    });
}
