//! Every file a scenario reads: the scenario's own text and the inventory,
//! design and leader trace files it names. The scenario's own errors come
//! back as [`ScenarioError`]s; the others as messages that `validate` puts
//! under the key that named the file.

use super::schema::ScenarioFile;
use super::ScenarioError;
use crate::inventory::Inventory;
use crate::model::Gains;
use std::path::Path;

/// The text of a scenario file.
pub(super) fn read_text(path: &Path) -> Result<String, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        file: path.to_path_buf(),
        at: None,
        msg: format!("cannot read scenario: {e}"),
    })?;
    crate::data::provenance::record_bytes(&path.display().to_string(), text.as_bytes());
    Ok(text)
}

/// Scenario text as its schema, a syntax error located by line and column.
pub(super) fn parse_toml(text: &str, path: &Path) -> Result<ScenarioFile, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        let at = e.span().map(|s| {
            let (line, col) = line_col(text, s.start);
            format!("{line}:{col}")
        });
        ScenarioError {
            file: path.to_path_buf(),
            at,
            msg: e.message().trim().to_string(),
        }
    })
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map(|p| offset - p).unwrap_or(offset + 1);
    (line, col)
}

/// A driver inventory written by `cavsim calibrate` (`humans.inventory`).
pub(super) fn read_inventory(path: &Path) -> Result<Inventory, String> {
    Inventory::read(path).map_err(|e| e.to_string())
}

/// The gains section of a `design.json` written by `cavsim design`.
#[derive(serde::Deserialize)]
struct DesignFile {
    gains: Gains,
}

/// The gains of a `design.json` (`cav.design`).
pub fn read_design(path: &Path) -> Result<Gains, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    crate::data::provenance::record_bytes(&path.display().to_string(), text.as_bytes());
    let design: DesignFile = serde_json::from_str(&text)
        .map_err(|e| format!("{}: no usable `gains` object: {e}", path.display()))?;
    let g = design.gains;
    crate::model::check_cav_gains([g.k1, g.k2, g.k3])
        .map_err(|(k, m)| format!("{}: key `gains.{k}`: {m}", path.display()))?;
    Ok(g)
}

/// A leader speed trace (`leader.file`), read by `data`.
pub(super) fn read_trace(path: &Path) -> Result<(Vec<f64>, Vec<f64>), String> {
    crate::data::trace::read_trace(path)
}
