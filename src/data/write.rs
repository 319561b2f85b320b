//! A streaming counterpart of `report::write_atomic` for outputs too large
//! to build in memory: writes go to a temporary sibling that is renamed
//! into place on `finish`, and removed if the writer is dropped before.

use std::cell::RefCell;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The end of every temporary file cavsim writes (`.NAME.PID.cavsim-tmp`),
/// so that one a killed run left is recognised (`report::remove_stale_temps`).
pub const TEMP_SUFFIX: &str = ".cavsim-tmp";

thread_local! {
    /// Moves held back by `staged` on this thread: (temporary, final path).
    static STAGE: RefCell<Option<Vec<(PathBuf, PathBuf)>>> = const { RefCell::new(None) };
}

/// Move a finished temporary file into place, or hold the move back while
/// this thread is inside `staged`.
pub fn place(tmp: &Path, path: &Path) -> std::io::Result<()> {
    let held = STAGE.with(|s| match s.borrow_mut().as_mut() {
        Some(v) => {
            // the same path again reuses its temporary: one move suffices
            if !v.iter().any(|(_, p)| p == path) {
                v.push((tmp.to_path_buf(), path.to_path_buf()));
            }
            true
        }
        None => false,
    });
    if held {
        Ok(())
    } else {
        std::fs::rename(tmp, path)
    }
}

/// Run `f` so that the files it writes on this thread (through
/// `report::write_atomic` or `AtomicWriter`) all appear when it succeeds,
/// and none when it fails: a failed command leaves its folder as it was.
pub fn staged<T>(f: impl FnOnce() -> anyhow::Result<T>) -> anyhow::Result<T> {
    let outer = STAGE.with(|s| s.borrow_mut().replace(Vec::new()));
    let r = f();
    let nested = outer.is_some();
    let held = STAGE.with(|s| std::mem::replace(&mut *s.borrow_mut(), outer));
    let held = held.unwrap_or_default();
    if r.is_err() {
        for (tmp, _) in &held {
            let _ = std::fs::remove_file(tmp);
        }
        return r;
    }
    if nested {
        for (tmp, path) in held {
            place(&tmp, &path)?;
        }
        return r;
    }
    for (k, (tmp, path)) in held.iter().enumerate() {
        if let Err(e) = std::fs::rename(tmp, path) {
            for (t, _) in &held[k..] {
                let _ = std::fs::remove_file(t);
            }
            anyhow::bail!("cannot write {}: {e}", path.display());
        }
    }
    r
}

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
            place(&self.tmp, &self.path)
        })();
        if res.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        res.map_err(|e| anyhow::anyhow!("cannot write {}: {e}", self.path.display()))
    }
}

/// For writers that take a byte sink (Parquet's); the file still appears
/// only on `finish`.
impl Write for AtomicWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out
            .as_mut()
            .expect("writer used after finish")
            .write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.as_mut().expect("writer used after finish").flush()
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

#[cfg(test)]
mod tests {
    use super::*;

    fn write(p: &Path, s: &str) -> anyhow::Result<()> {
        let mut w = AtomicWriter::create(p)?;
        w.write_str(s)?;
        w.finish()
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn staged_files_appear_together_or_not_at_all() {
        let d = tempfile::tempdir().unwrap();
        let (a, b) = (d.path().join("a.csv"), d.path().join("b.csv"));
        std::fs::write(&a, "old").unwrap();
        let r: anyhow::Result<()> = staged(|| {
            write(&a, "new a")?;
            write(&b, "b")?;
            assert!(!b.exists(), "held back until the set is complete");
            anyhow::bail!("a later step failed")
        });
        assert!(r.is_err());
        assert_eq!(entries(d.path()), ["a.csv"], "no temporary left");
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old");

        staged(|| {
            write(&a, "new a")?;
            staged(|| write(&b, "first"))?;
            assert!(!b.exists(), "a nested set waits for the outer one");
            write(&b, "second")
        })
        .unwrap();
        assert_eq!(entries(d.path()), ["a.csv", "b.csv"]);
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "second");
        // outside `staged` a file is placed at once
        write(&a, "direct").unwrap();
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "direct");
    }
}
