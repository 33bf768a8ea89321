//! In realtime a silent agent is not always a failed one: the machine may hold a live agent
//! back. A member silent past the heartbeat (0.8 s) is taken for failed only once its agent is
//! gone (the launcher has iceoryx2 clean up a dead process's ports at once, and its flags
//! publisher leaves), or after the step deadline (5 s), when world-sim stops its robot.

use serde_json::Value;
use std::process::Child;
use std::time::{Duration, Instant};
use swarm_tests::{events, processes_with, start_swarm, unique, wait_with_watchdog};

/// Starts `swarm run scenarios/open-5.toml` in realtime for `duration_s` under run id `id`.
fn start_open_5(id: &str, out: &std::path::Path, duration_s: &str, extra: &[&str]) -> Child {
    let out = out.display().to_string();
    let duration = format!("duration_s={duration_s}");
    let mut args = vec![
        "run",
        "scenarios/open-5.toml",
        "--set",
        "mode=realtime",
        "--set",
        &duration,
        "--out",
        &out,
        "--run-id",
        id,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    start_swarm(&args)
}

/// The pid of robot `robot`'s agent in run `id`, once it is up (a minute at most).
fn agent_pid(id: &str, robot: usize) -> u32 {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        for (pid, name) in processes_with(id) {
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let args: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
            let is_it = args
                .windows(2)
                .any(|w| w[0] == b"--robot" && w[1] == robot.to_string().as_bytes());
            if name == "robot-agent" && is_it {
                return pid;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("robot {robot}'s agent of run {id} never started");
}

fn report_of(child: Child, out: &std::path::Path) -> Value {
    let o = wait_with_watchdog(child, Duration::from_secs(120));
    assert!(
        o.status.success(),
        "swarm run failed ({:?}): {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    swarm_tests::read_json(&out.join("report.json"))
}

#[test]
fn in_realtime_an_agent_held_up_for_2_s_stays_in_the_formation() {
    let (id, out) = unique("held-up");
    let child = start_open_5(&id, &out, "10", &[]);
    let pid = agent_pid(&id, 2) as i32;
    // Assigned within the first second; then robot 2's agent is held for 2 s (100 steps,
    // past the 40-step heartbeat) as an overloaded machine would hold it.
    std::thread::sleep(Duration::from_secs(3));
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_secs(2));
    unsafe { libc::kill(pid, libc::SIGCONT) };
    let report = report_of(child, &out);
    assert!(
        report["missed_step_deadlines"].as_u64().unwrap() >= 50,
        "the agent was held: {}",
        report["missed_step_deadlines"]
    );
    // Held after the formation was assigned: so were the commands it missed.
    assert!(
        report["missed_step_deadlines_after_assignment"]
            .as_u64()
            .is_some_and(|after| after >= 50),
        "{}",
        report["missed_step_deadlines_after_assignment"]
    );
    assert!(
        events(&report, "rebuild").is_empty(),
        "a live agent was taken for failed: {:?}",
        report["events"]
    );
    assert_eq!(report["collisions"], 0);
    assert_eq!(report["broken"], false);
}

#[test]
fn in_realtime_a_killed_agent_is_taken_for_failed_within_1_s() {
    let (id, out) = unique("rt-kill");
    let child = start_open_5(&id, &out, "7", &["--kill", "2@4"]);
    let report = report_of(child, &out);
    let rebuilds = events(&report, "rebuild");
    assert_eq!(rebuilds.len(), 1, "{:?}", report["events"]);
    assert_eq!(rebuilds[0]["robot"], 2);
    assert_eq!(rebuilds[0]["cause"], "failed");
    let t = rebuilds[0]["t_s"].as_f64().unwrap();
    // The heartbeat is 0.8 s; the agent is known gone by then.
    assert!((4.8..=5.0).contains(&t), "rebuild at {t} s");
    assert_eq!(report["collisions"], 0);
}
