//! Failure injection (work in progress on issue 4): `--kill ROBOT@SECONDS` SIGKILLs that
//! robot's agent at that simulated time; the others notice its silence and rebuild.

use swarm_tests::{leftovers, processes_with, run_report};

#[test]
fn a_killed_follower_is_noticed_and_the_formation_rebuilt() {
    let (r, id, _) = run_report("scenarios/open-5.toml", "kill-4", &["--kill", "4@20"]);
    let events = r["events"].as_array().unwrap();
    let failed = events
        .iter()
        .find(|e| e["kind"] == "robot_failed")
        .expect("robot_failed event");
    assert_eq!(failed["robot"], 4);
    assert_eq!(failed["t_s"].as_f64(), Some(20.0));
    let rebuild = events
        .iter()
        .find(|e| e["kind"] == "rebuild")
        .expect("rebuild event");
    let after = rebuild["t_s"].as_f64().unwrap() - 20.0;
    assert!(
        (0.0..=1.0).contains(&after),
        "noticed {after} s after the kill"
    );
    assert_eq!(rebuild["from_fp"], 4);
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    assert!(
        processes_with(&id).is_empty(),
        "a process of the run is left"
    );
    assert!(leftovers(&id).is_empty(), "iceoryx2 resources are left");
}
