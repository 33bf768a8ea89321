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
