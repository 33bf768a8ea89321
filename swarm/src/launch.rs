//! Starting, killing and reaping the processes of a run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// What went wrong starting a process.
#[derive(Debug)]
pub enum LaunchError {
    /// The binary is not where the launcher looked.
    Missing(PathBuf),
    /// The OS refused to start it.
    Spawn { binary: PathBuf, reason: String },
}

impl std::fmt::Display for LaunchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LaunchError::Missing(p) => write!(
                f,
                "cannot find {} (build the workspace: cargo build --release)",
                p.display()
            ),
            LaunchError::Spawn { binary, reason } => {
                write!(f, "cannot start {}: {reason}", binary.display())
            }
        }
    }
}

impl std::error::Error for LaunchError {}

/// Where the other binaries are: `SWARM_BIN_DIR`, or beside this executable.
pub fn bin_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SWARM_BIN_DIR") {
        return PathBuf::from(d);
    }
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Starts `binary` from `dir` with `args`. The child gets SIGTERM if the launcher dies, so a
/// launcher killed with SIGKILL leaves no process behind.
pub fn spawn(dir: &Path, binary: &str, args: &[String]) -> Result<Child, LaunchError> {
    spawn_logged(dir, binary, args, Stdio::inherit())
}

/// As [`spawn`], with the child's stderr going to `stderr` (a log file, say).
pub fn spawn_logged(
    dir: &Path,
    binary: &str,
    args: &[String],
    stderr: Stdio,
) -> Result<Child, LaunchError> {
    let path = dir.join(binary);
    if !path.is_file() {
        return Err(LaunchError::Missing(path));
    }
    let mut cmd = Command::new(&path);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr);
    #[cfg(target_os = "linux")]
    unsafe {
        use std::os::unix::process::CommandExt;
        let parent = libc::getpid();
        cmd.pre_exec(move || {
            // Between fork and exec: only async-signal-safe calls.
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died before prctl took effect.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    cmd.spawn().map_err(|e| LaunchError::Spawn {
        binary: path,
        reason: e.to_string(),
    })
}

/// Sends `signal` to a child that has not been reaped.
pub fn signal(child: &Child, signal: i32) {
    unsafe {
        libc::kill(child.id() as libc::pid_t, signal);
    }
}

/// Waits up to `grace` for a child to end by itself, then SIGKILLs it; reaps it.
pub fn wait_or_kill(
    child: &mut Child,
    grace: Duration,
) -> std::io::Result<std::process::ExitStatus> {
    let until = Instant::now() + grace;
    while Instant::now() < until {
        if let Some(s) = child.try_wait()? {
            return Ok(s);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    child.wait()
}

/// Asks every child to stop (SIGTERM), gives them `grace` to do so, then SIGKILLs the rest;
/// reaps them all, so none is left as a zombie.
pub fn stop_all(children: &mut [Child], grace: Duration) {
    for c in children.iter_mut() {
        if matches!(c.try_wait(), Ok(None)) {
            signal(c, libc::SIGTERM);
        }
    }
    let until = Instant::now() + grace;
    let mut running: Vec<&mut Child> = children.iter_mut().collect();
    while !running.is_empty() && Instant::now() < until {
        running.retain_mut(|c| matches!(c.try_wait(), Ok(None)));
        if !running.is_empty() {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    for c in running {
        let _ = c.kill();
        let _ = c.wait();
    }
}
