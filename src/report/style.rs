//! The look every figure shares: a perceptually uniform colour map (viridis)
//! with a labelled colour bar, a qualitative palette for curves, the legend
//! in a column beside the data, and line widths that keep coinciding curves
//! visible (each later curve thinner, drawn over the earlier ones).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Figure sizes (px) and font sizes (px): legible at one column's width.
pub const LINES: (u32, u32) = (960, 540);
pub const FONT: u32 = 15;
pub const TITLE: u32 = 19;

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

/// Viridis at nine stops, linearly interpolated: `t` in [0, 1], dark
/// (low) to yellow (high), uniform in lightness, readable in grey.
pub fn viridis(t: f64) -> RGBColor {
    const S: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (72.0, 40.0, 120.0),
        (62.0, 73.0, 137.0),
        (49.0, 104.0, 142.0),
        (38.0, 130.0, 142.0),
        (31.0, 158.0, 137.0),
        (53.0, 183.0, 121.0),
        (110.0, 206.0, 88.0),
        (253.0, 231.0, 37.0),
    ];
    let u = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 8.0;
    let k = (u.floor() as usize).min(7);
    let f = u - k as f64;
    let m = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
    let (a, b) = (S[k], S[k + 1]);
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// The width of the `k`-th curve: 3, 2, then 1 px, so that a curve lying
/// on an earlier one shows as a thin line inside it.
pub fn line_width(k: usize) -> u32 {
    3u32.saturating_sub(k as u32).max(1)
}

fn err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("plotting failed: {e}")
}

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

/// How values map onto the colour map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    Linear,
    /// By log10: for values of at least 1 spanning a decade or more.
    Log,
}

impl Scale {
    /// Log for `lo >= 1` and `hi >= 10 lo`, else linear.
    pub fn fit(lo: f64, hi: f64) -> Scale {
        if lo >= 1.0 && hi >= 10.0 * lo {
            Scale::Log
        } else {
            Scale::Linear
        }
    }

    /// Where `v` lies on `lo..hi`, from 0 to 1.
    pub fn unit(self, v: f64, (lo, hi): (f64, f64)) -> f64 {
        let t = match self {
            Scale::Linear => (v - lo) / (hi - lo).max(1e-12),
            Scale::Log => (v / lo).ln() / (hi / lo).ln(),
        };
        t.clamp(0.0, 1.0)
    }

    /// Tick values on `lo..hi`: five even ones, or on a log scale the
    /// ends and the 1-2-5 values between them.
    fn ticks(self, (lo, hi): (f64, f64)) -> Vec<f64> {
        match self {
            Scale::Linear => {
                // a 1-2-5 step giving three to ten ticks
                let raw = (hi - lo) / 5.0;
                if !(raw > 0.0 && raw.is_finite()) {
                    return vec![lo, hi];
                }
                let p = 10f64.powf(raw.log10().floor());
                let step = [1.0, 2.0, 5.0, 10.0]
                    .into_iter()
                    .map(|m| m * p)
                    .find(|&s| s >= raw * 0.75)
                    .unwrap_or(10.0 * p);
                let first = (lo / step).ceil() as i64;
                let last = (hi / step + 1e-9).floor() as i64;
                (first..=last).map(|k| k as f64 * step).collect()
            }
            Scale::Log => {
                let mut t = vec![lo];
                let mut p = 10f64.powf(lo.log10().floor());
                while p < hi {
                    for m in [1.0, 2.0, 5.0] {
                        let v = m * p;
                        if v > lo * 1.15 && v < hi / 1.15 {
                            t.push(v);
                        }
                    }
                    p *= 10.0;
                }
                t.push(hi);
                t
            }
        }
    }
}

/// A vertical colour bar for `lo..hi` with 1-2-5 ticks and `label`
/// (quantity and unit) beside it, in `area`.
pub fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    range: (f64, f64),
    label: &str,
) -> anyhow::Result<()> {
    colour_bar_scaled(area, range, label, Scale::Linear)
}

/// [`colour_bar`] on the given scale.
pub fn colour_bar_scaled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    label: &str,
    scale: Scale,
) -> anyhow::Result<()> {
    let (w, h) = area.dim_in_pixel();
    let (x0, x1, top, bottom) = (8i32, 26i32, 50i32, h as i32 - 60);
    let span = (bottom - top).max(1);
    for y in top..bottom {
        let t = 1.0 - (y - top) as f64 / span as f64;
        area.draw(&Rectangle::new([(x0, y), (x1, y + 1)], viridis(t).filled()))
            .map_err(err)?;
    }
    area.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    let ticks = scale.ticks((lo, hi));
    // decimals as the tick step needs them: 2, 4, 6 and not 2.0, 4.0, 6.0
    let step = match ticks[..] {
        [a, b, ..] => 10.0 * (b - a),
        _ => hi - lo,
    };
    for v in ticks {
        let y = bottom - (span as f64 * scale.unit(v, (lo, hi))).round() as i32;
        let text = match scale {
            Scale::Log if v.fract() == 0.0 => format!("{v:.0}"),
            Scale::Log => tick(v, v),
            Scale::Linear => tick(v, step),
        };
        let style = font(FONT - 2).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(text, (x1 + 5, y), style))
            .map_err(err)?;
    }
    let rotated = font(FONT - 1)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw(&Text::new(
        label.to_string(),
        (w as i32 - 12, (top + bottom) / 2),
        rotated,
    ))
    .map_err(err)?;
    Ok(())
}

/// A tick value rounded to what the span resolves: a decimal more than the
/// span's first digit needs, and powers of ten below 1e-4 (the residual of
/// two runs that agree to 1e-9 is not "0.00").
pub fn tick(v: f64, span: f64) -> String {
    let span = span.abs();
    if span >= 20.0 || !span.is_finite() {
        return format!("{v:.0}");
    }
    if span > 0.0 && span < 1e-4 {
        if v.abs() < span * 1e-6 {
            return "0".to_string();
        }
        return format!("{v:.1e}");
    }
    let d = if span > 0.0 {
        (1.0 - span.log10().floor()).max(1.0) as usize
    } else {
        2
    };
    format!("{v:.d$}")
}

/// The legend in its own column: a line sample in the curve's colour and
/// width, and its name wrapped to the column.
pub fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, u32)],
) -> anyhow::Result<()> {
    let (w, _) = area.dim_in_pixel();
    let chars = ((w as i32 - 40) / 8).max(12) as usize;
    let mut y = 60;
    for (name, c, width) in entries {
        area.draw(&PathElement::new(
            vec![(4, y), (26, y)],
            c.stroke_width(*width + 1),
        ))
        .map_err(err)?;
        let lines = wrap(name, chars);
        for (i, line) in lines.iter().enumerate() {
            let style = font(FONT - 2).pos(Pos::new(HPos::Left, VPos::Center));
            area.draw(&Text::new(line.clone(), (32, y + 16 * i as i32), style))
                .map_err(err)?;
        }
        y += 16 * (lines.len() as i32 - 1) + 24;
    }
    Ok(())
}

/// `s` broken at spaces into lines of at most `n` characters.
fn wrap(s: &str, n: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in s.split_whitespace() {
        let last = lines.last_mut().expect("one line");
        if !last.is_empty() && last.len() + 1 + word.len() > n {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_lightness() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        // lightness (Rec. 709 luma) rises monotonically: the map reads in grey
        let luma = |c: RGBColor| 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
        let l: Vec<f64> = (0..=100).map(|k| luma(viridis(k as f64 / 100.0))).collect();
        assert!(l.windows(2).all(|w| w[1] >= w[0] - 1e-9), "{l:?}");
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }

    #[test]
    fn counts_over_a_decade_get_a_log_scale() {
        assert_eq!(Scale::fit(1.0, 100.0), Scale::Log);
        assert_eq!(Scale::fit(1.0, 9.0), Scale::Linear);
        assert_eq!(Scale::fit(-1.0, 100.0), Scale::Linear);
        // 10 lies half-way between 1 and 100
        assert!((Scale::Log.unit(10.0, (1.0, 100.0)) - 0.5).abs() < 1e-12);
        assert_eq!(
            Scale::Log.ticks((1.0, 100.0)),
            [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
        );
        assert_eq!(Scale::Linear.ticks((0.0, 4.0)), [0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(Scale::Linear.ticks((1.0, 8.0)), [2.0, 4.0, 6.0, 8.0]);
        assert_eq!(
            Scale::Linear.ticks((0.3, 12.4)),
            [2.0, 4.0, 6.0, 8.0, 10.0, 12.0]
        );
    }

    #[test]
    fn wrapping_and_ticks() {
        assert_eq!(
            wrap("population mean (collision-free individuals)", 20),
            ["population mean", "(collision-free", "individuals)"]
        );
        assert_eq!(tick(0.000289, 0.001), "0.0003");
        assert_eq!(tick(0.25, 0.6), "0.25");
        assert_eq!(tick(2.5e-9, 4e-9), "2.5e-9");
        assert_eq!(tick(1e-25, 4e-9), "0");
        assert_eq!(tick(12.345, 12.3), "12.3");
        assert_eq!(tick(1234.5, 3000.0), "1234");
    }
}
