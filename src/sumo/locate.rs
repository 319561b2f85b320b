//! Finding SUMO: `--sumo PATH`, then `$SUMO_BINARY`, then the project-local
//! install of `sumo/install.sh` (`sumo/.venv`), then `PATH`.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A SUMO installation that answered `--version`.
#[derive(Debug, Clone)]
pub struct SumoInstall {
    /// The `sumo` binary (the real executable, not a Python wrapper).
    pub sumo: PathBuf,
    /// `netconvert` next to it, or on `PATH`.
    pub netconvert: PathBuf,
    /// `SUMO_HOME` for the child processes, when known.
    pub home: Option<PathBuf>,
    /// E.g. `1.28.0`.
    pub version: String,
    /// How it was found: `--sumo`, `$SUMO_BINARY`, `sumo/.venv` or `PATH`.
    pub found_by: &'static str,
}

impl SumoInstall {
    /// One line for the user: which SUMO, from where.
    pub fn describe(&self) -> String {
        format!(
            "SUMO {} ({}, found by {})",
            self.version,
            self.sumo.display(),
            self.found_by
        )
    }

    /// `sumo-gui` next to `sumo`, if present.
    pub fn gui(&self) -> Option<PathBuf> {
        let p = self.sumo.with_file_name("sumo-gui");
        p.exists().then_some(p)
    }

    pub fn command(&self, bin: &Path) -> Command {
        let mut c = Command::new(bin);
        if let Some(h) = &self.home {
            c.env("SUMO_HOME", h);
        }
        c
    }
}

/// The project's `sumo/` folder (install.sh and its `.venv`):
/// `$CAVSIM_SUMO_DIR` when set, else next to the crate root when run from
/// the source tree, else `./sumo`.
pub fn project_sumo_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CAVSIM_SUMO_DIR").filter(|s| !s.is_empty()) {
        return PathBuf::from(d);
    }
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("sumo");
    if here.is_dir() {
        here
    } else {
        PathBuf::from("sumo")
    }
}

/// The real binary installed by `sumo/install.sh`, if any.
pub fn venv_binary(sumo_dir: &Path) -> Option<PathBuf> {
    let lib = sumo_dir.join(".venv").join("lib");
    let rd = std::fs::read_dir(&lib).ok()?;
    for e in rd.flatten() {
        let p = e
            .path()
            .join("site-packages")
            .join("sumo")
            .join("bin")
            .join("sumo");
        if p.is_file() {
            return Some(p);
        }
    }
    None
}

fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// A pip `eclipse-sumo` entry point is a Python script that starts the real
/// binary as a child: killing the script would orphan SUMO. Resolve it to the
/// binary inside the package.
fn unwrap_python_wrapper(p: &Path) -> PathBuf {
    let Ok(bytes) = std::fs::read(p) else {
        return p.to_path_buf();
    };
    if !bytes.starts_with(b"#!") || bytes.len() > 64 * 1024 {
        return p.to_path_buf();
    }
    let text = String::from_utf8_lossy(&bytes);
    let first = text.lines().next().unwrap_or("");
    let python = first.trim_start_matches("#!").trim();
    if !python.contains("python") || !text.contains("sumo") {
        return p.to_path_buf();
    }
    let out = Command::new(python.split_whitespace().next().unwrap_or(python))
        .args([
            "-c",
            "import sumo, os; print(os.path.join(sumo.SUMO_HOME, 'bin', 'sumo'))",
        ])
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let real = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
            if real.is_file() {
                real
            } else {
                p.to_path_buf()
            }
        }
        _ => p.to_path_buf(),
    }
}

/// `SUMO_HOME` for a binary at `<home>/bin/sumo` when `<home>/data` exists
/// (the pip package), or at `<prefix>/bin/sumo` with `<prefix>/share/sumo/data`
/// (Debian's package, a CMake install): the Python tools live under it.
fn home_of(bin: &Path) -> Option<PathBuf> {
    if let Some(h) = std::env::var_os("SUMO_HOME") {
        return Some(PathBuf::from(h));
    }
    let prefix = bin.parent()?.parent()?;
    [prefix.to_path_buf(), prefix.join("share").join("sumo")]
        .into_iter()
        .find(|home| home.join("data").is_dir())
}

/// How long `sumo --version` may take (a binary that hangs is not SUMO).
const VERSION_TIMEOUT: Duration = Duration::from_secs(30);

/// The standard output of `c`, which must exit within `limit` (it is
/// killed otherwise). Its output is short: it is read after it exits.
fn output_within(c: &mut Command, limit: Duration) -> anyhow::Result<Vec<u8>> {
    let mut child = c.stdout(Stdio::piped()).stderr(Stdio::null()).spawn()?;
    let t0 = Instant::now();
    while child.try_wait()?.is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            bail!("no answer within {} s", limit.as_secs_f64());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut out = Vec::new();
    std::io::Read::read_to_end(child.stdout.as_mut().expect("piped"), &mut out)?;
    Ok(out)
}

/// Ask a binary for its version (`Eclipse SUMO sumo 1.28.0`).
pub fn version_of(bin: &Path, home: Option<&Path>) -> anyhow::Result<String> {
    let mut c = Command::new(bin);
    if let Some(h) = home {
        c.env("SUMO_HOME", h);
    }
    let out = output_within(c.arg("--version"), VERSION_TIMEOUT)
        .with_context(|| format!("cannot run {} --version", bin.display()))?;
    let text = String::from_utf8_lossy(&out);
    let line = text.lines().next().unwrap_or("").trim();
    match line.rsplit(' ').next() {
        Some(v)
            if line.contains("SUMO") && v.chars().next().is_some_and(|c| c.is_ascii_digit()) =>
        {
            Ok(v.to_string())
        }
        _ => bail!(
            "{} does not look like SUMO: `--version` printed {:?}",
            bin.display(),
            line
        ),
    }
}

/// `p` made absolute against the current folder.
fn absolute(p: &Path) -> anyhow::Result<PathBuf> {
    std::path::absolute(p)
        .with_context(|| format!("{}: cannot make the path absolute", p.display()))
}

/// Find SUMO in the documented order. `explicit` is `--sumo PATH`.
pub fn find(explicit: Option<&Path>) -> anyhow::Result<SumoInstall> {
    let sumo_dir = project_sumo_dir();
    let (bin, found_by): (PathBuf, &'static str) = if let Some(p) = explicit {
        if !p.is_file() {
            bail!("--sumo {}: no such file", p.display());
        }
        // SUMO's children run in the output folder: a relative path would
        // no longer name the binary there
        (absolute(p)?, "--sumo")
    } else if let Some(p) = std::env::var_os("SUMO_BINARY").filter(|s| !s.is_empty()) {
        let p = PathBuf::from(p);
        if !p.is_file() {
            bail!("$SUMO_BINARY = {}: no such file", p.display());
        }
        (absolute(&p)?, "$SUMO_BINARY")
    } else if let Some(p) = venv_binary(&sumo_dir) {
        (p, "sumo/.venv")
    } else if let Some(p) = on_path("sumo") {
        (p, "PATH")
    } else {
        bail!(
            "SUMO not found: give --sumo PATH or set $SUMO_BINARY, or add --install to let \
             cavsim install it ({}: eclipse-sumo 1.28.0 from PyPI into {}, about 530 MB; \
             needs python3 with venv)",
            sumo_dir.join("install.sh").display(),
            sumo_dir.join(".venv").display()
        );
    };
    let bin = unwrap_python_wrapper(&bin);
    let home = home_of(&bin);
    let version = version_of(&bin, home.as_deref())?;
    let netconvert = {
        let p = bin.with_file_name("netconvert");
        if p.is_file() {
            p
        } else {
            on_path("netconvert")
                .map(|p| unwrap_python_wrapper(&p))
                .ok_or_else(|| {
                    anyhow::anyhow!("netconvert not found next to {} nor on PATH", bin.display())
                })?
        }
    };
    Ok(SumoInstall {
        sumo: bin,
        netconvert,
        home,
        version,
        found_by,
    })
}

/// Find SUMO, or install it with `sumo/install.sh` (serialised by the
/// script's lock) when it is missing. Used by the tests and `--install`.
pub fn find_or_install(explicit: Option<&Path>) -> anyhow::Result<SumoInstall> {
    if let Ok(s) = find(explicit) {
        return Ok(s);
    }
    let script = project_sumo_dir().join("install.sh");
    if !script.is_file() {
        bail!("SUMO not found and {} is missing", script.display());
    }
    let mut child = Command::new("sh")
        .arg(&script)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot run {}", script.display()))?;
    // pip's progress reaches the user as it comes; the lines are kept for
    // the error message
    let mut said = Vec::new();
    if let Some(err) = child.stderr.take() {
        use std::io::BufRead;
        for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            eprintln!("  {line}");
            said.push(line);
        }
    }
    let status = child.wait().context("waiting for install.sh")?;
    if !status.success() {
        let tail = said.len().saturating_sub(5);
        bail!(
            "SUMO not found and {} could not install it: {}",
            script.display(),
            said[tail..].join("\n").trim()
        );
    }
    find(explicit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_that_hangs_is_killed_at_the_limit() {
        let t0 = Instant::now();
        let mut c = Command::new("sleep");
        c.arg("20");
        let e = output_within(&mut c, Duration::from_millis(200)).unwrap_err();
        assert!(e.to_string().contains("no answer within 0.2 s"), "{e}");
        assert!(t0.elapsed() < Duration::from_secs(5));
        let mut c = Command::new("echo");
        c.arg("Eclipse SUMO sumo 1.28.0");
        assert_eq!(
            output_within(&mut c, VERSION_TIMEOUT).unwrap(),
            b"Eclipse SUMO sumo 1.28.0\n"
        );
    }
}
