//! A streaming counterpart of `report::write_atomic` for outputs too large
//! to build in memory: writes go to a temporary sibling that is renamed
//! into place on `finish`, and removed if the writer is dropped before.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The end of every temporary file cavsim writes (`.NAME.PID.cavsim-tmp`),
/// so that one a killed run left is recognised (`report::remove_stale_temps`).
pub const TEMP_SUFFIX: &str = ".cavsim-tmp";

pub struct AtomicWriter {
    out: Option<BufWriter<std::fs::File>>,
    tmp: PathBuf,
    path: PathBuf,
}

impl AtomicWriter {
    pub fn create(path: &Path) -> anyhow::Result<AtomicWriter> {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("cannot create folder {}: {e}", dir.display()))?;
        let name = path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.{}{TEMP_SUFFIX}", std::process::id()));
        let f = std::fs::File::create(&tmp)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        Ok(AtomicWriter {
            out: Some(BufWriter::with_capacity(1 << 20, f)),
            tmp,
            path: path.to_path_buf(),
        })
    }

    pub fn write_str(&mut self, s: &str) -> anyhow::Result<()> {
        let out = self.out.as_mut().expect("writer used after finish");
        out.write_all(s.as_bytes())
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", self.path.display()))
    }

    /// Flush, sync and move the file into place.
    pub fn finish(mut self) -> anyhow::Result<()> {
        let out = self.out.take().expect("finish called once");
        let res = (|| -> std::io::Result<()> {
            let f = out.into_inner().map_err(|e| e.into_error())?;
            f.sync_all()?;
            std::fs::rename(&self.tmp, &self.path)
        })();
        if res.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        res.map_err(|e| anyhow::anyhow!("cannot write {}: {e}", self.path.display()))
    }
}

impl Drop for AtomicWriter {
    fn drop(&mut self) {
        if self.out.is_some() {
            self.out = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
