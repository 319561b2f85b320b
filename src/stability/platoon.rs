//! Platoon measures (docs/model.md "Platoon measures", Eq. 35-40).
//!
//! For a CAV followed by humans `1..N` in a fixed order, let
//! `H_n(w) = sum_{i<=n} ln|T_i(jw)|` (`H_0 = 0`). At one frequency:
//!
//! - `n_stable(w)` is the number of humans `n` such that every prefix
//!   `m <= n` keeps `ln|T_A| + H_m <= 0`: counting stops at the first human
//!   whose amplitude exceeds the head's (Eq. 36-37 read as "the first `n`
//!   whose next vehicle breaks the bound"). Humans further back that fall
//!   under the bound again (when some humans damp at `w`) are not counted:
//!   the CAV protects an unbroken group right behind it.
//! - `n_s/e(w)` likewise with `ln|1 - T_A| + H_m <= ln(eta)`.
//!
//! With `R_n = max_{m<=n} H_m`, both are "the largest `n` with `R_n <= c`"
//! for a threshold `c` that depends on the CAV only; `R` is non-decreasing
//! in `n`, so one comparison per frequency says whether the count is below
//! the running minimum, and stepping down from it finds the new one. `n* = min over the grid of n(w)`. When a
//! sequence never breaks the bound the count is `N`, the sequence length
//! (a lower bound on the true number).

use super::humans::Human;
use super::tf::{hdv_log_abs, CavGains, Hearing};
use super::w0_exact;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Which band of frequencies the minimum runs over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Band {
    /// `(0, max_i w0_i]`: every frequency at which some human amplifies.
    /// Above it every factor is `<= 1` and nothing can break a bound, so this
    /// is "every `w > 0`".
    Union,
    /// `(0, min_i w0_i]` (Eq. 30): only where every human amplifies.
    Eq30,
}

/// The frequencies of the analysis: `w_k = top (k / M)^2`, `k = 1..M`,
/// denser at low frequency where the counts converge to their `w -> 0`
/// limit (every factor tends to 1 there and the ratio of their `w^2`
/// coefficients decides).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FreqGrid {
    pub top: f64,
    pub points: Vec<f64>,
}

impl FreqGrid {
    pub fn new(top: f64, m: usize) -> FreqGrid {
        let points = if top > 0.0 {
            (1..=m)
                .map(|k| top * (k as f64 / m as f64).powi(2))
                .collect()
        } else {
            Vec::new()
        };
        FreqGrid { top, points }
    }

    /// [`FreqGrid::new`] plus the frequency of every pool human's peak
    /// `|T_i|` inside the band. A driver near its delay margin has a narrow
    /// resonance that a fixed grid can step over; on its own it can break a
    /// bound there.
    pub fn for_pool(pool: &[Human], band: Band, m: usize) -> FreqGrid {
        let mut g = FreqGrid::new(FreqGrid::band_top(pool, band), m);
        if g.top > 0.0 {
            for h in pool {
                if let Some(w) = peak_frequency(h) {
                    if w > 0.0 && w <= g.top {
                        g.points.push(w);
                    }
                }
            }
            g.points.sort_by(f64::total_cmp);
            g.points.dedup();
        }
        g
    }

    /// The band edge of `pool` for `band` (exact critical frequencies).
    pub fn band_top(pool: &[Human], band: Band) -> f64 {
        let w0 = pool.iter().map(|h| w0_exact(h.gains, h.tau));
        match band {
            Band::Union => w0.fold(0.0, f64::max),
            Band::Eq30 => w0.fold(f64::INFINITY, f64::min),
        }
    }
}

/// Where `|T_i(jw)|` of one human is largest, if it exceeds 1: a scan of
/// 4000 points up to the bound above which `|T_i| < 1`, then golden-section
/// refinement between the neighbours of the best point.
pub fn peak_frequency(h: &Human) -> Option<f64> {
    let top = super::critical::excess_upper_bound(h.gains);
    if !(top > 0.0 && top.is_finite()) {
        return None;
    }
    let f = |w: f64| hdv_log_abs(h.gains, h.tau, w);
    let n = 4000;
    let step = top / n as f64;
    let (mut best, mut bw) = (f64::NEG_INFINITY, 0.0);
    for i in 1..=n {
        let w = i as f64 * step;
        let v = f(w);
        if v > best {
            best = v;
            bw = w;
        }
    }
    if best <= 0.0 {
        return None;
    }
    let (mut a, mut b) = ((bw - step).max(0.0), bw + step);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..60 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) > f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    Some(0.5 * (a + b))
}

/// `ln|T_i(jw_k)|` of every human of a pool at every grid frequency,
/// computed once and shared by all sequences drawn from the pool.
pub struct PoolTable {
    pub grid: FreqGrid,
    /// `[k * pool_len + e]`
    log_t: Vec<f64>,
    pool_len: usize,
}

impl PoolTable {
    pub fn new(pool: &[Human], grid: FreqGrid) -> PoolTable {
        let e = pool.len();
        let mut log_t = Vec::with_capacity(grid.points.len() * e);
        for &w in &grid.points {
            for h in pool {
                log_t.push(hdv_log_abs(h.gains, h.tau, w));
            }
        }
        PoolTable {
            grid,
            log_t,
            pool_len: e,
        }
    }

    pub fn log_t(&self, k: usize, entry: usize) -> f64 {
        self.log_t[k * self.pool_len + entry]
    }
}

/// The running maxima `R_n(w_k)` of one ordered sequence, in the log
/// domain (for fractional counts) and as `exp(2 R)` (so that the inner loop
/// compares squared moduli without a logarithm).
pub struct PlatoonTable {
    pub n: usize,
    pub w: Vec<f64>,
    /// `[m * W + k]` for count `m = 0..=n` and frequency `k < W`: count-major,
    /// so that the inner loop's test of one count over all frequencies
    /// reads contiguous memory (many sequences stay cache friendly).
    r_log: Vec<f64>,
    r_sq: Vec<f64>,
}

/// The counts of one CAV in front of one sequence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Measures {
    pub n_stable: usize,
    pub n_se: usize,
    /// Continuous versions: `n + (c - R_n) / (R_{n+1} - R_n)` at the worst
    /// frequency (used to rank gains with equal integer counts and for the
    /// local refinement); `N` when saturated.
    pub n_stable_frac: f64,
    pub n_se_frac: f64,
    /// Frequencies (rad/s) where the minima are attained (0 if saturated).
    pub w_stable: f64,
    pub w_se: f64,
}

impl PlatoonTable {
    pub fn new(table: &PoolTable, seq: &[usize]) -> PlatoonTable {
        let n = seq.len();
        let m = table.grid.points.len();
        let mut r_log = vec![0.0; m * (n + 1)];
        for k in 0..m {
            let (mut h, mut r) = (0.0, 0.0f64);
            for (j, &e) in seq.iter().enumerate() {
                h += table.log_t(k, e);
                r = r.max(h);
                r_log[(j + 1) * m + k] = r;
            }
        }
        let r_sq = r_log.iter().map(|r| (2.0 * r).exp()).collect();
        PlatoonTable {
            n,
            w: table.grid.points.clone(),
            r_log,
            r_sq,
        }
    }

    /// The count at frequency index `k` for the squared-modulus test
    /// `exp(2 R_m) * num <= den * scale_sq` (`scale_sq = exp(2 log_scale)`),
    /// known to be at most `upto`, and its fractional value. The count is
    /// found by stepping down from `upto`: the running minimum only falls,
    /// so over a whole frequency loop these steps total at most `N`.
    /// `c` caches the bound `log_scale + ln(den / num) / 2` (NaN: not yet
    /// computed), which depends on the CAV only and so serves every sequence.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn count(
        &self,
        k: usize,
        num: f64,
        den: f64,
        scale_sq: f64,
        log_scale: f64,
        upto: usize,
        c: &mut f64,
    ) -> (usize, f64) {
        let wn = self.w.len();
        let mut cnt = upto.min(self.n);
        while cnt > 0 && self.r_sq[cnt * wn + k] * num > den * scale_sq {
            cnt -= 1;
        }
        if cnt == self.n {
            return (cnt, self.n as f64);
        }
        if c.is_nan() {
            *c = log_scale + 0.5 * fast_ln(den / num);
        }
        let c = *c;
        let (lo, hi) = (self.r_log[cnt * wn + k], self.r_log[(cnt + 1) * wn + k]);
        let frac = if cnt == 0 && c < lo {
            c // the CAV alone breaks the bound: how far, in log units
        } else if hi > lo {
            cnt as f64 + ((c - lo) / (hi - lo)).clamp(0.0, 1.0)
        } else {
            cnt as f64
        };
        (cnt, frac)
    }

    /// `n*_stable` and `n*_s/e` of `cav` (any gains, Eq. 33 or not).
    pub fn measures(&self, cav: &CavGains, eta: f64) -> Measures {
        self.measures_with(&mut CavRow::new(cav, &self.w, eta))
    }

    /// The same with the CAV's `v*` heard as `hearing` says.
    pub fn measures_heard(&self, cav: &CavGains, eta: f64, hearing: &Hearing) -> Measures {
        let f = hearing_row(hearing, &self.w);
        self.measures_with(&mut CavRow::heard(cav, &self.w, eta, &f))
    }

    /// The same from a CAV's precomputed row on this table's frequencies
    /// (shared between the sequences evaluated for one gain triple).
    pub fn measures_with(&self, row: &mut CavRow) -> Measures {
        let n = self.n;
        assert_eq!(row.a.len(), self.w.len(), "CavRow built on another grid");
        let mut out = Measures {
            n_stable: n,
            n_se: n,
            n_stable_frac: n as f64,
            n_se_frac: n as f64,
            w_stable: 0.0,
            w_se: 0.0,
        };
        let (eta2, log_eta) = (row.eta2, row.log_eta);
        let wn = self.w.len();
        let r = |m: usize, k: usize| self.r_sq[m * wn + k];
        for (k, &w) in self.w.iter().enumerate() {
            let (a, b, d) = (row.a[k], row.b[k], row.d[k]);
            // fast path: this frequency leaves both minima unchanged when
            // the member after the current minimum already passes
            let s_more = out.n_stable < n && r(out.n_stable + 1, k) * a <= d;
            let s_full = out.n_stable == n && r(n, k) * a <= d;
            if !(s_more || s_full) {
                let (c, f) = self.count(k, a, d, 1.0, 0.0, out.n_stable, &mut row.c_stable[k]);
                if c < out.n_stable || (c == out.n_stable && f < out.n_stable_frac) {
                    out.n_stable = c;
                    out.n_stable_frac = f;
                    out.w_stable = w;
                }
            }
            let e_more = out.n_se < n && r(out.n_se + 1, k) * b <= d * eta2;
            let e_full = out.n_se == n && r(n, k) * b <= d * eta2;
            if !(e_more || e_full) {
                let (c, f) = self.count(k, b, d, eta2, log_eta, out.n_se, &mut row.c_se[k]);
                if c < out.n_se || (c == out.n_se && f < out.n_se_frac) {
                    out.n_se = c;
                    out.n_se_frac = f;
                    out.w_se = w;
                }
            }
        }
        out
    }
}

/// One CAV on one frequency grid: the squared moduli behind `|T_A|` and
/// `|1 - T_A|`, and lazily their log bounds. Built once per gain triple and
/// reused for every drawn sequence.
pub struct CavRow {
    a: Vec<f64>,
    b: Vec<f64>,
    d: Vec<f64>,
    c_stable: Vec<f64>,
    c_se: Vec<f64>,
    eta2: f64,
    log_eta: f64,
}

impl CavRow {
    pub fn new(cav: &CavGains, w: &[f64], eta: f64) -> CavRow {
        CavRow::heard(cav, w, eta, &[])
    }

    /// [`CavRow::new`] with the CAV's `v*` heard through `f` ([`CavRow::fill_heard`]).
    pub fn heard(cav: &CavGains, w: &[f64], eta: f64, f: &[Complex64]) -> CavRow {
        let mut row = CavRow {
            a: Vec::new(),
            b: Vec::new(),
            d: Vec::new(),
            c_stable: Vec::new(),
            c_se: Vec::new(),
            eta2: 0.0,
            log_eta: 0.0,
        };
        row.fill_heard(cav, w, eta, f);
        row
    }

    /// Refill for another CAV, reusing the buffers (the search calls this
    /// once per gain triple).
    pub fn fill(&mut self, cav: &CavGains, w: &[f64], eta: f64) {
        self.fill_heard(cav, w, eta, &[]);
    }

    /// [`CavRow::fill`] with the CAV's `v*` heard through `f[k] = F(jw_k)`
    /// ([`hearing_row`]); empty for a constant `v*` (Eq. 26 as it was).
    pub fn fill_heard(&mut self, cav: &CavGains, w: &[f64], eta: f64, f: &[Complex64]) {
        for v in [
            &mut self.a,
            &mut self.b,
            &mut self.d,
            &mut self.c_stable,
            &mut self.c_se,
        ] {
            v.clear();
        }
        for (k, &x) in w.iter().enumerate() {
            let (p, q, r) = match f.get(k) {
                Some(&fk) => cav.mag2_parts_heard(x, fk),
                None => cav.mag2_parts(x),
            };
            self.a.push(p);
            self.b.push(q);
            self.d.push(r);
        }
        self.c_stable.resize(w.len(), f64::NAN);
        self.c_se.resize(w.len(), f64::NAN);
        self.eta2 = eta * eta;
        self.log_eta = eta.ln();
    }
}

/// `F(jw)` of `hearing` at every `w` (empty for a constant `v*`), computed
/// once per grid: it does not depend on the gains.
pub fn hearing_row(hearing: &Hearing, w: &[f64]) -> Vec<Complex64> {
    w.iter().filter_map(|&x| hearing.f(x)).collect()
}

/// `ln x` for finite `x > 0` to about 1e-9 absolute, several times faster
/// than libm's: it only ranks fractional counts (ties between gains with
/// the same integer counts), where it runs at nearly every frequency.
#[inline(always)]
pub fn fast_ln(x: f64) -> f64 {
    if !(x > 0.0 && x < f64::INFINITY) || x < f64::MIN_POSITIVE {
        return x.ln();
    }
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    // mantissa in [1, 2), moved to [sqrt(1/2), sqrt(2)) so that |z| <= 0.172
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let z = (m - 1.0) / (m + 1.0);
    let z2 = z * z;
    // ln m = 2 atanh z = 2 (z + z^3/3 + ... + z^11/11)
    let p = 1.0 + z2 * (1.0 / 3.0 + z2 * (0.2 + z2 * (1.0 / 7.0 + z2 * (1.0 / 9.0 + z2 / 11.0))));
    e as f64 * std::f64::consts::LN_2 + 2.0 * z * p
}

/// `n_stable(w)` and `n_s/e(w)` at one frequency, directly from the
/// definition in `O(N)` logarithms: the reference the fast path is tested
/// against, and what the time-domain comparison predicts.
pub fn counts_at(
    humans: &[&Human],
    cav: &CavGains,
    eta: f64,
    w: f64,
    hearing: &Hearing,
) -> (usize, usize) {
    let first_break = |start: f64, bound: f64| {
        if start > bound {
            return 0;
        }
        let mut s = start;
        for (i, h) in humans.iter().enumerate() {
            s += hdv_log_abs(h.gains, h.tau, w);
            if s > bound {
                return i;
            }
        }
        humans.len()
    };
    let (la, lb) = match hearing.f(w) {
        None => (cav.log_abs(w), cav.log_abs_one_minus(w)),
        Some(f) => {
            let t = cav.t_heard(w, f);
            (t.norm().ln(), (1.0 - t).norm().ln())
        }
    };
    (first_break(la, 0.0), first_break(lb, eta.ln()))
}

#[cfg(test)]
mod tests {
    use super::fast_ln;

    #[test]
    fn fast_ln_matches_libm() {
        let mut x = 1e-12;
        while x < 1e12 {
            assert!((fast_ln(x) - x.ln()).abs() < 1e-9, "{x}");
            x *= 1.0137;
        }
        assert_eq!(fast_ln(f64::INFINITY), f64::INFINITY);
        assert_eq!(fast_ln(0.0), f64::NEG_INFINITY);
    }
}
