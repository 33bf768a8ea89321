//! Failure and recovery (Section IV, issue 4): `--kill ROBOT@SECONDS` SIGKILLs that robot's
//! agent at that simulated time and the others notice its silence and rebuild; `--spawn`
//! adds a robot, which joins by a rebuild; nothing of the run is left behind.

use serde_json::Value;
use swarm_tests::{events, leftovers, processes_with, run_report};

/// Runs, checks that no process or iceoryx2 resource of the run is left, returns the report
/// and the output directory.
fn run_clean(scenario: &str, tag: &str, extra: &[&str]) -> (Value, std::path::PathBuf) {
    let (r, id, out) = run_report(scenario, tag, extra);
    assert!(
        processes_with(&id).is_empty(),
        "{tag}: a process of the run is left"
    );
    assert!(
        leftovers(&id).is_empty(),
        "{tag}: iceoryx2 resources are left"
    );
    (r, out)
}

/// The robots of the last assignment the report saw.
fn last_assignment(r: &Value) -> serde_json::Map<String, Value> {
    events(r, "assigned").last().expect("an assignment")["fp_of_robot"]
        .as_object()
        .expect("fp_of_robot")
        .clone()
}

/// The robot (not one of `except`) nearest to `to` at 20 s, by the true poses of the run's
/// trace.csv in `out`.
fn nearest_at_20_s(out: &std::path::Path, to: (f64, f64), except: &[&str]) -> u64 {
    let trace = std::fs::read_to_string(out.join("trace.csv")).expect("trace.csv");
    trace
        .lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0] == "20.00" && !except.contains(&c[1])).then(|| {
                let (x, y): (f64, f64) = (c[2].parse().unwrap(), c[3].parse().unwrap());
                (c[1].parse::<u64>().unwrap(), (x - to.0).hypot(y - to.1))
            })
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("poses at 20 s")
        .0
}

fn assert_completed_without_collision(r: &Value, what: &str) {
    assert_eq!(r["completed"], true, "{what}: {r:#}");
    assert_eq!(r["collisions"], 0, "{what}: {r:#}");
}

#[test]
fn each_follower_of_open_5_killed_at_20_s_is_made_up_for_within_12_s() {
    for k in 1..=4 {
        let tag = format!("kill-{k}");
        let kill = format!("{k}@20");
        let (r, _) = run_clean("scenarios/open-5.toml", &tag, &["--kill", &kill]);
        assert_completed_without_collision(&r, &tag);
        let failed = events(&r, "robot_failed");
        assert_eq!(failed.len(), 1, "{tag}");
        assert_eq!(failed[0]["robot"], k);
        assert_eq!(failed[0]["t_s"].as_f64(), Some(20.0));
        // In open-5 robot r starts at FP r: the rebuild starts from the killed robot's FP,
        // noticed within 1 s.
        let rebuild = events(&r, "rebuild");
        assert_eq!(rebuild.len(), 1, "{tag}");
        assert_eq!(rebuild[0]["from_fp"], k, "{tag}");
        let after = rebuild[0]["t_s"].as_f64().unwrap() - 20.0;
        assert!(
            (0.0..=1.0).contains(&after),
            "{tag}: noticed after {after} s"
        );
        // The last shape, for the four left, the FL still the FL.
        let fps = last_assignment(&r);
        assert_eq!(fps.len(), 4, "{tag}: {fps:?}");
        assert!(!fps.contains_key(&k.to_string()));
        assert_eq!(fps["0"], 0, "{tag}");
        assert_eq!(r["formation_leader"], 0);
        let back = failed[0]["recovery_s"].as_f64().expect("recovered");
        assert!(
            back <= 12.0,
            "{tag}: followers back in place after {back} s"
        );
    }
}

#[test]
fn the_fl_killed_the_robot_nearest_the_destination_leads_the_rebuilt_formation() {
    let (r, out) = run_clean(
        "scenarios/open-5.toml",
        "kill-fl",
        &["--kill", "0@20", "--trace"],
    );
    assert_completed_without_collision(&r, "FL killed");
    let rebuild = events(&r, "rebuild");
    assert_eq!(rebuild[0]["from_fp"], 0);
    assert!(rebuild[0]["t_s"].as_f64().unwrap() - 20.0 <= 1.0);
    // The nearest to the destination (3.626, 1.020) when the FL died, from the true poses.
    let nearest = nearest_at_20_s(&out, (3.626, 1.020), &["0"]);
    assert_eq!(r["formation_leader"], nearest);
    let fps = last_assignment(&r);
    assert_eq!(fps.len(), 4);
    assert_eq!(fps[&nearest.to_string()], 0);
    let back = events(&r, "robot_failed")[0]["recovery_s"].as_f64();
    assert!(
        back.is_some_and(|b| b <= 12.0),
        "FL killed: followers back in place after {back:?} s"
    );
}

#[test]
fn two_robots_killed_at_the_same_moment() {
    let (r, _) = run_clean(
        "scenarios/open-5.toml",
        "kill-two",
        &["--kill", "1@20", "--kill", "2@20"],
    );
    assert_completed_without_collision(&r, "two killed");
    assert_eq!(events(&r, "robot_failed").len(), 2);
    assert_eq!(events(&r, "rebuild").len(), 2, "one rebuild per failure");
    let fps = last_assignment(&r);
    assert_eq!(fps.len(), 3, "{fps:?}");
    assert!(!fps.contains_key("1") && !fps.contains_key("2"));
}

#[test]
fn a_follower_killed_in_the_middle_of_the_funnel_course() {
    // At 45 s the FL is about 3.1 m along the 6 m course, past the throat.
    for (shape, robot) in [("equilateral", "1"), ("line", "2")] {
        let set = format!("formation.shape={shape}");
        let kill = format!("{robot}@45");
        let tag = format!("funnel-kill-{shape}");
        let (r, _) = run_clean(
            "scenarios/funnel.toml",
            &tag,
            &["--set", &set, "--kill", &kill],
        );
        assert_completed_without_collision(&r, &tag);
        assert_eq!(events(&r, "rebuild").len(), 1, "{tag}");
        assert_eq!(last_assignment(&r).len(), 2, "{tag}");
    }
}

#[test]
fn a_robot_added_at_20_s_joins_from_its_nearest_neighbours_fp() {
    let (r, out) = run_clean(
        "scenarios/open-5.toml",
        "spawn",
        &["--spawn", "0.6,0.5,0@20", "--trace"],
    );
    assert_completed_without_collision(&r, "robot added");
    let added = events(&r, "robot_added");
    assert_eq!(added.len(), 1);
    assert_eq!(added[0]["robot"], 5);
    assert_eq!(added[0]["t_s"].as_f64(), Some(20.0));
    // Its nearest neighbour when it appeared, from the true poses (in open-5 robot r holds
    // FP r until the join); the FL is never the one rebuilt from.
    let nearest = nearest_at_20_s(&out, (0.6, 0.5), &["0", "5"]);
    let rebuild = events(&r, "rebuild");
    assert_eq!(rebuild.len(), 1);
    assert_eq!(rebuild[0]["cause"], "joined");
    assert_eq!(rebuild[0]["robot"], 5);
    assert_eq!(rebuild[0]["from_fp"], nearest);
    assert!(rebuild[0]["t_s"].as_f64().unwrap() - 20.0 <= 1.0);
    // The FL stays the FL; six robots in the last shape.
    assert_eq!(r["formation_leader"], 0);
    let fps = last_assignment(&r);
    assert_eq!(fps.len(), 6, "{fps:?}");
    assert_eq!(fps["0"], 0);
    assert!(fps.contains_key("5"));
}
