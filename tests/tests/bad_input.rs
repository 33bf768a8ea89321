//! Bad input gets one clear line naming the key and what is allowed, exit status 2, and no
//! panic, from both `swarm check` and `swarm run`.

use std::time::Duration;
use swarm_tests::{swarm, unique};

const GOOD: &str = r#"
name = "bad-input"
duration_s = 5.0
[leader]
waypoints = [[1.0, 0.0]]
[[robots]]
pose = [0.0, 0.0, 0.0]
[[robots]]
pose = [-0.4, 0.0, 0.0]
"#;

/// Runs check and run on `text`; both must exit 2 with one line naming `needle`.
fn rejected(tag: &str, text: &str, needle: &str) {
    let (id, dir) = unique(tag);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scenario.toml");
    std::fs::write(&file, text).unwrap();
    let f = file.display().to_string();
    let out = dir.join("out").display().to_string();
    for args in [
        vec!["check", &f],
        vec!["run", &f, "--out", &out, "--run-id", &id, "--quiet"],
    ] {
        let o = swarm(&args, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?} on {tag}: {err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{args:?} on {tag}: not one line: {err}"
        );
        assert!(
            err.contains(needle),
            "{args:?} on {tag}: does not name `{needle}`: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?} on {tag}: {err}");
    }
}

#[test]
fn unknown_key() {
    rejected(
        "unknown",
        &GOOD.replace("duration_s", "duraton_s"),
        "duraton_s",
    );
    rejected(
        "unknown-nested",
        &format!("{GOOD}\n[robot]\ncolour = 1\n"),
        "robot.colour",
    );
}

#[test]
fn wrong_type() {
    rejected(
        "type",
        &GOOD.replace("duration_s = 5.0", "duration_s = \"long\""),
        "duration_s",
    );
}

#[test]
fn negative_diameter() {
    rejected(
        "diameter",
        &format!("{GOOD}\n[robot]\ndiameter_m = -0.12\n"),
        "robot.diameter_m",
    );
}

#[test]
fn no_robots() {
    let text = "name = \"x\"\n[leader]\nwaypoints = [[1.0, 0.0]]\n";
    rejected("norobots", text, "robots");
}

#[test]
fn nan() {
    rejected(
        "nan",
        &format!("{GOOD}\n[formation]\nspeed_mps = nan\n"),
        "formation.speed_mps",
    );
}

#[test]
fn robot_inside_a_robot() {
    rejected(
        "overlap",
        &GOOD.replace("[-0.4, 0.0, 0.0]", "[-0.05, 0.0, 0.0]"),
        "robots.1.pose",
    );
}

#[test]
fn malformed_toml() {
    rejected("syntax", "name = \n", "line 1");
}

#[test]
fn bad_command_line_values() {
    let o = swarm(
        &[
            "run",
            "scenarios/open.toml",
            "--set",
            "formation.speed_mps=-1",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("formation.speed_mps"));
    let o = swarm(
        &["run", "scenarios/open.toml", "--seed", "minus"],
        Duration::from_secs(60),
    );
    assert_eq!(o.status.code(), Some(2));
    // Checked before anything is measured.
    let o = swarm(
        &["bench", "--realtime-agents", "3", "--realtime-dt-s", "0"],
        Duration::from_secs(60),
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--realtime-dt-s 0") && err.contains("0.005 to 0.5"),
        "{err}"
    );
    let o = swarm(&["check", "no/such/file.toml"], Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such/file.toml"));
}
