//! `cavsim calibrate --plots`: the search, one pair's headway and the
//! F_mix histogram (docs/calibrate.md, "Plots").

use crate::calibrate::objective::Objective;
use crate::calibrate::{PairOutcome, Settings};
use crate::data::PairTrace;
use crate::report::plot::{self, Series};
use crate::sim::local::step_radius;
use std::path::Path;

fn safe(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// What the linear checks say of a fit at the pair's mean headway: whether
/// its delay is inside its delay margin, whether it damps long waves, and
/// its growth factor per step as the calibration steps it (below 1: it
/// settles; `sim::local`). A driver the headway plot can show without
/// misleading passes all three.
pub struct Verdict {
    pub within: bool,
    pub damps: bool,
    pub radius: f64,
}

impl Verdict {
    pub fn of(e: &crate::inventory::InventoryEntry, dt: f64, s: &Settings) -> Verdict {
        Verdict {
            within: e.tau < e.gains.delay_margin(),
            damps: !e.gains.long_wave_unstable(),
            radius: step_radius(e.gains, e.tau, dt, s.rule),
        }
    }

    fn sound(&self) -> bool {
        self.within && self.damps && self.radius < 1.0
    }

    /// The legend's note: empty for a sound fit.
    fn note(&self, e: &crate::inventory::InventoryEntry, dt: f64) -> String {
        if !self.within {
            return format!(
                "; tau {:.2} s beyond its delay margin {:.2} s: locally unstable",
                e.tau,
                e.gains.delay_margin()
            );
        }
        let mut note = String::new();
        if self.radius >= 1.0 {
            note += &format!(
                "; unstable at the {dt} s step (x{:.3} a step), though within its delay margin",
                self.radius
            );
        }
        if !self.damps {
            note += "; amplifies long waves";
        }
        note
    }
}

/// Each fit's [`Verdict`] on its pair.
pub fn verdicts(all: &[PairOutcome], pairs: &[PairTrace], s: &Settings) -> Vec<Verdict> {
    all.iter()
        .zip(pairs)
        .map(|(o, p)| Verdict::of(&o.entry, p.dt, s))
        .collect()
}

/// The pair plotted without `--pair`, given each fit's verdict `v`: the
/// first whose fit is sound, else the first within its delay margin, else
/// the first; says which and why.
pub fn plotted_by_default(all: &[PairOutcome], v: &[Verdict]) -> usize {
    let first = |f: &dyn Fn(&Verdict) -> bool| v.iter().position(f);
    let (k, why) = match (first(&|v| v.sound()), first(&|v| v.within)) {
        (Some(k), _) => (
            k,
            "the first fit within its delay margin, stable at the simulation step and damping long waves",
        ),
        (None, Some(k)) => (
            k,
            "the first fit within its delay margin (none is also stable at the step and damps long waves)",
        ),
        (None, None) => (
            0,
            "the first pair: no fit keeps its delay within its delay margin",
        ),
    };
    eprintln!(
        "plots: pair {} ({why}; --pair picks another)",
        all[k].entry.pair_id
    );
    k
}

pub fn plots(
    dir: &Path,
    pair: &crate::data::PairTrace,
    one: &PairOutcome,
    all: &[PairOutcome],
    s: &Settings,
) -> anyhow::Result<()> {
    search_plot(dir, pair, one, s)?;
    headway_plot(dir, pair, one, s)?;
    f_mix_plot(dir, all, s)
}

/// The best F_mix and the population's mean by generation.
fn search_plot(
    dir: &Path,
    pair: &crate::data::PairTrace,
    one: &PairOutcome,
    s: &Settings,
) -> anyhow::Result<()> {
    let id = safe(&pair.pair_id);
    let e = &one.entry;
    let gen = |f: fn(&(f64, f64)) -> f64| -> Vec<(f64, f64)> {
        one.history
            .iter()
            .enumerate()
            .map(|(g, h)| (g as f64, f(h)))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    plot::lines_scaled(
        &dir.join(format!("ga_{id}.svg")),
        &format!(
            "{} search, pair {} ({})",
            s.optimizer.name().to_uppercase(),
            pair.pair_id,
            e.params.name()
        ),
        "generation",
        "mixed headway error F_mix (-)",
        &[
            Series::new("best", gen(|h| h.0)),
            Series::new("population mean (collision-free individuals)", gen(|h| h.1)),
        ],
        true,
    )?;
    Ok(())
}

/// Measured against simulated headway, the fit's verdict in the legend.
fn headway_plot(
    dir: &Path,
    pair: &crate::data::PairTrace,
    one: &PairOutcome,
    s: &Settings,
) -> anyhow::Result<()> {
    let (id, e) = (safe(&pair.pair_id), &one.entry);
    let n = pair.len();
    let n_cal = e.calibration_frames.unwrap_or(n);
    let t = |k: usize| pair.t[k] - pair.t[0];
    let measured: Vec<(f64, f64)> = (0..n).map(|k| (t(k), pair.headway(k))).collect();
    let seg = |a: usize, b: usize| -> Vec<(f64, f64)> {
        Objective::new(pair, a, b, s.rule)
            .simulate(&e.params, e.tau)
            .into_iter()
            .enumerate()
            .map(|(k, h)| (t(a + k), h))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    let verdict = Verdict::of(e, pair.dt, s).note(e, pair.dt);
    let mut series = vec![
        Series::new("measured", measured),
        Series::new(
            format!("simulated (F_mix {:.3}{verdict})", e.f_mix),
            seg(0, n_cal),
        ),
    ];
    if n_cal < n {
        series.push(Series::new(
            format!(
                "validation, from the measured state (F_mix {:.3})",
                e.f_mix_validation.unwrap_or(f64::NAN)
            ),
            seg(n_cal, n),
        ));
    }
    plot::lines(
        &dir.join(format!("headway_{id}.svg")),
        &format!(
            "Headway, pair {} ({}, tau {:.2} s)",
            pair.pair_id,
            e.params.name(),
            e.tau
        ),
        "time t (s)",
        "headway h, front to front (m)",
        &series,
    )?;
    Ok(())
}

/// F_mix over every pair, calibration and validation.
fn f_mix_plot(dir: &Path, all: &[PairOutcome], s: &Settings) -> anyhow::Result<()> {
    let f: Vec<f64> = all
        .iter()
        .map(|o| o.entry.f_mix)
        .filter(|f| *f < 1e3)
        .collect();
    let v: Vec<f64> = all
        .iter()
        .filter_map(|o| o.entry.f_mix_validation)
        .filter(|f| *f < 1e3)
        .collect();
    let hi = f.iter().chain(&v).fold(0.0f64, |a, b| a.max(*b)).max(1e-3) * 1.05;
    let mut samples: Vec<(&str, &[f64])> = vec![("calibration", &f)];
    if !v.is_empty() {
        samples.push(("validation", &v));
    }
    plot::histogram(
        &dir.join("f_mix.svg"),
        &format!("F_mix over {} pairs ({})", all.len(), s.space.model.name()),
        "mixed headway error F_mix (-)",
        &samples,
        (0.0, hi),
        30,
        false,
    )?;
    Ok(())
}
