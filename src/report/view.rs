//! `cavsim view RUN_DIR`: one self-contained `view.html` that animates a
//! run (the ring as a circle, a platoon as a line, vehicles coloured by
//! speed, CAVs marked) beside its time-space diagram, from the run's
//! `summary.json` and `trajectories.csv`. No network: the page, its script
//! and the data are one file (docs/view.md).

use anyhow::{bail, Context};
use base64::Engine;
use std::path::Path;

/// The page; `/*CAVSIM_DATA*/null` is replaced by the run's data.
const TEMPLATE: &str = include_str!("view.html");

/// At most this many samples (vehicles x frames) are embedded: about 3
/// bytes each, so that a 1,000-car ring stays a few MB and every frame
/// draws in well under a display refresh.
pub const MAX_SAMPLES: usize = 3_000_000;

/// The run as the page reads it: per frame, each vehicle's position as a
/// 16-bit fraction of the road shown and its speed as an 8-bit fraction
/// of the top speed.
#[derive(serde::Serialize)]
struct ViewData {
    name: String,
    road: String,
    /// Ring length, or the span of positions of a straight road (m).
    length: f64,
    x0: f64,
    vehicles: usize,
    cav: Vec<bool>,
    vmax: f64,
    t: Vec<f64>,
    /// base64 of `frames x vehicles` little-endian u16.
    x: String,
    /// base64 of `frames x vehicles` u8.
    v: String,
    /// The recorded sampling interval, and the one embedded (s).
    interval: f64,
    stride: usize,
    summary: serde_json::Value,
}

struct Rows {
    t: Vec<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
    cav: Vec<bool>,
}

/// Read `trajectories.csv` of `n` vehicles, whole frames in time order.
fn read_rows(path: &Path, n: usize) -> anyhow::Result<Rows> {
    let mut rdr = csv::Reader::from_path(path).with_context(|| {
        format!(
            "cannot read {} (run with output.trajectories = true)",
            path.display()
        )
    })?;
    let (mut r, mut line) = (
        Rows {
            t: vec![],
            x: vec![],
            v: vec![],
            cav: vec![false; n],
        },
        1,
    );
    for rec in rdr.records() {
        line += 1;
        let rec = rec.with_context(|| format!("{}:{line}", path.display()))?;
        let num = |k: usize| -> anyhow::Result<f64> {
            rec.get(k)
                .and_then(|s| s.parse::<f64>().ok())
                .with_context(|| {
                    format!(
                        "{}:{line}: column {} is not a number",
                        path.display(),
                        k + 1
                    )
                })
        };
        let id = num(1)? as usize;
        if id != r.x.len() % n {
            bail!(
                "{}:{line}: expected vehicle {} (whole frames in id order)",
                path.display(),
                r.x.len() % n
            );
        }
        if id == 0 {
            r.t.push(num(0)?);
        }
        r.cav[id] = rec.get(2) == Some("cav");
        r.x.push(num(3)?);
        r.v.push(num(4)?);
    }
    if r.t.is_empty() || r.x.len() != r.t.len() * n {
        bail!("{}: no whole frame of {n} vehicles", path.display());
    }
    Ok(r)
}

fn encode(rows: &Rows, n: usize, stride: usize, x0: f64, span: f64, vmax: f64) -> (String, String) {
    let frames: Vec<usize> = (0..rows.t.len()).step_by(stride).collect();
    let mut xs = Vec::with_capacity(frames.len() * n * 2);
    let mut vs = Vec::with_capacity(frames.len() * n);
    for &f in &frames {
        for i in 0..n {
            let k = f * n + i;
            let q = ((rows.x[k] - x0) / span).rem_euclid(1.0);
            xs.extend_from_slice(&((q * 65535.0).round() as u16).to_le_bytes());
            vs.push(((rows.v[k] / vmax).clamp(0.0, 1.0) * 255.0).round() as u8);
        }
    }
    let b = base64::engine::general_purpose::STANDARD;
    (b.encode(xs), b.encode(vs))
}

/// Write the page `out` for the run in `dir`; returns the frames embedded.
pub fn write_view(dir: &Path, out: &Path) -> anyhow::Result<usize> {
    let sp = dir.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&sp).with_context(|| format!("cannot read {}", sp.display()))?,
    )
    .with_context(|| format!("{}: not JSON", sp.display()))?;
    let n = summary["vehicles"]
        .as_u64()
        .filter(|&n| n > 0)
        .with_context(|| format!("{}: no `vehicles`", sp.display()))? as usize;
    let road = &summary["road"];
    let Some(kind) = road["type"].as_str() else {
        bail!(
            "{}: no `road` (written by an older cavsim): run the scenario again",
            sp.display()
        );
    };
    let rows = read_rows(&dir.join("trajectories.csv"), n)?;
    let (x0, span) = match road["length"].as_f64() {
        Some(l) if kind == "ring" => (0.0, l),
        _ => {
            let lo = rows.x.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = rows.x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (lo, (hi - lo).max(1.0) * 1.000_001)
        }
    };
    let vmax = rows.v.iter().copied().fold(0.0, f64::max).max(0.1);
    let stride = (rows.t.len() * n).div_ceil(MAX_SAMPLES).max(1);
    let (x, v) = encode(&rows, n, stride, x0, span, vmax);
    let t: Vec<f64> = rows.t.iter().copied().step_by(stride).collect();
    let frames = t.len();
    let data = ViewData {
        name: summary["scenario"].as_str().unwrap_or("run").to_string(),
        road: kind.to_string(),
        length: span,
        x0,
        vehicles: n,
        cav: rows.cav,
        vmax,
        interval: if rows.t.len() > 1 {
            rows.t[1] - rows.t[0]
        } else {
            0.0
        },
        stride,
        t,
        x,
        v,
        summary,
    };
    let json = serde_json::to_string(&data)?.replace("</", "<\\/");
    let page = TEMPLATE.replacen("/*CAVSIM_DATA*/null", &json, 1);
    super::write_atomic(out, page.as_bytes())?;
    Ok(frames)
}
