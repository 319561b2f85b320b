//! SVG plots with plotters, rendered to a string and written atomically.

use plotters::prelude::*;
use std::path::Path;

/// One named curve.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Optional band `(x, lo, hi)` drawn shaded under the curve.
    pub band: Vec<(f64, f64, f64)>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            points,
            band: Vec::new(),
        }
    }
}

pub fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// Map `t` in [0, 1] to a colour from dark red (slow) through yellow to
/// green and blue (fast): the usual time-space diagram colouring.
pub fn speed_color(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (0.0, (128.0, 0.0, 0.0)),
        (0.25, (230.0, 30.0, 20.0)),
        (0.5, (250.0, 210.0, 30.0)),
        (0.75, (60.0, 180.0, 75.0)),
        (1.0, (30.0, 80.0, 200.0)),
    ];
    for w in stops.windows(2) {
        let (t0, c0) = w[0];
        let (t1, c1) = w[1];
        if t <= t1 {
            let u = (t - t0) / (t1 - t0);
            let m = |a: f64, b: f64| (a + u * (b - a)) as u8;
            return RGBColor(m(c0.0, c1.0), m(c0.1, c1.1), m(c0.2, c1.2));
        }
    }
    RGBColor(30, 80, 200)
}

/// Values whose padded range is not a finite span of f64 (about 1e308 and
/// up): plotters' search for axis ticks never ends on such a range.
#[derive(Debug)]
struct Unplottable(f64);

impl std::fmt::Display for Unplottable {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a value of {:e} is beyond what a plot can show", self.0)
    }
}

impl std::error::Error for Unplottable {}

fn bounds(it: impl Iterator<Item = f64>) -> anyhow::Result<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in it.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return Ok((0.0, 1.0));
    }
    if hi - lo < 1e-12 {
        let d = lo.abs().max(1.0) * 0.05;
        return Ok((lo - d, hi + d));
    }
    let pad = 0.03 * (hi - lo);
    let (a, b) = (lo - pad, hi + pad);
    if !(a.is_finite() && b.is_finite() && (b - a).is_finite()) {
        let worst = if hi.abs() > lo.abs() { hi } else { lo };
        return Err(Unplottable(worst).into());
    }
    Ok((a, b))
}

fn err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("plotting failed: {e}")
}

/// The SVG text that `draw` writes.
fn render(draw: impl FnOnce(&mut String) -> anyhow::Result<()>) -> anyhow::Result<String> {
    let mut svg = String::new();
    draw(&mut svg)?;
    Ok(svg)
}

/// Write a drawn plot; a plot of values no axis can show is skipped with
/// a warning instead (the data files that hold them are written).
fn finish(path: &Path, drawn: anyhow::Result<String>) -> anyhow::Result<()> {
    match drawn {
        Ok(svg) => super::write_atomic(path, svg.as_bytes()),
        Err(e) if e.downcast_ref::<Unplottable>().is_some() => {
            eprintln!("warning: {} not drawn: {e}", path.display());
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// Curves against a common x axis.
pub fn lines(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) -> anyhow::Result<()> {
    lines_scaled(path, title, xlabel, ylabel, series, false)
}

/// Curves with an optional logarithmic y axis (values <= 0 are dropped).
pub fn lines_scaled(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    log_y: bool,
) -> anyhow::Result<()> {
    let drawn = render(|svg| {
        let root = SVGBackend::with_string(svg, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_lines(&root, title, xlabel, ylabel, series, log_y)?;
        root.present().map_err(err)?;
        Ok(())
    });
    finish(path, drawn)
}

/// Several charts stacked vertically over a common x quantity, each
/// `(title, ylabel, series)`.
pub fn panels(
    path: &Path,
    xlabel: &str,
    charts: &[(&str, &str, Vec<Series>)],
) -> anyhow::Result<()> {
    let drawn = render(|svg| {
        let h = 320 * charts.len().max(1) as u32;
        let root = SVGBackend::with_string(svg, (900, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        for (area, (title, ylabel, series)) in
            root.split_evenly((charts.len(), 1)).iter().zip(charts)
        {
            draw_lines(area, title, xlabel, ylabel, series, false)?;
        }
        root.present().map_err(err)?;
        Ok(())
    });
    finish(path, drawn)
}

fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    log_y: bool,
) -> anyhow::Result<()> {
    let all = || series.iter().flat_map(|s| s.points.iter().copied());
    let bands = || {
        series
            .iter()
            .flat_map(|s| s.band.iter().flat_map(|b| [b.1, b.2]))
    };
    let (x0, x1) = bounds(all().map(|p| p.0))?;
    let tr = |y: f64| if log_y { y.log10() } else { y };
    let (y0, y1) = bounds(
        all()
            .map(|p| p.1)
            .chain(bands())
            .filter(|y| !log_y || *y > 0.0)
            .map(tr),
    )?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let ylab = if log_y {
        format!("log10 {ylabel}")
    } else {
        ylabel.to_string()
    };
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylab)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (k, s) in series.iter().enumerate() {
        let c = palette(k);
        if !s.band.is_empty() {
            let mut poly: Vec<(f64, f64)> = s.band.iter().map(|b| (b.0, tr(b.2))).collect();
            poly.extend(s.band.iter().rev().map(|b| (b.0, tr(b.1))));
            chart
                .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.2))))
                .map_err(err)?;
        }
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.1.is_finite() && (!log_y || p.1 > 0.0))
            .map(|p| (p.0, tr(p.1)))
            .collect();
        let drawn = chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(err)?;
        if !s.name.is_empty() {
            drawn.label(s.name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    if series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Normalised histograms of several samples over common bins, as step
/// curves (so that raw and smoothed overlay in one plot).
pub fn histogram(
    path: &Path,
    title: &str,
    xlabel: &str,
    samples: &[(&str, &[f64])],
    range: (f64, f64),
    bins: usize,
    log_y: bool,
) -> anyhow::Result<()> {
    let (lo, hi) = range;
    let w = (hi - lo) / bins as f64;
    let series: Vec<Series> = samples
        .iter()
        .map(|(name, xs)| {
            let mut counts = vec![0.0; bins];
            let mut n = 0.0;
            for &x in xs.iter().filter(|x| x.is_finite()) {
                n += 1.0;
                let b = ((x - lo) / w).floor();
                if b >= 0.0 && (b as usize) < bins {
                    counts[b as usize] += 1.0;
                }
            }
            let mut pts = Vec::with_capacity(2 * bins);
            for (b, c) in counts.iter().enumerate() {
                let d = if n > 0.0 { c / (n * w) } else { 0.0 };
                pts.push((lo + b as f64 * w, d));
                pts.push((lo + (b + 1) as f64 * w, d));
            }
            Series::new(*name, pts)
        })
        .collect();
    lines_scaled(path, title, xlabel, "density", &series, log_y)
}

/// A heat map of `z[iy][ix]` over the grid `xs` by `ys`, with the colour
/// scale's range in the title.
pub fn heatmap(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    xs: &[f64],
    ys: &[f64],
    z: &[Vec<f64>],
) -> anyhow::Result<()> {
    let drawn = render(|svg| {
        let (zlo, zhi) = bounds(z.iter().flatten().copied())?;
        let root = SVGBackend::with_string(svg, (640, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
        let (dx, dy) = (step(xs), step(ys));
        let (x0, x1) = (xs[0] - dx / 2.0, xs[xs.len() - 1] + dx / 2.0);
        let (y0, y1) = (ys[0] - dy / 2.0, ys[ys.len() - 1] + dy / 2.0);
        let cap = format!("{title} (dark red {zlo:.3} .. blue {zhi:.3})");
        let mut chart = ChartBuilder::on(&root)
            .caption(cap, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .disable_mesh()
            .draw()
            .map_err(err)?;
        let span = (zhi - zlo).max(1e-12);
        let cells = ys.iter().enumerate().flat_map(|(iy, &y)| {
            xs.iter().enumerate().map(move |(ix, &x)| {
                let v = z[iy][ix];
                let c = speed_color((v - zlo) / span);
                Rectangle::new(
                    [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                    c.filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    });
    finish(path, drawn)
}

/// A line segment from one point to another, with the value that colours it.
pub type Segment = ((f64, f64), (f64, f64), f64);

/// Line segments `(from, to, value)` coloured by value (time-space
/// diagrams: one polyline per vehicle, coloured by speed).
pub fn colored_segments(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    segs: &[Segment],
    vrange: (f64, f64),
) -> anyhow::Result<()> {
    let drawn = render(|svg| {
        let root = SVGBackend::with_string(svg, (1000, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (x0, x1) = bounds(segs.iter().flat_map(|s| [s.0 .0, s.1 .0]))?;
        let (y0, y1) = bounds(segs.iter().flat_map(|s| [s.0 .1, s.1 .1]))?;
        let cap = format!(
            "{title} (colour: speed, dark red {:.1} .. blue {:.1} m/s)",
            vrange.0, vrange.1
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(cap, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .disable_mesh()
            .draw()
            .map_err(err)?;
        let span = (vrange.1 - vrange.0).max(1e-9);
        chart
            .draw_series(segs.iter().map(|&(a, b, v)| {
                PathElement::new(
                    vec![a, b],
                    speed_color((v - vrange.0) / span).stroke_width(1),
                )
            }))
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    });
    finish(path, drawn)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values near f64::MAX used to hang plotters' tick search; now the
    /// plot is skipped, and ordinary large values still plot.
    #[test]
    fn unplottable_values_skip_the_plot() {
        let d = tempfile::tempdir().unwrap();
        for (i, big) in [1e300, f64::MAX, -f64::MAX].into_iter().enumerate() {
            let p = d.path().join(format!("{i}.svg"));
            let s = Series::new("a", vec![(0.0, 0.0), (1.0, big)]);
            lines(&p, "t", "x", "y", &[s]).unwrap();
            assert_eq!(p.exists(), i == 0, "{big:e}");
            let p = d.path().join(format!("x{i}.svg"));
            let s = Series::new("a", vec![(-big, 0.0), (big, 1.0)]);
            lines(&p, "t", "x", "y", &[s]).unwrap();
            assert!(!p.exists() || i == 0, "{big:e}");
        }
        let p = d.path().join("h.svg");
        heatmap(
            &p,
            "t",
            "x",
            "y",
            &[0.0, 1.0],
            &[0.0],
            &[vec![0.0, f64::MAX]],
        )
        .unwrap();
        assert!(!p.exists());
    }
}
