//! Nothing is tuned to the funnel: with the same defaults, courses of other shapes are
//! completed without collision by every starting shape.

use swarm_tests::run_report;

fn course(file: &str, seed: &str) {
    for shape in ["line", "equilateral", "right"] {
        let set = format!("formation.shape={shape}");
        let name = std::path::Path::new(file)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .to_string();
        let (r, _, _) = run_report(
            file,
            &format!("{name}-{shape}-{seed}"),
            &["--set", &set, "--seed", seed],
        );
        let what = format!("{file} {shape} seed {seed}");
        assert_eq!(r["completed"], true, "{what}: {r:#}");
        assert_eq!(r["collisions"], 0, "{what}: {r:#}");
        // The course must actually bring robots close to obstacles.
        let clearance = r["min_obstacle_clearance_m"].as_f64().unwrap();
        assert!(
            clearance < 0.2,
            "{what}: the robots never came near an obstacle ({clearance} m)"
        );
    }
}

#[test]
fn corridor_with_bends() {
    course("scenarios/corridor.toml", "2");
}

#[test]
fn pillars_to_pass_between() {
    course("scenarios/pillars.toml", "3");
}

#[test]
fn funnel_at_an_angle_with_uneven_walls() {
    course("scenarios/funnel-angled.toml", "4");
}

#[test]
fn trapped_follower_escapes_and_rejoins() {
    let (r, id, out) = run_report("scenarios/trap.toml", "trap", &["--trace"]);
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    let escapes: Vec<&serde_json::Value> = r["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "escape")
        .collect();
    assert!(
        escapes.iter().any(|e| e["robot"] == 2),
        "robot 2 never escaped: {r:#}"
    );
    // Rejoined: at the end robot 2 is back within 0.05 m of its FP (as its agent measures it).
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let last = trace
        .lines()
        .rev()
        .find(|l| l.split(',').nth(1) == Some("2"))
        .unwrap();
    let d_error: f64 = last.split(',').nth(13).unwrap().parse().unwrap();
    assert!(d_error < 0.05, "robot 2 ends {d_error} m from its FP");
    assert!(swarm_tests::leftovers(&id).is_empty());
}
