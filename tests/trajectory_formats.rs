//! `cavsim run --format csv|fcd|parquet`: every format holds what
//! `trajectories.csv` holds. The FCD is read back with SUMO's own sumolib and
//! checked against the CSV of the same run and against SUMO's FCD of the
//! same scenario (`sumo compare --sumo-compat`, whose vehicles move as
//! cavsim's to 1e-8 m): same lanes and positions, coordinates on SUMO's
//! network. The Parquet file is read back with the parquet crate.

mod sumo_support;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use sumo_support::*;

fn cavsim(args: &[&str], out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn ok(args: &[&str], out: &Path) {
    let o = cavsim(args, out);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The CSV's rows as fields.
fn csv_rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("trajectories.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,id,kind,x,v,a,headway"));
    lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

#[test]
fn csv_is_the_default_and_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario("ring_one_cav.toml");
    let sc = sc.to_str().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(&["run", sc], &a);
    ok(&["run", sc, "--format", "csv"], &b);
    let read = |d: &Path| std::fs::read(d.join("trajectories.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
    assert!(!a.join("trajectories.fcd.xml").exists() && !a.join("trajectories.parquet").exists());
}

/// Reads FCD files with sumolib (SUMO_HOME/tools) and prints, per file,
/// `[time, id, x, y, angle, type, speed, pos, lane, slope]` per vehicle, and
/// the network's lane lengths.
const READ_FCD: &str = r#"
import json, os, sys
sys.path.insert(0, os.path.join(os.environ["SUMO_HOME"], "tools"))
import sumolib
net, files = sys.argv[1], sys.argv[2:]
attrs = ["id", "x", "y", "angle", "type", "speed", "pos", "lane", "slope"]
out = {"lanes": {l.getID(): l.getLength() for e in sumolib.net.readNet(net).getEdges() for l in e.getLanes()}}
for f in files:
    out[f] = [[float(ts.time)] + [getattr(v, a) for a in attrs]
              for ts, v in sumolib.xml.parse_fast_nested(f, "timestep", ["time"], "vehicle", attrs)]
print(json.dumps(out))
"#;

type Rec = (f64, String, [f64; 3], String, f64, f64, String, String);

fn sumolib_read(
    sumo: &cavsim::sumo::locate::SumoInstall,
    net: &Path,
    files: &[&Path],
) -> serde_json::Value {
    // the SUMO_HOME of the install (eclipse-sumo's package folder), and the
    // Python beside it when SUMO came from sumo/.venv
    let home = sumo.home.clone().expect("SUMO_HOME of the install");
    let venv_py = home.ancestors().nth(4).map(|v| v.join("bin/python"));
    let py = venv_py
        .filter(|p| p.exists())
        .unwrap_or_else(|| PathBuf::from("python3"));
    let o = Command::new(&py)
        .env("SUMO_HOME", &home)
        .arg("-c")
        .arg(READ_FCD)
        .arg(net)
        .args(files)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "sumolib: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn records(v: &serde_json::Value) -> Vec<Rec> {
    let f = |x: &serde_json::Value| x.as_str().unwrap().parse::<f64>().unwrap();
    let s = |x: &serde_json::Value| x.as_str().unwrap().to_string();
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r[0].as_f64().unwrap(),
                s(&r[1]),
                [f(&r[2]), f(&r[3]), f(&r[4])],
                s(&r[5]),
                f(&r[6]),
                f(&r[7]),
                s(&r[8]),
                s(&r[9]),
            )
        })
        .collect()
}

/// Run `sc` with `--format fcd` and as CSV in cavsim, and in SUMO; compare.
fn fcd_matches(sc: &Path, ring_length: Option<f64>) {
    let Some(sumo) = sumo() else { return };
    let dir = tempfile::tempdir().unwrap();
    let s = sc.to_str().unwrap();
    let (fcd, csv, sumo_out) = (
        dir.path().join("fcd"),
        dir.path().join("csv"),
        dir.path().join("sumo"),
    );
    ok(&["run", s, "--format", "fcd"], &fcd);
    ok(&["run", s], &csv);
    ok(
        &[
            "sumo",
            "compare",
            s,
            "--sumo-compat",
            "--sumo",
            sumo.sumo.to_str().unwrap(),
        ],
        &sumo_out,
    );
    let ours_path = fcd.join("trajectories.fcd.xml");
    let theirs_path = sumo_out.join("sumo/fcd.xml");
    let j = sumolib_read(
        &sumo,
        &sumo_out.join("sumo/ring.net.xml"),
        &[&ours_path, &theirs_path],
    );
    let ours = records(&j[ours_path.to_str().unwrap()]);
    let theirs = records(&j[theirs_path.to_str().unwrap()]);
    let lanes: HashMap<String, f64> = serde_json::from_value(j["lanes"].clone()).unwrap();
    let edge_len = lanes["e0_0"];

    // against the CSV: the same rows, ids, times, kinds and speeds; lane and
    // position one offset (phi) away from the CSV's x
    let rows = csv_rows(&csv);
    assert_eq!(ours.len(), rows.len());
    let mut phi = None;
    for (r, row) in ours.iter().zip(&rows) {
        let (t, id, _, ty, speed, pos, lane, slope) = r;
        assert_eq!(format!("{t:.3}"), row[0]);
        assert_eq!(*id, format!("v{}", row[1]));
        assert_eq!(*ty, row[2]);
        assert_eq!(format!("{speed:.6}"), row[4], "speed of {id} at {t}");
        assert_eq!(slope, "0");
        let k: f64 = lane
            .strip_prefix('e')
            .unwrap()
            .strip_suffix("_0")
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            *pos >= -1e-6 && *pos <= edge_len + 1e-6,
            "{id} at {t}: pos {pos} on {lane}"
        );
        let mut d = k * edge_len + pos - row[3].parse::<f64>().unwrap();
        if let Some(l) = ring_length {
            d = d.rem_euclid(l);
        }
        let p = *phi.get_or_insert(d);
        let wrapped = ring_length.map_or(f64::INFINITY, |l| (d - p).abs() - l);
        assert!(
            (d - p).abs() < 3e-6 || wrapped.abs() < 3e-6,
            "{id} at {t}: offset {d} against {p}"
        );
    }

    // against SUMO's own FCD at the same times: lanes, positions and speeds
    // as SUMO's (cavsim and SUMO agree to 1e-8 m here), and so are the
    // coordinates and headings on SUMO's network
    let by: HashMap<(String, String), &Rec> = theirs
        .iter()
        .map(|r| ((format!("{:.3}", r.0), r.1.clone()), r))
        .collect();
    let (mut dxy, mut dangle, mut matched) = (0.0f64, 0.0f64, 0);
    // a straight road's head is put where cavsim has it by a moveTo before
    // each step (src/sumo/drive.rs), so SUMO's FCD shows its own Euler step
    let compared = |r: &&Rec| ring_length.is_some() || r.1 != "v0";
    for r in ours.iter().filter(compared) {
        let Some(s) = by.get(&(format!("{:.3}", r.0), r.1.clone())) else {
            continue;
        };
        matched += 1;
        assert!(
            (r.5 - s.5).abs() < 1e-5 && r.6 == s.6,
            "{} at {}: {} {} against SUMO's {} {}",
            r.1,
            r.0,
            r.6,
            r.5,
            s.6,
            s.5
        );
        assert!((r.4 - s.4).abs() < 1e-5, "speed of {} at {}", r.1, r.0);
        dxy = dxy.max((r.2[0] - s.2[0]).hypot(r.2[1] - s.2[1]));
        let da = (r.2[2] - s.2[2] + 180.0).rem_euclid(360.0) - 180.0;
        dangle = dangle.max(da.abs());
    }
    eprintln!("{}: {matched} records matched SUMO's; largest distance {dxy:.2e} m, heading {dangle:.2e} deg", sc.display());
    assert_eq!(
        matched,
        ours.iter().filter(compared).count(),
        "every sample has SUMO's record"
    );
    // the six decimals of ours and the eight of SUMO's
    assert!(dxy < 1e-5, "positions {dxy} m from SUMO's");
    assert!(dangle < 1e-4, "headings {dangle} deg from SUMO's");
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn fcd_on_a_ring_reads_back_with_sumolib_and_matches_the_csv_and_sumo() {
    let dir = tempfile::tempdir().unwrap();
    // idm_ring in SUMO's update and bounds (what --sumo-compat gives the
    // cavsim side), shortened
    let sc = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace("duration = 300.0", "duration = 100.0")
            .replace("warmup = 150.0", "warmup = 50.0\nupdate = \"euler\"")
            .replace("safety = \"none\"", "safety = \"none\"\naccel_min = -9.0")
    });
    fcd_matches(&sc, Some(230.0));
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn fcd_on_a_straight_road_reads_back_with_sumolib_and_matches_the_csv_and_sumo() {
    let dir = tempfile::tempdir().unwrap();
    let sc = straight_idm(dir.path(), "");
    let text = std::fs::read_to_string(&sc).unwrap();
    let text = text
        .replace("duration = 120.0", "duration = 120.0\nupdate = \"euler\"")
        .replace("delta = 4.0 }", "delta = 4.0 }\naccel_min = -9.0");
    std::fs::write(&sc, text).unwrap();
    fcd_matches(&sc, None);
}

#[cfg(not(feature = "parquet"))]
#[test]
fn parquet_without_the_feature_says_how_to_build_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let sc = scenario("ring_one_cav.toml");
    let o = cavsim(&["run", sc.to_str().unwrap(), "--format", "parquet"], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("trajectories.parquet") && err.contains("--features parquet"),
        "{err}"
    );
    assert!(!out.exists(), "refused before the run");
}

#[cfg(feature = "parquet")]
#[test]
fn parquet_reads_back_with_the_csv_values_and_types() {
    use arrow_array::{Array, Float64Array, StringArray, UInt32Array};
    use arrow_schema::DataType;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    // a ring, and a straight platoon whose head has no headway (null)
    for name in ["ring_one_cav.toml", "platoon_brake.toml"] {
        let dir = tempfile::tempdir().unwrap();
        let sc = scenario(name);
        let s = sc.to_str().unwrap();
        let (pq, csv) = (dir.path().join("pq"), dir.path().join("csv"));
        ok(&["run", s, "--format", "parquet"], &pq);
        ok(&["run", s], &csv);
        let rows = csv_rows(&csv);
        let f = std::fs::File::open(pq.join("trajectories.parquet")).unwrap();
        let reader = ParquetRecordBatchReaderBuilder::try_new(f)
            .unwrap()
            .build()
            .unwrap();
        let mut k = 0;
        let mut nulls = 0;
        for batch in reader {
            let b = batch.unwrap();
            let types: Vec<(String, DataType)> = b
                .schema()
                .fields()
                .iter()
                .map(|f| (f.name().clone(), f.data_type().clone()))
                .collect();
            let want = [
                ("t", DataType::Float64),
                ("id", DataType::UInt32),
                ("kind", DataType::Utf8),
                ("x", DataType::Float64),
                ("v", DataType::Float64),
                ("a", DataType::Float64),
                ("headway", DataType::Float64),
            ];
            assert_eq!(types, want.map(|(n, t)| (n.to_string(), t)));
            let col = |i: usize| {
                b.column(i)
                    .as_any()
                    .downcast_ref::<Float64Array>()
                    .unwrap()
                    .clone()
            };
            let (t, x, v, a, h) = (col(0), col(3), col(4), col(5), col(6));
            let id = b.column(1).as_any().downcast_ref::<UInt32Array>().unwrap();
            let kind = b.column(2).as_any().downcast_ref::<StringArray>().unwrap();
            for r in 0..b.num_rows() {
                let row = &rows[k];
                let got = [
                    format!("{:.3}", t.value(r)),
                    id.value(r).to_string(),
                    kind.value(r).to_string(),
                    format!("{:.6}", x.value(r)),
                    format!("{:.6}", v.value(r)),
                    format!("{:.6}", a.value(r)),
                    if h.is_null(r) {
                        String::new()
                    } else {
                        format!("{:.6}", h.value(r))
                    },
                ];
                nulls += h.is_null(r) as usize;
                assert_eq!(got.as_slice(), row.as_slice(), "{name} row {k}");
                k += 1;
            }
        }
        assert_eq!(k, rows.len(), "{name}: every row");
        let heads = rows.iter().filter(|r| r[6].is_empty()).count();
        assert_eq!(nulls, heads);
        assert_eq!(heads > 0, name.starts_with("platoon"));
    }
}
