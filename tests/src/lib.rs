//! Helpers for the tests that run the real binaries as processes: where the binaries are, a
//! unique run id and output folder per test, a watchdog, and what a run left behind.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use serde_json::Value;
use shared_types::services::Svc;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The workspace's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is in the workspace")
        .to_path_buf()
}

/// Where cargo put the binaries of this profile (beside the test executable's `deps/`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps")
        .to_path_buf();
    for b in ["swarm", "world-sim", "tracker-emulator", "robot-agent"] {
        assert!(
            dir.join(b).is_file(),
            "{} is missing: build the binaries first (cargo build --workspace)",
            dir.join(b).display()
        );
    }
    dir
}

/// A run id and output folder no other test uses, even in parallel.
pub fn unique(tag: &str) -> (String, PathBuf) {
    static N: AtomicUsize = AtomicUsize::new(0);
    let id = format!(
        "t{}-{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    );
    let out = bin_dir().join("test-runs").join(&id);
    let _ = std::fs::remove_dir_all(&out);
    (id, out)
}

/// `swarm ARGS` in the workspace root, killed if it runs longer than `watchdog`.
pub fn swarm(args: &[&str], watchdog: Duration) -> Output {
    let child = Command::new(bin_dir().join("swarm"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start swarm");
    wait_with_watchdog(child, watchdog)
}

/// Waits for a child; a child still running after `watchdog` is killed and the test fails.
pub fn wait_with_watchdog(mut child: Child, watchdog: Duration) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("poll child").is_some() {
            return child.wait_with_output().expect("collect output");
        }
        if start.elapsed() > watchdog {
            let _ = child.kill();
            let out = child.wait_with_output().expect("collect output");
            panic!(
                "watchdog: still running after {watchdog:?}; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Ctrl-C to a `swarm` child: SIGINT, then its end (a minute at most); it must exit 130, as an
/// interrupted sweep or bench does. Its stderr.
pub fn interrupt(child: Child) -> String {
    // SAFETY: sends a signal to our own child's pid, which it still holds (not yet reaped).
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let o = wait_with_watchdog(child, Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    stderr
}

/// `swarm run SCENARIO --out OUT --run-id ID --quiet EXTRA...`, expected to exit 0; its report.
pub fn run_report(scenario: &str, tag: &str, extra: &[&str]) -> (Value, String, PathBuf) {
    let (id, out) = unique(tag);
    let out_s = out.display().to_string();
    let mut args = vec!["run", scenario, "--out", &out_s, "--run-id", &id, "--quiet"];
    args.extend_from_slice(extra);
    let o = swarm(&args, Duration::from_secs(600));
    assert!(
        o.status.success(),
        "swarm run failed ({:?}): {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    (read_json(&out.join("report.json")), id, out)
}

/// A JSON file a process wrote.
pub fn read_json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{} not written: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

/// Starts `swarm ARGS` from the project root without waiting, stdout and stderr piped.
pub fn start_swarm(args: &[&str]) -> std::process::Child {
    std::process::Command::new(bin_dir().join("swarm"))
        .args(args)
        .current_dir(root())
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("swarm starts")
}

/// The iceoryx2 services and nodes of run `run_id` that still exist.
pub fn leftovers(run_id: &str) -> Vec<String> {
    leftovers_of(&format!("{run_id}/"))
}

/// The iceoryx2 services and nodes of every run whose id starts with `prefix` (the trials
/// of a sweep).
pub fn leftovers_of_runs(prefix: &str) -> Vec<String> {
    leftovers_of(prefix)
}

/// Services named `swarm/<start>...` and nodes named `<start>...`.
fn leftovers_of(start: &str) -> Vec<String> {
    shared_types::services::quiet_iceoryx2();
    let mut left = vec![];
    let prefix = format!("swarm/{start}");
    let config = shared_types::services::config();
    let _ = Svc::list(&config, |s| {
        let name = s.static_details.name().to_string();
        if name.starts_with(&prefix) {
            left.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    });
    let _ = Node::<Svc>::list(&config, |n| {
        let name = match &n {
            NodeState::Alive(v) => v.details().as_ref().map(|d| d.name().to_string()),
            NodeState::Dead(v) => v.details().as_ref().map(|d| d.name().to_string()),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => None,
        };
        if let Some(name) = name.filter(|n| n.starts_with(start)) {
            left.push(format!("node {name}"));
        }
        CallbackProgression::Continue
    });
    left
}

/// Processes (pid, executable name) whose command line holds `needle`.
pub fn processes_with(needle: &str) -> Vec<(u32, String)> {
    let mut out = vec![];
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        // A zombie has an empty command line; its stat still names it.
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        if cmd.contains(needle) || (cmd.is_empty() && stat.contains(needle)) {
            let name = cmd
                .split_whitespace()
                .next()
                .unwrap_or("")
                .rsplit('/')
                .next()
                .unwrap_or("")
                .to_string();
            out.push((pid, name));
        }
    }
    out
}

/// The events of kind `kind` in a report, in order.
pub fn events<'a>(report: &'a Value, kind: &str) -> Vec<&'a Value> {
    report["events"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["kind"] == kind)
        .collect()
}
