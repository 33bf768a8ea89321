//! The open-field formation, run as real processes in lockstep: every shape completes without
//! collision and keeps close to its FPs; the report follows the contract; nothing is left.

use serde_json::Value;
use swarm_tests::{leftovers, read_json, root, run_report};

fn schema_check(report: &Value) {
    let schema = read_json(&root().join("tests/contract/report.schema.json"));
    let v = jsonschema::validator_for(&schema).expect("valid schema");
    let errors: Vec<String> = v
        .iter_errors(report)
        .map(|e| format!("{e} at {}", e.instance_path()))
        .collect();
    assert!(
        errors.is_empty(),
        "report.json breaks the contract: {errors:?}"
    );
}

fn check(scenario: &str, shape: &str, max_mean_m: f64) {
    let set = format!("formation.shape={shape}");
    let (r, id, _) = run_report(scenario, &format!("open-{shape}"), &["--set", &set]);
    schema_check(&r);
    assert_eq!(r["completed"], true, "{scenario} {shape}: {r:#}");
    assert_eq!(r["collisions"], 0, "{scenario} {shape}: {r:#}");
    assert_eq!(r["broken"], false, "{scenario} {shape}: {r:#}");
    // Lockstep waits for every command: none can miss its step.
    assert_eq!(r["missed_step_deadlines"], 0, "{scenario} {shape}");
    assert_eq!(
        r["missed_step_deadlines_after_assignment"], 0,
        "{scenario} {shape}"
    );
    assert_eq!(r["late_world_steps"], 0, "{scenario} {shape}");
    assert_eq!(r["behind_wall_clock_s"], 0.0, "{scenario} {shape}");
    let mean = r["mean_fp_deviation_m"].as_f64().expect("a mean deviation");
    assert!(
        mean <= max_mean_m,
        "{scenario} {shape}: mean FP deviation {mean} m > {max_mean_m} m"
    );
    // The FL is the robot nearest the destination: robot 0, at the front.
    assert_eq!(r["formation_leader"], 0);
    assert_eq!(r["shape"], shape);
    let left = leftovers(&id);
    assert!(left.is_empty(), "the run left iceoryx2 resources: {left:?}");
}

#[test]
fn open_line() {
    check("scenarios/open.toml", "line", 0.03);
}

#[test]
fn open_equilateral() {
    check("scenarios/open.toml", "equilateral", 0.03);
}

#[test]
fn open_right() {
    check("scenarios/open.toml", "right", 0.03);
}

#[test]
fn open_seven_robots() {
    check("scenarios/open-7.toml", "equilateral", 0.05);
}
