//! An advisory lock on a sweep folder, so that two sweeps (or a sweep and
//! a merge) never write one folder at once: `.lock` holds the holder's
//! pid and command, is created atomically, and is removed when the holder ends. A lock
//! left by a process that is gone (killed) is taken over.

use crate::report::process_alive;
use anyhow::{bail, Context};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The held lock of one folder; dropping it releases the folder.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

/// The lock file's name inside a sweep folder.
pub const LOCK_FILE: &str = ".lock";

impl FolderLock {
    /// Take `dir`'s lock for `what` (`sweep`, `merge`), or fail naming the
    /// process that holds it.
    pub fn take(dir: &Path, what: &str) -> anyhow::Result<FolderLock> {
        let path = dir.join(LOCK_FILE);
        // twice: a stale lock is removed on the first pass
        for _ in 0..2 {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path);
            match file {
                Ok(mut f) => {
                    write!(f, "{} {what}", std::process::id())
                        .with_context(|| format!("cannot write {}", path.display()))?;
                    return Ok(FolderLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut words = text.split_whitespace();
                    let pid = words.next().and_then(|w| w.parse::<u32>().ok());
                    let holder = words.next().unwrap_or("sweep or merge");
                    match pid {
                        Some(pid) if process_alive(pid) => bail!(
                            "{}: the folder is held by process {pid} (a {holder}); \
                             wait for it to end or use another --out",
                            dir.display()
                        ),
                        // its holder is gone: take it over
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", path.display()))
                }
            }
        }
        bail!("{}: cannot take the folder's lock", path.display())
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
