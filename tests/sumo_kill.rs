//! A SUMO that dies or hangs mid-run, Ctrl-C, and a killed cavsim: clear
//! errors, partial trajectories on disk, no orphaned SUMO (Linux: /proc).
#![cfg(target_os = "linux")]

mod sumo_support;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use sumo_support::*;

/// Whether a process with this pid exists; a zombie is dead for our purposes.
fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(s) => !s
            .rsplit(')')
            .next()
            .is_some_and(|r| r.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// The first child of `parent` whose name (`comm`) and command line pass
/// `ok`, waited for up to 30 s; `what` names it in the panic.
fn child_where(parent: u32, what: &str, ok: impl Fn(&str, &str) -> bool) -> u32 {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        for e in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
                continue;
            };
            let (head, rest) = stat.split_at(stat.rfind(')').unwrap());
            let ppid: u32 = rest[2..]
                .split_whitespace()
                .nth(1)
                .unwrap()
                .parse()
                .unwrap();
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            if ppid == parent && ok(head, &String::from_utf8_lossy(&cmd)) {
                return pid;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("no {what} child of {parent} appeared");
}

/// The SUMO child of `parent`: the TraCI server, not the `sumo --version`
/// probe before it.
fn sumo_child(parent: u32) -> u32 {
    child_where(parent, "SUMO", |comm, cmd| {
        comm.contains("(sumo") && cmd.contains("--remote-port")
    })
}

/// The first child of `parent` whose command line contains `arg`.
fn child_with(parent: u32, arg: &str) -> u32 {
    child_where(parent, arg, |_, cmd| cmd.contains(arg))
}

fn signal(pid: u32, sig: i32) {
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

fn wait_gone(pid: u32, limit: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if !alive(pid) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// cavsim coupling the one-CAV ring for a long time (30 000 steps).
fn start_long_couple(dir: &Path, extra: &[&str]) -> Child {
    let sumo = sumo().unwrap();
    let p = scenario_variant(dir, "idm_ring_one_cav.toml", |t| {
        t.replace("duration = 300.0", "duration = 3000.0")
    });
    Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["sumo", "couple"])
        .arg(&p)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--sumo")
        .arg(&sumo.sumo)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(child: Child, limit: Duration) -> (bool, String) {
    let pid = child.id();
    let t0 = Instant::now();
    let waiter = std::thread::spawn(move || child.wait_with_output().unwrap());
    while !waiter.is_finished() {
        if t0.elapsed() > limit {
            signal(pid, libc::SIGKILL);
            panic!("cavsim did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = waiter.join().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Rows of the partial trajectories, which must exist.
fn partial_rows(dir: &Path) -> usize {
    let p = dir.join("out").join("coupled_trajectories.csv");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(text.starts_with("t,id,x,v\n"));
    text.lines().count() - 1
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn killing_sumo_mid_run_gives_a_clear_error_and_keeps_the_rows() {
    if sumo().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let child = start_long_couple(dir.path(), &[]);
    let sumo_pid = sumo_child(child.id());
    std::thread::sleep(Duration::from_millis(1500));
    signal(sumo_pid, libc::SIGKILL);
    let (ok, err) = finish(child, Duration::from_secs(30));

    assert!(!ok, "cavsim must fail when SUMO dies");
    assert!(err.contains("SUMO exited"), "{err}");
    assert!(err.contains("last messages"), "{err}");
    assert!(err.contains("coupled_trajectories.csv"), "{err}");
    let rows = partial_rows(dir.path());
    assert!(rows > 22 * 10 && rows < 22 * 30001, "{rows} rows");
    assert_eq!(rows % 22, 0, "whole records only");
    assert!(!alive(sumo_pid));
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn a_hanging_sumo_is_killed_after_the_timeout() {
    if sumo().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let child = start_long_couple(dir.path(), &["--timeout", "1"]);
    let sumo_pid = sumo_child(child.id());
    std::thread::sleep(Duration::from_millis(1500));
    signal(sumo_pid, libc::SIGSTOP);
    let t0 = Instant::now();
    let (ok, err) = finish(child, Duration::from_secs(30));
    assert!(!ok);
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    assert!(err.contains("did not answer in time"), "{err}");
    assert!(partial_rows(dir.path()) > 0);
    assert!(
        wait_gone(sumo_pid, Duration::from_secs(5)),
        "SUMO left running"
    );
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn ctrl_c_stops_sumo_and_keeps_the_rows() {
    if sumo().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let child = start_long_couple(dir.path(), &[]);
    let pid = child.id();
    let sumo_pid = sumo_child(pid);
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid, libc::SIGINT);
    let (ok, err) = finish(child, Duration::from_secs(30));
    assert!(!ok);
    assert!(err.contains("interrupted"), "{err}");
    assert!(partial_rows(dir.path()) > 0);
    assert!(
        wait_gone(sumo_pid, Duration::from_secs(5)),
        "SUMO left running"
    );
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn raw_client_handles_a_dead_and_a_hanging_sumo() {
    if sumo().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let child = start_long_couple(dir.path(), &["--client", "raw"]);
    let sumo_pid = sumo_child(child.id());
    std::thread::sleep(Duration::from_millis(1500));
    signal(sumo_pid, libc::SIGKILL);
    let (ok, err) = finish(child, Duration::from_secs(30));
    assert!(
        !ok && err.contains("SUMO exited") && err.contains("last messages"),
        "{err}"
    );
    assert!(partial_rows(dir.path()) > 0);

    let dir = tempfile::tempdir().unwrap();
    let child = start_long_couple(dir.path(), &["--client", "raw", "--timeout", "1"]);
    let sumo_pid = sumo_child(child.id());
    std::thread::sleep(Duration::from_millis(1500));
    signal(sumo_pid, libc::SIGSTOP);
    let (ok, err) = finish(child, Duration::from_secs(30));
    assert!(!ok && err.contains("did not answer in time"), "{err}");
    assert!(
        wait_gone(sumo_pid, Duration::from_secs(5)),
        "SUMO left running"
    );
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn a_killed_cavsim_takes_sumo_with_it() {
    if sumo().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut child = start_long_couple(dir.path(), &[]);
    let sumo_pid = sumo_child(child.id());
    std::thread::sleep(Duration::from_millis(500));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        wait_gone(sumo_pid, Duration::from_secs(5)),
        "orphaned SUMO {sumo_pid}"
    );
}

/// A shell script named `sumo` that starts the real SUMO as its child (not
/// `exec`), with `netconvert` next to it, as site wrappers do.
fn wrapper_install(dir: &Path) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let real = sumo().unwrap();
    let bin = dir.join("wrap");
    std::fs::create_dir_all(&bin).unwrap();
    let home = real
        .home
        .as_ref()
        .map(|h| format!("export SUMO_HOME='{}'\n", h.display()))
        .unwrap_or_default();
    let script = format!(
        "#!/bin/sh\n{home}'{}' \"$@\" &\nwait\n",
        real.sumo.display()
    );
    let p = bin.join("sumo");
    std::fs::write(&p, script).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::os::unix::fs::symlink(&real.netconvert, bin.join("netconvert")).unwrap();
    p
}

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn a_killed_cavsim_takes_a_wrapped_sumo_with_it() {
    if sumo().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let wrapper = wrapper_install(dir.path());
    // `compare` runs SUMO without TraCI: no closed socket would end it
    let p = scenario_variant(dir.path(), "idm_ring.toml", |t| {
        t.replace("duration = 300.0", "duration = 30000.0")
    });
    let mut child = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .args(["sumo", "compare"])
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("out"))
        .arg("--sumo")
        .arg(&wrapper)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // the script that runs the configuration, not the `--version` probe
    let script = child_with(child.id(), ".sumocfg");
    let real = child_with(script, ".sumocfg");
    std::thread::sleep(Duration::from_millis(500));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        wait_gone(real, Duration::from_secs(5)),
        "SUMO {real} outlived cavsim and its wrapper"
    );
}
