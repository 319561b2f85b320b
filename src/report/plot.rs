//! SVG plots with plotters, rendered to a string and written atomically.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// One named curve.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Optional band `(x, lo, hi)` drawn shaded under the curve.
    pub band: Vec<(f64, f64, f64)>,
    /// Line width (px); 0: by position (`style::line_width`).
    pub width: u32,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            points,
            band: Vec::new(),
            width: 0,
        }
    }
}

use super::style::{self, palette, viridis};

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
    if hi - lo < 1e-12 && lo == 0.0 {
        // all zero (no collisions): from 0 up, not a band of negative counts
        return Ok((-0.03, 1.0));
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
        let root = SVGBackend::with_string(svg, style::LINES).into_drawing_area();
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
        let h = 340 * charts.len().max(1) as u32;
        let root = SVGBackend::with_string(svg, (style::LINES.0, h)).into_drawing_area();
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
    let named = series.iter().any(|s| !s.name.is_empty());
    let (plot_area, legend_area) = if named {
        let w = root.dim_in_pixel().0;
        let (a, b) = root.split_horizontally(w * 70 / 100);
        (a, Some(b))
    } else {
        (root.clone(), None)
    };
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", style::TITLE))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(66)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let ylab = if log_y {
        format!("log10 {ylabel}")
    } else {
        ylabel.to_string()
    };
    axes(&mut chart, (xlabel, &ylab), true)?;
    let mut entries = Vec::new();
    for (k, s) in series.iter().enumerate() {
        let c = palette(k);
        if !s.band.is_empty() {
            let mut poly: Vec<(f64, f64)> = s.band.iter().map(|b| (b.0, tr(b.2))).collect();
            poly.extend(s.band.iter().rev().map(|b| (b.0, tr(b.1))));
            chart
                .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.3))))
                .map_err(err)?;
        }
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.1.is_finite() && (!log_y || p.1 > 0.0))
            .map(|p| (p.0, tr(p.1)))
            .collect();
        let w = if s.width > 0 {
            s.width
        } else {
            style::line_width(k)
        };
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(w)))
            .map_err(err)?;
        if !s.name.is_empty() {
            entries.push((s.name.clone(), c, w));
        }
    }
    if let Some(area) = legend_area {
        style::legend(&area, &entries)?;
    }
    Ok(())
}

/// The axes of every chart: labels with quantity and unit, ticks rounded
/// to what the axis spans (`style::tick`), and a light grid if `grid`.
fn axes<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    (xlabel, ylabel): (&str, &str),
    grid: bool,
) -> anyhow::Result<()> {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let fx = |v: &f64| style::tick(*v, xr.end - xr.start);
    let fy = |v: &f64| style::tick(*v, yr.end - yr.start);
    let mut mesh = chart.configure_mesh();
    mesh.x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(xlabel)
        .y_desc(ylabel)
        .label_style(("sans-serif", style::FONT - 2))
        .axis_desc_style(("sans-serif", style::FONT))
        .light_line_style(RGBColor(235, 235, 235));
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(err)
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

/// A heat map of `z[iy][ix]` over the grid `xs` by `ys`, coloured by
/// viridis with a colour bar labelled `zlabel`. Values of at least 1 that
/// span a decade or more (counts of humans, 1 to a cap of 100) are coloured
/// on a logarithmic scale, so that 1 to 10 is not one flat colour beside the
/// cap; cells without a value (NaN) are light grey.
#[allow(clippy::too_many_arguments)]
pub fn heatmap(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    zlabel: &str,
    xs: &[f64],
    ys: &[f64],
    z: &[Vec<f64>],
) -> anyhow::Result<()> {
    let drawn = render(|svg| {
        // the colour scale spans the values exactly (no axis padding)
        let (plo, phi) = bounds(z.iter().flatten().copied())?;
        let finite = || z.iter().flatten().copied().filter(|v| v.is_finite());
        let (zlo, zhi) = match (finite().reduce(f64::min), finite().reduce(f64::max)) {
            (Some(a), Some(b)) if b > a => (a, b),
            _ => (plo, phi),
        };
        let root = SVGBackend::with_string(svg, (720, 580)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (main, bar) = root.split_horizontally(620);
        let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
        let (dx, dy) = (step(xs), step(ys));
        let (x0, x1) = (xs[0] - dx / 2.0, xs[xs.len() - 1] + dx / 2.0);
        let (y0, y1) = (ys[0] - dy / 2.0, ys[ys.len() - 1] + dy / 2.0);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", style::TITLE - 2))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        axes(&mut chart, (xlabel, ylabel), false)?;
        let scale = style::Scale::fit(zlo, zhi);
        let cells = ys.iter().enumerate().flat_map(|(iy, &y)| {
            xs.iter().enumerate().map(move |(ix, &x)| {
                let v = z[iy][ix];
                let c = if v.is_finite() {
                    viridis(scale.unit(v, (zlo, zhi)))
                } else {
                    RGBColor(215, 215, 215)
                };
                Rectangle::new(
                    [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                    c.filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(err)?;
        style::colour_bar_scaled(&bar, (zlo, zhi), zlabel, scale)?;
        root.present().map_err(err)?;
        Ok(())
    });
    finish(path, drawn)
}

/// A line segment from one point to another, with the value that colours it.
pub type Segment = ((f64, f64), (f64, f64), f64);

/// Line segments `(from, to, value)` coloured by value on `vrange`
/// (time-space diagrams: one polyline per vehicle, coloured by speed), with
/// a colour bar labelled `zlabel`.
pub fn colored_segments(
    path: &Path,
    title: &str,
    (xlabel, ylabel, zlabel): (&str, &str, &str),
    segs: &[Segment],
    vrange: (f64, f64),
) -> anyhow::Result<()> {
    let drawn = render(|svg| {
        let root = SVGBackend::with_string(svg, (1040, 580)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (main, bar) = root.split_horizontally(940);
        let (x0, x1) = bounds(segs.iter().flat_map(|s| [s.0 .0, s.1 .0]))?;
        let (y0, y1) = bounds(segs.iter().flat_map(|s| [s.0 .1, s.1 .1]))?;
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", style::TITLE))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(66)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        axes(&mut chart, (xlabel, ylabel), false)?;
        let span = (vrange.1 - vrange.0).max(1e-9);
        chart
            .draw_series(segs.iter().map(|&(a, b, v)| {
                PathElement::new(vec![a, b], viridis((v - vrange.0) / span).stroke_width(1))
            }))
            .map_err(err)?;
        style::colour_bar(&bar, vrange, zlabel)?;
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
            "z",
            &[0.0, 1.0],
            &[0.0],
            &[vec![0.0, f64::MAX]],
        )
        .unwrap();
        assert!(!p.exists());
    }
}
