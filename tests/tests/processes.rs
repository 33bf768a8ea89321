//! A realtime run is separate processes; SIGTERM or SIGINT to the launcher ends every child,
//! leaves no iceoryx2 resource, and still writes the report.

use std::os::unix::process::CommandExt;
use std::process::Child;
use std::time::{Duration, Instant};
use swarm_tests::{leftovers, processes_with, start_swarm, unique, wait_with_watchdog};

/// Starts `swarm run scenarios/open.toml` in realtime under run id `id`, output in `out`.
fn start_realtime_run(id: &str, out: &std::path::Path) -> Child {
    let out = out.display().to_string();
    start_swarm(&[
        "run",
        "scenarios/open.toml",
        "--set",
        "mode=realtime",
        "--out",
        &out,
        "--run-id",
        id,
        "--quiet",
    ])
}

/// Waits (a minute at most) until the launcher and its 5 children of run `id` are up.
fn wait_for_all_six(id: &str) {
    let start = Instant::now();
    while processes_with(id).len() < 6 && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn exited_0(o: &std::process::Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Checks that no process or iceoryx2 resource of run `id` is left; its report.
fn nothing_left_but_the_report(id: &str, out: &std::path::Path) -> serde_json::Value {
    let left = processes_with(id);
    assert!(left.is_empty(), "processes left: {left:?}");
    let left = leftovers(id);
    assert!(left.is_empty(), "iceoryx2 resources left: {left:?}");
    swarm_tests::read_json(&out.join("report.json"))
}

fn interrupted_realtime_run(signal: i32, tag: &str) {
    let (id, out) = unique(tag);
    let child = start_realtime_run(&id, &out);
    // Wait (with a watchdog) until the robots have been assigned: every process is up.
    let start = Instant::now();
    let mut procs = vec![];
    while start.elapsed() < Duration::from_secs(60) {
        procs = processes_with(&id)
            .into_iter()
            .filter(|p| p.0 != child.id())
            .collect();
        if procs.len() == 5 {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let names: Vec<&str> = procs.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(
        procs.len(),
        5,
        "expected world-sim, tracker-emulator and 3 agents: {procs:?}"
    );
    for n in ["world-sim", "tracker-emulator", "robot-agent"] {
        assert!(names.contains(&n), "{n} is not its own process: {names:?}");
    }
    let mut pids: Vec<u32> = procs.iter().map(|p| p.0).collect();
    pids.push(child.id());
    pids.sort_unstable();
    pids.dedup();
    assert_eq!(pids.len(), 6, "six distinct processes");
    std::thread::sleep(Duration::from_secs(2));
    unsafe {
        libc::kill(child.id() as i32, signal);
    }
    let o = wait_with_watchdog(child, Duration::from_secs(30));
    exited_0(&o);
    let report = nothing_left_but_the_report(&id, &out);
    assert_eq!(report["mode"], "realtime");
    assert_eq!(report["ended_by"], "interrupted");
    assert!(report["sim_time_s"].as_f64().unwrap() > 1.0);
    // Counted by world-sim against the wall clock: at most one a robot a step.
    let steps = report["steps"].as_u64().unwrap();
    assert!(report["missed_step_deadlines"].as_u64().unwrap() <= 3 * steps);
    assert!(report["late_world_steps"].as_u64().unwrap() <= steps);
}

#[test]
fn sigterm_ends_a_realtime_run_cleanly() {
    interrupted_realtime_run(libc::SIGTERM, "sigterm");
}

#[test]
fn sigint_ends_a_realtime_run_cleanly() {
    interrupted_realtime_run(libc::SIGINT, "sigint");
}

#[test]
fn a_run_after_a_sigkilled_launcher_starts_cleanly() {
    let (id, out) = unique("sigkill");
    let child = start_realtime_run(&id, &out);
    wait_for_all_six(&id);
    std::thread::sleep(Duration::from_secs(1));
    unsafe {
        libc::kill(child.id() as i32, libc::SIGKILL);
    }
    let _ = wait_with_watchdog(child, Duration::from_secs(10));
    // The children get SIGTERM when the launcher dies (PDEATHSIG) and end by themselves.
    let start = Instant::now();
    while !processes_with(&id).is_empty() && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        processes_with(&id).is_empty(),
        "children outlived a SIGKILLed launcher: {:?}",
        processes_with(&id)
    );
    // The next run starts, completes, and cleans up what the killed launcher left.
    let (r, next, _) = swarm_tests::run_report("scenarios/open.toml", "after-sigkill", &[]);
    assert_eq!(r["completed"], true);
    assert!(leftovers(&next).is_empty());
    assert!(
        leftovers(&id).is_empty(),
        "the killed run's resources were not cleaned up: {:?}",
        leftovers(&id)
    );
}

/// SIGKILLs the run's `victim` process once the run is going; the launcher must stop every
/// other process, write the report and exit 1 naming what died.
fn run_losing(victim: &str, tag: &str) {
    let (id, out) = unique(tag);
    let child = start_realtime_run(&id, &out);
    wait_for_all_six(&id);
    std::thread::sleep(Duration::from_secs(1));
    let pid = processes_with(&id)
        .into_iter()
        .find(|(_, n)| n == victim)
        .unwrap_or_else(|| panic!("no {victim} process"))
        .0;
    unsafe {
        libc::kill(pid as i32, libc::SIGKILL);
    }
    let o = wait_with_watchdog(child, Duration::from_secs(30));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{victim} exited during the run")),
        "{stderr}"
    );
    let report = nothing_left_but_the_report(&id, &out);
    assert_eq!(report["ended_by"], format!("{victim} exited"));
    assert!(report["sim_time_s"].as_f64().unwrap() > 0.5);
}

#[test]
fn a_dead_world_sim_ends_the_run_with_its_report() {
    run_losing("world-sim", "world-dies");
}

#[test]
fn a_dead_tracker_ends_the_run_with_its_report() {
    run_losing("tracker-emulator", "tracker-dies");
}

/// SIGTERM while the run is still starting (its node is there, its children are being
/// started): the launcher must still end cleanly, not die with its node and services held.
#[test]
fn a_run_terminated_while_starting_leaves_nothing() {
    // Stop at: the launcher's node exists; the first child is up; three children are up.
    for (k, children) in [0usize, 1, 3].into_iter().enumerate() {
        let (id, out) = unique(&format!("starting-{k}"));
        let child = start_realtime_run(&id, &out);
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(60) {
            let up = processes_with(&id).len().saturating_sub(1);
            if up >= children && !leftovers(&id).is_empty() {
                break;
            }
        }
        unsafe {
            libc::kill(child.id() as i32, libc::SIGTERM);
        }
        let o = wait_with_watchdog(child, Duration::from_secs(30));
        assert_eq!(
            o.status.code(),
            Some(0),
            "stopped with {children} children up: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        nothing_left_but_the_report(&id, &out);
    }
}

/// A run that goes well says nothing on stderr: no iceoryx2 warning (it warns when it finds no
/// config file unless told its log level before its first look at the config), from any of the
/// run's processes.
#[test]
fn a_quiet_run_prints_nothing_on_stderr() {
    let (id, out) = unique("quiet");
    let out_s = out.display().to_string();
    let o = swarm_tests::swarm(
        &[
            "run",
            "scenarios/open.toml",
            "--out",
            &out_s,
            "--run-id",
            &id,
            "--quiet",
        ],
        Duration::from_secs(120),
    );
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&o.stderr), "");
    nothing_left_but_the_report(&id, &out);
}

#[test]
fn a_run_suspended_and_resumed_goes_on_to_its_end() {
    // Ctrl-Z and `fg` from a shell: SIGTSTP to the run's process group stops every process,
    // SIGCONT resumes them and interrupts every wait.
    let (id, out) = unique("suspend");
    let out_s = out.display().to_string();
    let child = std::process::Command::new(swarm_tests::bin_dir().join("swarm"))
        .args([
            "run",
            "scenarios/open.toml",
            "--set",
            "mode=realtime",
            "--set",
            "duration_s=4",
            "--out",
            &out_s,
            "--run-id",
            &id,
            "--quiet",
        ])
        .current_dir(swarm_tests::root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("swarm starts");
    wait_for_all_six(&id);
    std::thread::sleep(Duration::from_secs(1));
    let group = child.id() as i32;
    unsafe {
        libc::kill(-group, libc::SIGTSTP);
    }
    let start = Instant::now();
    let states =
        || -> Vec<Option<char>> { processes_with(&id).iter().map(|p| state_of(p.0)).collect() };
    // All six (a run that ended has none, and all of none are stopped).
    let stopped = || {
        let s = states();
        s.len() == 6 && s.iter().all(|&c| c == Some('T'))
    };
    while !stopped() && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(stopped(), "not every process stopped: {:?}", states());
    std::thread::sleep(Duration::from_millis(300));
    unsafe {
        libc::kill(-group, libc::SIGCONT);
    }
    let o = wait_with_watchdog(child, Duration::from_secs(60));
    exited_0(&o);
    let report = nothing_left_but_the_report(&id, &out);
    assert_eq!(report["ended_by"], "duration", "{report}");
    // The pause is counted: world-sim's clock went on while it was stopped (300 ms at least),
    // and the run's simulated time is that much behind it.
    assert!(
        report["late_world_steps"].as_u64().unwrap() >= 1,
        "{report}"
    );
    assert!(
        report["behind_wall_clock_s"].as_f64().unwrap() >= 0.2,
        "{report}"
    );
    // Of the missed deadlines, those after the formation was assigned: some of them.
    let after = report["missed_step_deadlines_after_assignment"].as_u64();
    assert!(
        after.is_some_and(|a| a <= report["missed_step_deadlines"].as_u64().unwrap()),
        "{report}"
    );
}

/// The state letter of process `pid` (`T`: stopped), from /proc.
fn state_of(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // "pid (comm) S ...": the state follows the command's closing parenthesis.
    stat.rsplit_once(") ")?.1.chars().next()
}
