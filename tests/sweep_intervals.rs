//! The sweep's 95 % intervals: the Student-t quantile against published
//! values, and every committed `sweep_summary.csv` against its own
//! `sweep.csv` (mean, standard deviation and interval recomputed here).

use cavsim::sweep::t95;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[test]
fn t95_matches_published_quantiles() {
    // two-sided 95 % (the 0.975 quantile), tables to four decimals
    let published = [
        (1, 12.7062),
        (2, 4.3027),
        (5, 2.5706),
        (10, 2.2281),
        (19, 2.0930),
        (30, 2.0423),
        (45, 2.0141),
        (60, 2.0003),
        (120, 1.9799),
        (1000, 1.9623),
    ];
    for (df, t) in published {
        assert!(
            (t95(df) - t).abs() < 5e-5,
            "df {df}: {} against {t}",
            t95(df)
        );
    }
    assert!(t95(0).is_nan());
    // the normal's 1.95996 is the limit, approached from above
    assert!(t95(100_000) > 1.95996 && t95(100_000) < 1.96000);
}

/// More digits for the seed counts of the committed sweeps (20 and 10
/// seeds), where the old three-decimal table was off by 1e-5 relative.
fn t_published(df: usize) -> f64 {
    match df {
        19 => 2.093_024_1,
        9 => 2.262_157_2,
        d => t95(d),
    }
}

fn summaries(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            summaries(&p, out);
        } else if p.file_name().is_some_and(|n| n == "sweep_summary.csv") {
            out.push(p);
        }
    }
}

fn csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect());
    (lines.next().unwrap(), lines.collect())
}

#[test]
fn committed_summaries_match_their_rows() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let mut files = Vec::new();
    summaries(&root, &mut files);
    assert!(files.len() >= 10, "found {files:?}");
    let mut checked = 0;
    for sum in &files {
        let (rhead, rows) = csv(&sum.with_file_name("sweep.csv"));
        let (shead, srows) = csv(sum);
        let mut by_rate: BTreeMap<String, Vec<&Vec<String>>> = BTreeMap::new();
        for r in &rows {
            by_rate.entry(r[0].clone()).or_default().push(r);
        }
        for s in &srows {
            let rs = &by_rate[&s[0]];
            for (c, name) in rhead.iter().enumerate().skip(3) {
                let xs: Vec<f64> = rs
                    .iter()
                    .filter(|r| !r[c].is_empty())
                    .map(|r| r[c].parse().unwrap())
                    .collect();
                let n = xs.len();
                if n < 2 {
                    continue;
                }
                let mean = xs.iter().sum::<f64>() / n as f64;
                let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
                let half = t_published(n - 1) * var.sqrt() / (n as f64).sqrt();
                let col = |k: &str| {
                    let i = shead.iter().position(|h| *h == format!("{name}_{k}"));
                    s[i.unwrap_or_else(|| panic!("{}: no {name}_{k}", sum.display()))]
                        .parse::<f64>()
                        .unwrap()
                };
                let scale = mean.abs().max(var.sqrt()).max(1e-300);
                for (k, want) in [
                    ("mean", mean),
                    ("ci95_lo", mean - half),
                    ("ci95_hi", mean + half),
                ] {
                    let got = col(k);
                    assert!(
                        (got - want).abs() <= 1e-9 * scale + 2e-7 * half,
                        "{} rate {} {name}_{k}: {got} against {want}",
                        sum.display(),
                        s[0]
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked} intervals checked");
}
