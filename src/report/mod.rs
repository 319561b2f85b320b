//! Outputs: atomic file writes, CSV, JSON, and SVG plots.

pub mod formats;
pub mod plot;
pub mod run_output;
pub mod style;
pub mod view;

use crate::data::write::TEMP_SUFFIX;
use anyhow::Context;
use std::io::Write;
use std::path::Path;

/// Remove the temporary files a killed run left in `dir` (those of a
/// process that is gone); returns how many.
pub fn remove_stale_temps(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(TEMP_SUFFIX) else {
            continue;
        };
        let pid = stem.rsplit('.').next().and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| !process_alive(p)) && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Whether a process with this pid exists (signal 0 reaches it, or it
/// exists but is not ours to signal).
pub fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: signal 0 performs the permission and existence checks only
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Write a file through a temporary sibling and a rename, so that a reader
/// never sees half a file and a failed run leaves none (inside
/// `data::write::staged`, the rename waits for the whole set).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}{TEMP_SUFFIX}", std::process::id()));
    let res = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        crate::data::write::place(&tmp, path)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res.with_context(|| format!("cannot write {}", path.display()))
}

/// Serialize `value` as pretty JSON to `path`, atomically. An object gets
/// a last key `provenance`: the cavsim version and the SHA-256 of every
/// input read so far (`data::provenance`).
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> anyhow::Result<()> {
    let mut s = serde_json::to_string_pretty(&with_provenance(value)?)?;
    s.push('\n');
    write_atomic(path, s.as_bytes())
}

/// `value` as JSON, with `provenance` added to an object that lacks it.
pub fn with_provenance<T: serde::Serialize>(value: &T) -> anyhow::Result<serde_json::Value> {
    let mut v = serde_json::to_value(value)?;
    if let Some(obj) = v.as_object_mut() {
        if !obj.contains_key("provenance") {
            obj.insert(
                "provenance".into(),
                serde_json::to_value(crate::data::provenance::now())?,
            );
        }
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_temporary_files_of_dead_processes_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let mut gone = std::process::Command::new("true").spawn().unwrap();
        let dead = gone.id();
        gone.wait().unwrap();
        let me = std::process::id();
        let names = [
            format!(".summary.json.{dead}{TEMP_SUFFIX}"),
            format!(".trajectories.csv.{me}{TEMP_SUFFIX}"),
            "summary.json".to_string(),
            format!(".x.{dead}.tmp"),
        ];
        for n in &names {
            std::fs::write(dir.path().join(n), "x").unwrap();
        }
        assert_eq!(remove_stale_temps(dir.path()), 1);
        let left: Vec<bool> = names.iter().map(|n| dir.path().join(n).exists()).collect();
        assert_eq!(left, [false, true, true, true]);
        // a written file leaves no temporary behind
        write_atomic(&dir.path().join("a.txt"), b"a").unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);
    }
}
