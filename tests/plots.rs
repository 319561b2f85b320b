//! Every plotting function renders a tiny fixed input to an SVG that is
//! well-formed XML and carries its axis labels, its legend or colour bar
//! label; unplottable values skip the plot instead of hanging.

use cavsim::report::plot::{self, Series};
use std::path::Path;

/// The SVG's text, checked to parse as XML to the end.
fn svg(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap();
    let mut r = quick_xml::Reader::from_str(&text);
    let mut elements = 0;
    loop {
        match r.read_event() {
            Ok(quick_xml::events::Event::Eof) => break,
            Ok(quick_xml::events::Event::Start(_) | quick_xml::events::Event::Empty(_)) => {
                elements += 1
            }
            Ok(_) => {}
            Err(e) => panic!("{}: not XML: {e}", p.display()),
        }
    }
    assert!(elements > 10, "{}: {elements} elements", p.display());
    text
}

#[test]
fn each_plot_carries_its_labels_legend_and_colour_bar() {
    let d = tempfile::tempdir().unwrap();
    let a = Series::new("measured", vec![(0.0, 1.0), (1.0, 2.0), (2.0, 1.5)]);
    let mut b = Series::new("simulated", vec![(0.0, 1.0), (1.0, 2.0), (2.0, 1.5)]);
    b.band = vec![(0.0, 0.5, 1.5), (2.0, 1.0, 2.0)];
    let p = d.path().join("lines.svg");
    plot::lines(&p, "Headway", "time t (s)", "headway h (m)", &[a, b]).unwrap();
    let t = svg(&p);
    for s in [
        "time t (s)",
        "headway h (m)",
        "measured",
        "simulated",
        "Headway",
    ] {
        assert!(t.contains(s), "lines: no {s}");
    }

    let p = d.path().join("panels.svg");
    let panel = |n: &str| vec![Series::new(n, vec![(0.0, 0.0), (1.0, 1.0)])];
    plot::panels(
        &p,
        "CAV share",
        &[
            ("speed std", "std (m/s)", panel("mean")),
            ("flow", "flow (veh/h)", panel("runs")),
        ],
    )
    .unwrap();
    let t = svg(&p);
    for s in ["CAV share", "std (m/s)", "flow (veh/h)", "mean", "runs"] {
        assert!(t.contains(s), "panels: no {s}");
    }

    let p = d.path().join("hist.svg");
    plot::histogram(
        &p,
        "Accelerations",
        "a (m/s^2)",
        &[("raw", &[0.1, 0.2, 0.25][..])],
        (0.0, 1.0),
        10,
        false,
    )
    .unwrap();
    let t = svg(&p);
    assert!(t.contains("a (m/s^2)") && t.contains("raw") && t.contains("density"));

    let p = d.path().join("heat.svg");
    plot::heatmap(
        &p,
        "n",
        "k1 (1/s^2)",
        "k2 (1/s)",
        "n_min (humans)",
        &[0.0, 1.0],
        &[0.0, 1.0],
        &[vec![0.0, 1.0], vec![2.0, 3.0]],
    )
    .unwrap();
    let t = svg(&p);
    for s in ["k1 (1/s^2)", "k2 (1/s)", "n_min (humans)", "3.0", "0.0"] {
        assert!(t.contains(s), "heatmap: no {s}");
    }

    let p = d.path().join("ts.svg");
    let segs = [((0.0, 0.0), (1.0, 5.0), 5.0), ((1.0, 5.0), (2.0, 6.0), 1.0)];
    plot::colored_segments(
        &p,
        "Time-space",
        ("time t (s)", "x (m)", "speed v (m/s)"),
        &segs,
        (0.0, 10.0),
    )
    .unwrap();
    let t = svg(&p);
    for s in ["time t (s)", "x (m)", "speed v (m/s)", ">\n10\n<"] {
        assert!(t.contains(s), "time-space: no {s}");
    }
}

#[test]
fn nan_empty_and_huge_values_skip_or_plot_without_hanging() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("empty.svg");
    plot::lines(&p, "t", "x", "y", &[Series::new("none", vec![])]).unwrap();
    svg(&p);
    let p = d.path().join("nan.svg");
    plot::lines(
        &p,
        "t",
        "x",
        "y",
        &[Series::new("nan", vec![(0.0, f64::NAN), (1.0, 1.0)])],
    )
    .unwrap();
    svg(&p);
    let p = d.path().join("huge.svg");
    plot::lines(
        &p,
        "t",
        "x",
        "y",
        &[Series::new("max", vec![(0.0, 0.0), (1.0, f64::MAX)])],
    )
    .unwrap();
    assert!(!p.exists(), "skipped with a warning");
}
