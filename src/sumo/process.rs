//! A SUMO child process: started on a free port, its output kept (the last
//! lines for error messages, all of it in `sumo.log`), and killed when the
//! handle is dropped, on Ctrl-C, when cavsim dies (Linux: parent-death
//! signal), and by a watchdog when a TraCI call gets no answer in time.

use super::locate::SumoInstall;
use anyhow::Context;
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::time::{Duration, Instant};

/// Pids of the SUMO children alive now, for the Ctrl-C handler.
static CHILDREN: Mutex<Vec<u32>> = Mutex::new(Vec::new());
static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static HANDLER: Once = Once::new();

/// True once Ctrl-C was pressed during a SUMO run.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// End SUMO's whole process group (it leads its own: `prepare`), so that
/// a wrapper's children go with it.
fn kill_pid(pid: u32) {
    #[cfg(unix)]
    unsafe {
        libc::kill(-(pid as libc::pid_t), libc::SIGKILL);
        libc::kill(pid as libc::pid_t, libc::SIGKILL);
    }
    #[cfg(not(unix))]
    let _ = pid;
}

fn install_ctrlc_handler() {
    HANDLER.call_once(|| {
        // orphans of SUMO's group (its watcher, a wrapper's SUMO) come to
        // cavsim, which reaps them (`Lifeline::release`)
        #[cfg(target_os = "linux")]
        unsafe {
            libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1);
        }
        // best effort: an application may have installed its own handler
        let _ = ctrlc::set_handler(|| {
            INTERRUPTED.store(true, Ordering::SeqCst);
            let pids = CHILDREN.lock().map(|v| v.clone()).unwrap_or_default();
            if pids.is_empty() {
                std::process::exit(130);
            }
            for pid in pids {
                kill_pid(pid);
            }
        });
    });
}

const TAIL_LINES: usize = 40;

/// The last lines SUMO printed.
#[derive(Default)]
struct Tail {
    lines: VecDeque<String>,
}

pub struct SumoProcess {
    child: Child,
    pub pid: u32,
    pub port: u16,
    tail: Arc<Mutex<Tail>>,
    readers: Vec<std::thread::JoinHandle<()>>,
    /// Deadline of the current TraCI call in ms since `epoch`; 0 = none.
    deadline: Arc<AtomicU64>,
    timed_out: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    epoch: Instant,
    pub log: PathBuf,
    /// Dropped with the process: its watcher then ends SUMO's group.
    lifeline: Option<Lifeline>,
}

fn free_port() -> anyhow::Result<u16> {
    let l = TcpListener::bind("127.0.0.1:0").context("cannot find a free TCP port")?;
    Ok(l.local_addr()?.port())
}

fn pipe_reader(
    r: impl std::io::Read + Send + 'static,
    tail: Arc<Mutex<Tail>>,
    log: Arc<Mutex<std::fs::File>>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        for line in BufReader::new(r).lines() {
            let Ok(line) = line else { break };
            if let Ok(mut f) = log.lock() {
                let _ = writeln!(f, "{line}");
            }
            if let Ok(mut t) = tail.lock() {
                if t.lines.len() == TAIL_LINES {
                    t.lines.pop_front();
                }
                t.lines.push_back(line);
            }
        }
    })
}

/// A pipe whose write end only cavsim holds: when cavsim ends, however it
/// ends, the read end sees end-of-file. A watcher forked into SUMO's group
/// waits for that and ends the group, so a wrapper's SUMO goes too (a
/// parent-death signal reaches the direct child only).
#[cfg(target_os = "linux")]
struct Lifeline {
    read: libc::c_int,
    write: libc::c_int,
}

#[cfg(target_os = "linux")]
impl Lifeline {
    fn new() -> anyhow::Result<Lifeline> {
        let mut fds = [0 as libc::c_int; 2];
        // close-on-exec: no other child, nor SUMO after exec, keeps an end
        if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
            anyhow::bail!("cannot create a pipe: {}", std::io::Error::last_os_error());
        }
        Ok(Lifeline {
            read: fds[0],
            write: fds[1],
        })
    }

    /// Close the pipe, which ends the watcher and what is left of SUMO's
    /// `group`, and reap them: SUMO (reaped already) left them to cavsim,
    /// the subreaper, as a container's init might never reap them.
    fn release(self, group: u32) {
        drop(self);
        loop {
            let r = unsafe { libc::waitpid(-(group as libc::pid_t), std::ptr::null_mut(), 0) };
            let again =
                r < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted;
            if r <= 0 && !again {
                break;
            }
        }
    }

    /// In the child before exec: fork the watcher, which keeps only the
    /// read end, blocks until end-of-file and then kills its process group
    /// (SUMO's, itself included). Only async-signal-safe calls.
    fn fork_watcher(read: libc::c_int) {
        unsafe {
            if libc::fork() != 0 {
                return; // the child goes on to exec SUMO; a failed fork: no watcher
            }
            for fd in 0..read {
                libc::close(fd);
            }
            if libc::syscall(libc::SYS_close_range, read + 1, libc::c_uint::MAX, 0) != 0 {
                for fd in read + 1..4096 {
                    libc::close(fd);
                }
            }
            let mut b = 0u8;
            while libc::read(read, (&mut b as *mut u8).cast(), 1) < 0
                && *libc::__errno_location() == libc::EINTR
            {}
            libc::kill(0, libc::SIGKILL);
            libc::_exit(0);
        }
    }
}

#[cfg(target_os = "linux")]
impl Drop for Lifeline {
    fn drop(&mut self) {
        unsafe {
            libc::close(self.read);
            libc::close(self.write);
        }
    }
}

#[cfg(not(target_os = "linux"))]
struct Lifeline;

#[cfg(not(target_os = "linux"))]
impl Lifeline {
    fn new() -> anyhow::Result<Lifeline> {
        Ok(Lifeline)
    }

    fn release(self, _group: u32) {}
}

fn prepare(cmd: &mut Command, _line: &Lifeline) {
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // a group of its own, ended whole (`kill_pid`); Ctrl-C reaches it
        // through cavsim's handler
        cmd.process_group(0);
    }
    #[cfg(target_os = "linux")]
    unsafe {
        use std::os::unix::process::CommandExt;
        let read = _line.read;
        // runs after the child joined its group (std sets the group first)
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Lifeline::fork_watcher(read);
            Ok(())
        });
    }
}

impl SumoProcess {
    /// Start `bin` (sumo or sumo-gui) in `dir` with `args`; with `traci`,
    /// also `--remote-port` on a free port. Output goes to `dir/sumo.log`.
    pub fn start(
        sumo: &SumoInstall,
        bin: &Path,
        dir: &Path,
        args: &[String],
        traci: bool,
    ) -> anyhow::Result<SumoProcess> {
        install_ctrlc_handler();
        let log_path = dir.join("sumo.log");
        let log = std::fs::File::create(&log_path)
            .with_context(|| format!("cannot create {}", log_path.display()))?;
        let log = Arc::new(Mutex::new(log));
        let port = if traci { free_port()? } else { 0 };
        let mut cmd = sumo.command(bin);
        cmd.current_dir(dir).args(args);
        if traci {
            cmd.args(["--remote-port", &port.to_string(), "--num-clients", "1"]);
        }
        let lifeline = Lifeline::new()?;
        prepare(&mut cmd, &lifeline);
        // register before the child exists so that Ctrl-C cannot miss it
        let mut reg = CHILDREN.lock().unwrap_or_else(|e| e.into_inner());
        let mut child = cmd
            .spawn()
            .with_context(|| format!("cannot start {}", bin.display()))?;
        let pid = child.id();
        reg.push(pid);
        drop(reg);
        let tail = Arc::new(Mutex::new(Tail::default()));
        let mut readers = Vec::new();
        if let Some(out) = child.stdout.take() {
            readers.push(pipe_reader(out, tail.clone(), log.clone()));
        }
        if let Some(err) = child.stderr.take() {
            readers.push(pipe_reader(err, tail.clone(), log.clone()));
        }
        let deadline = Arc::new(AtomicU64::new(0));
        let timed_out = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let epoch = Instant::now();
        {
            let (deadline, timed_out, stop) = (deadline.clone(), timed_out.clone(), stop.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(25));
                    let d = deadline.load(Ordering::SeqCst);
                    if d != 0 && epoch.elapsed().as_millis() as u64 > d {
                        timed_out.store(true, Ordering::SeqCst);
                        kill_pid(pid);
                        break;
                    }
                }
            });
        }
        Ok(SumoProcess {
            child,
            pid,
            port,
            tail,
            readers,
            deadline,
            timed_out,
            stop,
            epoch,
            log: log_path,
            lifeline: Some(lifeline),
        })
    }

    /// Give the next blocking exchange with SUMO at most `t`; past it the
    /// watchdog kills SUMO, which ends the read with an error.
    pub fn arm(&self, t: Duration) {
        let at = self.epoch.elapsed() + t;
        self.deadline
            .store(at.as_millis().max(1) as u64, Ordering::SeqCst);
    }

    pub fn disarm(&self) {
        self.deadline.store(0, Ordering::SeqCst);
    }

    pub fn timed_out(&self) -> bool {
        self.timed_out.load(Ordering::SeqCst)
    }

    /// The exit status if SUMO has ended.
    pub fn exited(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// SUMO's last lines of output, for an error message.
    pub fn last_messages(&self) -> String {
        // give the reader threads a moment to drain a dying process's pipes
        std::thread::sleep(Duration::from_millis(50));
        let t = self
            .tail
            .lock()
            .map(|t| t.lines.clone())
            .unwrap_or_default();
        if t.is_empty() {
            "(SUMO printed nothing)".into()
        } else {
            t.iter()
                .map(|l| format!("  | {l}"))
                .collect::<Vec<_>>()
                .join("\n")
        }
    }

    /// Why SUMO is gone or unresponsive, with its last messages.
    pub fn failure(&mut self, what: &str) -> anyhow::Error {
        if interrupted() {
            return anyhow::anyhow!("interrupted (Ctrl-C) {what}; SUMO was stopped");
        }
        std::thread::sleep(Duration::from_millis(50));
        let status = self.exited();
        let why = if self.timed_out() {
            "SUMO did not answer in time and was killed".to_string()
        } else {
            match status {
                Some(s) => format!("SUMO exited ({s})"),
                None => "the connection to SUMO failed".to_string(),
            }
        };
        anyhow::anyhow!(
            "{why} {what}. SUMO's last messages (full log: {}):\n{}",
            self.log.display(),
            self.last_messages()
        )
    }

    /// Wait for a SUMO run without TraCI to end (at most `limit`).
    pub fn wait(mut self, limit: Duration) -> anyhow::Result<()> {
        self.arm(limit);
        let st = self.child.wait().context("waiting for SUMO")?;
        self.disarm();
        for r in self.readers.drain(..) {
            let _ = r.join();
        }
        if !st.success() {
            return Err(self.failure("before the end of the run"));
        }
        Ok(())
    }

    fn kill(&mut self) {
        if self.exited().is_none() {
            kill_pid(self.pid);
        }
        let _ = self.child.wait();
        if let Some(line) = self.lifeline.take() {
            line.release(self.pid);
        }
        self.stop.store(true, Ordering::SeqCst);
        if let Ok(mut reg) = CHILDREN.lock() {
            reg.retain(|&p| p != self.pid);
        }
    }
}

impl Drop for SumoProcess {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Run SUMO on a configuration to its end without TraCI.
pub fn run_plain(sumo: &SumoInstall, cfg: &Path, limit: Duration) -> anyhow::Result<()> {
    let dir = cfg.parent().unwrap_or(Path::new("."));
    let name = cfg
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let p = SumoProcess::start(sumo, &sumo.sumo, dir, &["-c".into(), name], false)?;
    p.wait(limit)
}
