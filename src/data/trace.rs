//! Leader speed traces for a straight road's `[leader]` profile
//! (`leader.file` in a scenario, README "Scenario files").

use std::path::Path;

/// A leader speed trace: CSV with a header and columns `t,v` (s, m/s).
pub fn read_trace(path: &Path) -> Result<(Vec<f64>, Vec<f64>), String> {
    super::provenance::record_file(path);
    let mut rdr =
        csv::Reader::from_path(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let headers = rdr
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim() == name)
            .ok_or_else(|| format!("{}: no column `{name}` in the header", path.display()))
    };
    let (ct, cv) = (col("t")?, col("v")?);
    let (mut ts, mut vs) = (Vec::new(), Vec::new());
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| format!("{}:{line}: {e}", path.display()))?;
        let get = |c: usize, name: &str| -> Result<f64, String> {
            rec.get(c)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    format!("{}:{line}: column `{name}` is not a number", path.display())
                })
        };
        let (t, v) = (get(ct, "t")?, get(cv, "v")?);
        if let Some(&last) = ts.last() {
            if t <= last {
                return Err(format!(
                    "{}:{line}: time {t} is not after {last}",
                    path.display()
                ));
            }
        }
        if v < 0.0 {
            return Err(format!("{}:{line}: negative speed {v}", path.display()));
        }
        ts.push(t);
        vs.push(v);
    }
    if ts.is_empty() {
        return Err(format!("{}: the trace has no rows", path.display()));
    }
    Ok((ts, vs))
}
