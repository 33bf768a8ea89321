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

/// As [`spawn`], the child kept on `cpu` if given.
pub fn spawn_on(
    dir: &Path,
    binary: &str,
    args: &[String],
    cpu: Option<usize>,
) -> Result<Child, LaunchError> {
    spawn_logged(dir, binary, args, Stdio::inherit(), cpu)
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
                affinity::set(&affinity::of(&[c]));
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
    if let Some(set) = affinity::get() {
        return (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
            .collect();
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

/// Lockstep runs of at most this many agents keep world-sim, the tracker and the agents on one
/// CPU: each of their wake-ups hands the step on to the next process, and on this kind of
/// machine (a VM) waking a process on the other CPU costs 35 us, on the same one a few. From
/// about 8 agents on, the agents' work needs both CPUs more than it saves on wake-ups.
pub const ONE_CPU_AGENTS: usize = 6;

/// Where a run's processes go: world-sim, the tracker and the agents on `children`, the
/// launcher (which takes in every step, but is woken only every few) on `launcher`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Placement {
    pub children: usize,
    pub launcher: Vec<usize>,
}

/// The placement of a run of `agents` agents, from the CPUs this process may use and the one
/// it is on (the scheduler's choice, which spreads runs started side by side); `None`: leave
/// it to the scheduler (realtime, too many agents, a single CPU).
pub fn placement(
    lockstep: bool,
    agents: usize,
    allowed: &[usize],
    here: Option<usize>,
) -> Option<Placement> {
    if !lockstep || agents > ONE_CPU_AGENTS || allowed.len() < 2 {
        return None;
    }
    let children = here.filter(|c| allowed.contains(c)).unwrap_or(allowed[0]);
    let launcher = allowed.iter().copied().filter(|&c| c != children).collect();
    Some(Placement { children, launcher })
}

/// The CPU this thread is running on.
pub fn current_cpu() -> Option<usize> {
    #[cfg(target_os = "linux")]
    {
        let c = unsafe { libc::sched_getcpu() };
        if c >= 0 {
            return Some(c as usize);
        }
    }
    None
}

/// This thread kept on `cpus` until the guard is dropped, when it gets its CPUs back.
pub struct Pinned {
    #[cfg(target_os = "linux")]
    before: libc::cpu_set_t,
}

/// Keeps this thread on `cpus` (best effort: `None` if the OS refuses).
#[cfg(target_os = "linux")]
pub fn pin_this_thread(cpus: &[usize]) -> Option<Pinned> {
    let before = affinity::get()?;
    affinity::set(&affinity::of(cpus)).then_some(Pinned { before })
}

/// Keeps this thread on `cpus`: not on this OS.
#[cfg(not(target_os = "linux"))]
pub fn pin_this_thread(_cpus: &[usize]) -> Option<Pinned> {
    None
}

impl Drop for Pinned {
    fn drop(&mut self) {
        #[cfg(target_os = "linux")]
        affinity::set(&self.before);
    }
}

/// The calling thread's CPU set (Linux).
#[cfg(target_os = "linux")]
mod affinity {
    const SIZE: usize = core::mem::size_of::<libc::cpu_set_t>();

    /// The set of `cpus`.
    pub fn of(cpus: &[usize]) -> libc::cpu_set_t {
        let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
        cpus.iter()
            .for_each(|&c| unsafe { libc::CPU_SET(c, &mut set) });
        set
    }

    /// This thread's set, or `None` if the OS will not tell.
    pub fn get() -> Option<libc::cpu_set_t> {
        let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
        (unsafe { libc::sched_getaffinity(0, SIZE, &mut set) } == 0).then_some(set)
    }

    /// Sets this thread's set; false if the OS refuses. One system call: safe between fork
    /// and exec.
    pub fn set(set: &libc::cpu_set_t) -> bool {
        unsafe { libc::sched_setaffinity(0, SIZE, set) == 0 }
    }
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

/// Asks every child to stop (SIGTERM) and waits for them to end while they do: SIGKILLs the
/// rest once none has ended for `grace` (or after 8 graces in all), and reaps them all, so
/// none is left as a zombie. Hundreds of agents on a loaded machine take longer than one
/// `grace` to take down their ports between them; one killed while iceoryx2 removes a
/// service it was the last to hold leaves that service's files behind for good.
pub fn stop_all(children: &mut [Child], grace: Duration) {
    for c in children.iter_mut() {
        if matches!(c.try_wait(), Ok(None)) {
            signal(c, libc::SIGTERM);
        }
    }
    let began = Instant::now();
    let mut ended_at = began;
    let mut running: Vec<&mut Child> = children.iter_mut().collect();
    while !running.is_empty() && ended_at.elapsed() < grace && began.elapsed() < grace * STOP_GRACES
    {
        let before = running.len();
        running.retain_mut(|c| matches!(c.try_wait(), Ok(None)));
        if running.len() < before {
            ended_at = Instant::now();
        }
        if !running.is_empty() {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    for c in running {
        let _ = c.kill();
        let _ = c.wait();
    }
}

/// Most graces [`stop_all`] waits for children that keep ending.
const STOP_GRACES: u32 = 8;

/// The peak resident memory of child `pid`, bytes, if it has exited and is not reaped yet
/// (the kernel's `ru_maxrss`): a process that ends at the run's end (the tracker, as soon as
/// world-sim has) has no /proc figures left. Leaves the child to be reaped (`WNOWAIT`).
pub fn exited_peak_rss(pid: u32) -> Option<u64> {
    peak_rss_by_waitid(pid, libc::WNOHANG)
}

/// The peak resident memory of child `pid`, bytes, once it has exited: waits for that. Only
/// for a child on its way out (its memory already gone from /proc, not yet a zombie), which
/// takes microseconds. Leaves the child to be reaped.
pub fn exiting_peak_rss(pid: u32) -> Option<u64> {
    peak_rss_by_waitid(pid, 0)
}

fn peak_rss_by_waitid(pid: u32, flags: libc::c_int) -> Option<u64> {
    // SAFETY: waitid with pointers to two zeroed structs of the kernel's layout; it only
    // writes them. Linux's waitid takes the rusage that glibc's wrapper leaves out.
    unsafe {
        let mut info: libc::siginfo_t = std::mem::zeroed();
        let mut usage: libc::rusage = std::mem::zeroed();
        let r = libc::syscall(
            libc::SYS_waitid,
            libc::P_PID,
            pid as libc::id_t,
            &mut info as *mut libc::siginfo_t,
            libc::WEXITED | libc::WNOWAIT | flags,
            &mut usage as *mut libc::rusage,
        );
        (r == 0 && info.si_pid() != 0).then(|| usage.ru_maxrss.max(0) as u64 * 1024)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exited_childs_peak_memory_is_read_and_it_can_still_be_reaped() {
        let mut running = Command::new("sleep")
            .arg("30")
            .spawn()
            .expect("sleep starts");
        assert_eq!(exited_peak_rss(running.id()), None, "still running");
        let _ = running.kill();
        let _ = running.wait();
        let mut done = Command::new("true").spawn().expect("true starts");
        let start = Instant::now();
        let peak = loop {
            if let Some(b) = exited_peak_rss(done.id()) {
                break b;
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "watchdog: never exited"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        // A process maps at least its binary and libc: more than a page, far less than a GB.
        assert!((4096..1 << 30).contains(&peak), "{peak}");
        // Left to be reaped: its status is still there.
        assert!(done.wait().expect("reaped").success());
        assert_eq!(exited_peak_rss(done.id()), None, "reaped");
    }

    #[test]
    fn an_exiting_childs_peak_memory_is_waited_for_and_it_can_still_be_reaped() {
        let mut done = Command::new("true").spawn().expect("true starts");
        let peak = exiting_peak_rss(done.id()).expect("it exits");
        assert!((4096..1 << 30).contains(&peak), "{peak}");
        assert!(done.wait().expect("reaped").success());
        assert_eq!(
            exiting_peak_rss(done.id()),
            None,
            "reaped: nothing to wait for"
        );
    }

    /// A child that ignores SIGTERM and ends by itself after `s` seconds; returned once it
    /// ignores it.
    fn ending_after(s: &str) -> Child {
        use std::io::BufRead;
        let mut c = Command::new("sh")
            .args([
                "-c",
                &format!("trap '' TERM; echo ignoring; exec sleep {s}"),
            ])
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("sh starts");
        let mut line = String::new();
        let out = c.stdout.take().expect("piped");
        std::io::BufReader::new(out)
            .read_line(&mut line)
            .expect("reads");
        assert_eq!(line.trim(), "ignoring");
        c
    }

    #[test]
    fn children_that_keep_ending_are_waited_for_and_one_that_hangs_is_killed() {
        // One a second for 3 s against a grace of 1.5 s: each ends before the next grace is
        // up, so all end by themselves (a single grace would have killed the last two).
        let mut keep_ending: Vec<Child> = ["1", "2", "3"].map(ending_after).into();
        stop_all(&mut keep_ending, Duration::from_millis(1500));
        for mut c in keep_ending {
            assert!(c.wait().expect("reaped").success(), "ended by itself");
        }
        // One that would take 60 s: killed once nothing has ended for the grace.
        let mut hangs = vec![ending_after("60"), ending_after("0")];
        stop_all(&mut hangs, Duration::from_millis(300));
        let [mut slow, mut quick]: [Child; 2] = hangs.try_into().expect("two");
        assert!(quick.wait().expect("reaped").success());
        let killed = slow.wait().expect("reaped");
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(killed.signal(), Some(libc::SIGKILL));
    }

    #[test]
    fn the_next_job_goes_to_the_least_busy_cpu() {
        assert_eq!(least_busy_cpu(&[], &[]), None);
        assert_eq!(least_busy_cpu(&[0, 1], &[]), Some(0));
        assert_eq!(least_busy_cpu(&[0, 1], &[0]), Some(1));
        assert_eq!(least_busy_cpu(&[0, 1], &[0, 1]), Some(0));
        assert_eq!(least_busy_cpu(&[2, 5, 7], &[2, 5, 2]), Some(7));
    }

    #[test]
    fn few_lockstep_agents_share_a_cpu_and_the_launcher_goes_elsewhere() {
        let p = placement(true, 3, &[0, 1], Some(1)).expect("placed");
        assert_eq!(p.children, 1);
        assert_eq!(p.launcher, vec![0]);
        assert_eq!(
            placement(true, ONE_CPU_AGENTS, &[2, 5, 7], Some(5)),
            Some(Placement {
                children: 5,
                launcher: vec![2, 7]
            })
        );
        // On a CPU it may not use (or none known): the first it may.
        assert_eq!(
            placement(true, 3, &[2, 3], Some(0)).map(|p| p.children),
            Some(2)
        );
        assert_eq!(
            placement(true, 3, &[2, 3], None).map(|p| p.children),
            Some(2)
        );
        // Realtime, many agents, one CPU (a sweep's trial): the scheduler decides.
        assert_eq!(placement(false, 3, &[0, 1], Some(0)), None);
        assert_eq!(placement(true, ONE_CPU_AGENTS + 1, &[0, 1], Some(0)), None);
        assert_eq!(placement(true, 3, &[0], Some(0)), None);
    }

    #[test]
    fn a_pinned_thread_gets_its_cpus_back() {
        let before = allowed_cpus();
        let here = current_cpu().expect("linux tells the cpu");
        {
            let _pin = pin_this_thread(&[here]).expect("may pin to its own cpu");
            assert_eq!(allowed_cpus(), vec![here]);
        }
        assert_eq!(allowed_cpus(), before);
    }

    #[test]
    fn this_process_may_run_somewhere() {
        let cpus = allowed_cpus();
        assert!(!cpus.is_empty());
        assert!(cpus.len() <= std::thread::available_parallelism().map_or(1024, |n| n.get()));
    }
}
