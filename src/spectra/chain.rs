//! Platoons recorded as chains of pairs: pair B continues pair A when B's
//! leader is A's follower, in the same period and lane, and their records
//! overlap (docs/spectra.md, "Chains"). A chain's vehicles are compared on
//! the window that all its pairs share.

use crate::data::PairTrace;
use serde::{Deserialize, Serialize};

/// A chain of pairs, head first, on a common window of frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chain {
    /// Indices of the pairs in the input, head pair first.
    pub pairs: Vec<usize>,
    /// First frame of the common window (frames of the period).
    pub first_frame: i64,
    pub frames: usize,
}

/// The frames `[start, end)` a pair covers.
fn span(p: &PairTrace) -> (i64, i64) {
    (p.first_frame, p.first_frame + p.len() as i64)
}

fn continues(a: &PairTrace, b: &PairTrace) -> bool {
    b.leader_id == a.follower_id && b.period == a.period && b.lane == a.lane
}

fn overlap(w: (i64, i64), b: &PairTrace) -> (i64, i64) {
    let s = span(b);
    (w.0.max(s.0), w.1.min(s.1))
}

/// Chains of at least two pairs whose common window holds `min_frames`
/// frames. Each pair joins at most one chain; a chain grows from a pair no
/// other pair leads into, by the continuation that keeps the longest
/// window (ties: the earlier pair in the input).
pub fn find_chains(pairs: &[PairTrace], min_frames: usize) -> Vec<Chain> {
    let min = min_frames as i64;
    let n = pairs.len();
    let next: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && continues(&pairs[i], &pairs[j]))
                .filter(|&j| {
                    let w = overlap(span(&pairs[i]), &pairs[j]);
                    w.1 - w.0 >= min
                })
                .collect()
        })
        .collect();
    let mut led = vec![false; n];
    for js in &next {
        for &j in js {
            led[j] = true;
        }
    }
    let mut used = vec![false; n];
    let mut out = Vec::new();
    // heads first: pairs nothing leads into; then what is left
    for pass in [false, true] {
        for i in 0..n {
            if used[i] || (led[i] && !pass) {
                continue;
            }
            let c = grow(i, pairs, &next, &used, min);
            if c.pairs.len() >= 2 {
                for &p in &c.pairs {
                    used[p] = true;
                }
                out.push(c);
            }
        }
    }
    out
}

fn grow(head: usize, pairs: &[PairTrace], next: &[Vec<usize>], used: &[bool], min: i64) -> Chain {
    let mut chain = vec![head];
    let mut w = span(&pairs[head]);
    loop {
        let last = chain[chain.len() - 1];
        let best = next[last]
            .iter()
            .filter(|&&j| !used[j] && !chain.contains(&j))
            .map(|&j| (j, overlap(w, &pairs[j])))
            .filter(|(_, o)| o.1 - o.0 >= min)
            .max_by_key(|&(j, o)| (o.1 - o.0, std::cmp::Reverse(j)));
        match best {
            Some((j, o)) => {
                chain.push(j);
                w = o;
            }
            None => break,
        }
    }
    Chain {
        pairs: chain,
        first_frame: w.0,
        frames: (w.1 - w.0).max(0) as usize,
    }
}

/// The speeds of a chain's vehicles on its window, head first: the head
/// pair's leader, then each pair's follower.
pub fn speeds<'a>(pairs: &'a [PairTrace], c: &Chain) -> Vec<&'a [f64]> {
    let cut = |p: &'a PairTrace, v: &'a [f64]| {
        let s = (c.first_frame - p.first_frame) as usize;
        &v[s..s + c.frames]
    };
    let head = &pairs[c.pairs[0]];
    let mut out = vec![cut(head, &head.v_leader)];
    out.extend(
        c.pairs
            .iter()
            .map(|&i| cut(&pairs[i], &pairs[i].v_follower)),
    );
    out
}

/// The vehicle ids of a chain, head first.
pub fn vehicles(pairs: &[PairTrace], c: &Chain) -> Vec<i64> {
    let mut v = vec![pairs[c.pairs[0]].leader_id];
    v.extend(c.pairs.iter().map(|&i| pairs[i].follower_id));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(leader: i64, follower: i64, first: i64, n: usize, lane: i64) -> PairTrace {
        let t: Vec<f64> = (0..n).map(|k| (first + k as i64) as f64 * 0.1).collect();
        let v = |id: i64| {
            (0..n)
                .map(|k| id as f64 * 1000.0 + (first + k as i64) as f64)
                .collect()
        };
        PairTrace {
            pair_id: format!("f{follower}_l{leader}"),
            follower_id: follower,
            leader_id: leader,
            lane,
            period: "p".into(),
            first_frame: first,
            dt: 0.1,
            t,
            x_follower: vec![0.0; n],
            v_follower: v(follower),
            a_follower: vec![0.0; n],
            x_leader: vec![0.0; n],
            v_leader: v(leader),
            a_leader: vec![0.0; n],
            leader_length: 4.5,
        }
    }

    #[test]
    fn pairs_join_on_their_common_window() {
        // 1 -> 2 -> 3 -> 4, the last link too short; a pair in another lane
        let ps = vec![
            pair(2, 3, 150, 400, 1),
            pair(1, 2, 100, 400, 1),
            pair(3, 4, 480, 100, 1),
            pair(3, 9, 150, 400, 2),
        ];
        let cs = find_chains(&ps, 200);
        assert_eq!(cs.len(), 1);
        assert_eq!(cs[0].pairs, vec![1, 0]);
        assert_eq!((cs[0].first_frame, cs[0].frames), (150, 350));
        assert_eq!(vehicles(&ps, &cs[0]), vec![1, 2, 3]);
        // every vehicle's speed is read at the same frames: v = 1000 id + frame
        for (id, v) in [1.0, 2.0, 3.0].iter().zip(speeds(&ps, &cs[0])) {
            assert_eq!(v.len(), 350);
            assert_eq!(v[0], id * 1000.0 + 150.0);
            assert_eq!(v[349], id * 1000.0 + 499.0);
        }
        // with a shorter minimum the third link joins
        let cs = find_chains(&ps, 20);
        assert_eq!(cs[0].pairs, vec![1, 0, 2]);
        assert_eq!((cs[0].first_frame, cs[0].frames), (480, 20));
    }
}
