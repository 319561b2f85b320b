//! `--json`: a command's result as one JSON document on stdout, with the
//! provenance every JSON output carries; while the command runs, what it
//! would print (prose, tables) goes to stderr with its progress and
//! warnings, so that stdout holds the document alone.

use serde::Serialize;
use std::io::Write;

pub struct JsonOut {
    /// The real stdout, kept while fd 1 points at stderr; `None` without
    /// `--json`.
    saved: Option<std::fs::File>,
}

impl JsonOut {
    /// With `on`, send stdout to stderr until `print`.
    pub fn start(on: bool) -> anyhow::Result<JsonOut> {
        if !on {
            return Ok(JsonOut { saved: None });
        }
        std::io::stdout().flush()?;
        Ok(JsonOut {
            saved: Some(redirect()?),
        })
    }

    /// Print `value` (with `provenance`) on the real stdout; nothing
    /// without `--json`.
    pub fn print<T: Serialize>(self, value: &T) -> anyhow::Result<()> {
        let Some(mut out) = self.saved else {
            return Ok(());
        };
        std::io::stdout().flush()?;
        let v = crate::report::with_provenance(value)?;
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        out.flush()?;
        Ok(())
    }
}

/// Duplicate fd 1, then point fd 1 at stderr; returns the duplicate.
#[cfg(unix)]
fn redirect() -> anyhow::Result<std::fs::File> {
    use std::os::fd::FromRawFd;
    // SAFETY: plain descriptor calls; the duplicate is owned by the File
    unsafe {
        let fd = libc::dup(1);
        if fd < 0 || libc::dup2(2, 1) < 0 {
            anyhow::bail!(
                "--json: cannot redirect stdout: {}",
                std::io::Error::last_os_error()
            );
        }
        Ok(std::fs::File::from_raw_fd(fd))
    }
}

/// Elsewhere the prose stays on stdout, before the document.
#[cfg(not(unix))]
fn redirect() -> anyhow::Result<std::fs::File> {
    anyhow::bail!("--json is supported on Unix only")
}
