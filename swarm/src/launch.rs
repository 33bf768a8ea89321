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
    spawn_logged(dir, binary, args, Stdio::inherit(), None)
}

/// As [`spawn`], with the child's stderr going to `stderr` (a log file, say), and, with
/// `cpu`, the child and everything it starts kept on that CPU.
pub fn spawn_logged(
    dir: &Path,
    binary: &str,
    args: &[String],
    stderr: Stdio,
    cpu: Option<usize>,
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
            if let Some(c) = cpu {
                // Best effort: a CPU taken away meanwhile leaves the child where it was.
                let mut set: libc::cpu_set_t = core::mem::zeroed();
                libc::CPU_SET(c, &mut set);
                libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set);
            }
            Ok(())
        });
    }
    cmd.spawn().map_err(|e| LaunchError::Spawn {
        binary: path,
        reason: e.to_string(),
    })
}

/// The CPUs this process may run on (empty if that cannot be told).
pub fn allowed_cpus() -> Vec<usize> {
    #[cfg(target_os = "linux")]
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        if libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0 {
            return (0..libc::CPU_SETSIZE as usize)
                .filter(|&c| libc::CPU_ISSET(c, &set))
                .collect();
        }
    }
    vec![]
}

/// The CPU for the next job: the one of `cpus` running the fewest of `busy` (the CPUs of the
/// jobs under way), the first of equals; `None` without CPUs.
pub fn least_busy_cpu(cpus: &[usize], busy: &[usize]) -> Option<usize> {
    cpus.iter()
        .copied()
        .min_by_key(|c| busy.iter().filter(|b| *b == c).count())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_next_job_goes_to_the_least_busy_cpu() {
        assert_eq!(least_busy_cpu(&[], &[]), None);
        assert_eq!(least_busy_cpu(&[0, 1], &[]), Some(0));
        assert_eq!(least_busy_cpu(&[0, 1], &[0]), Some(1));
        assert_eq!(least_busy_cpu(&[0, 1], &[0, 1]), Some(0));
        assert_eq!(least_busy_cpu(&[2, 5, 7], &[2, 5, 2]), Some(7));
    }

    #[test]
    fn this_process_may_run_somewhere() {
        let cpus = allowed_cpus();
        assert!(!cpus.is_empty());
        assert!(cpus.len() <= std::thread::available_parallelism().map_or(1024, |n| n.get()));
    }
}
