//! Fits with their uncertainty: independent seeded restarts of one pair's
//! search, and the ensemble of the fits that score within a stated
//! tolerance of the best (docs/calibrate.md, "Restarts and ensembles").

use crate::inventory::Member;
use crate::model::Model;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random stream of restart `r` of pair `index`: restart 0 is
/// [`super::pair_rng`], so one restart reproduces a run without restarts;
/// the others shift the seed by a large odd constant, which keeps every
/// (seed, pair, restart) stream distinct and independent of thread count.
pub fn restart_rng(seed: u64, index: usize, r: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed.wrapping_add((r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)),
    );
    rng.set_stream(index as u64);
    rng
}

/// A finished restart: its law, delay, objective value and `F_mix`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub law: Model,
    pub tau: f64,
    pub objective: f64,
    pub f_mix: f64,
}

/// The best restart (lowest objective; ties: the earliest).
pub fn best(fits: &[Fit]) -> usize {
    (0..fits.len())
        .min_by(|&a, &b| {
            fits[a]
                .objective
                .total_cmp(&fits[b].objective)
                .then(a.cmp(&b))
        })
        .unwrap_or(0)
}

/// The restarts whose objective is within `tolerance` (relative) of the
/// best's, in restart order, judged at headway `h`.
pub fn members(fits: &[Fit], tolerance: f64, h: f64, leader_length: f64) -> Vec<Member> {
    let limit = fits[best(fits)].objective * (1.0 + tolerance);
    fits.iter()
        .enumerate()
        .filter(|(_, f)| f.objective <= limit)
        .map(|(restart, f)| {
            let g = f.law.gains_at_headway(h, leader_length);
            Member {
                restart,
                params: f.law,
                tau: f.tau,
                objective: f.objective,
                f_mix: f.f_mix,
                long_wave_unstable: g.long_wave_unstable(),
                within_delay_margin: f.tau < g.delay_margin(),
            }
        })
        .collect()
}

/// Share of `members` whose linearisation amplifies long waves.
pub fn unstable_share(members: &[Member]) -> f64 {
    members.iter().filter(|m| m.long_wave_unstable).count() as f64 / members.len().max(1) as f64
}
