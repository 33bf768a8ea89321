use super::*;
use crate::shape::ShapeKind;

const MINIMAL: &str = r#"
name = "t"
[leader]
waypoints = [[1.0, 0.0]]
[[robots]]
pose = [0.0, 0.0, 0.0]
[[robots]]
pose = [-0.4, 0.0, 0.0]
"#;

fn err(text: &str, overrides: &[&str]) -> ScenarioError {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    parse(text, &o).expect_err("should be rejected")
}

#[test]
fn defaults_fill_what_is_missing() {
    let s = parse(MINIMAL, &[]).unwrap();
    assert_eq!(s.seed, 1);
    assert_eq!(s.mode, Mode::Lockstep);
    assert_eq!(s.dt_s, 0.02);
    assert_eq!(s.robot.diameter_m, 0.12);
    assert_eq!(s.laser.beams, 360);
    assert_eq!(s.formation.shape, ShapeKind::Equilateral);
    assert_eq!(s.params, crate::params::Params::default());
    assert_eq!(s.robot_count(), 2);
}

#[test]
fn builtin_and_shipped_scenarios_are_valid() {
    let s = parse(BUILTIN_FUNNEL, &[]).unwrap();
    assert_eq!(s.name, "funnel");
    let o = s.obstacles();
    assert_eq!(o.segments.len(), 6);
    // The throat is path_width_m wide.
    let gap = o.distance(glam::DVec2::new(2.0, 0.0));
    assert!((gap - 0.12).abs() < 1e-12);
    for f in ["open.toml", "open-7.toml", "funnel.toml"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios")
            .join(f);
        load(&path, &[]).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

#[test]
fn overrides_set_nested_keys_and_list_entries() {
    let o = [
        "formation.shape=line".to_string(),
        "obstacles.0.funnel.path_width_m=0.18".into(),
        "seed=7".into(),
    ];
    let s = parse(BUILTIN_FUNNEL, &o).unwrap();
    assert_eq!(s.formation.shape, ShapeKind::Line);
    assert_eq!(s.obstacles[0].funnel.as_ref().unwrap().path_width_m, 0.18);
    assert_eq!(s.seed, 7);
    let s = parse(MINIMAL, &["robots.1.pose=[-0.5, 0.1, 0.0]".into()]).unwrap();
    assert_eq!(s.robots[1].pose, [-0.5, 0.1, 0.0]);
}

#[test]
fn round_trips_through_toml() {
    let s = parse(BUILTIN_FUNNEL, &[]).unwrap();
    let again = parse(&s.to_toml(), &[]).unwrap();
    assert_eq!(s, again);
}

#[test]
fn unknown_key_is_named() {
    let e = err(MINIMAL, &["robot.diametr_m=0.1"]);
    assert_eq!(e.key, "robot.diametr_m");
    assert!(e.message.contains("diametr_m"), "{e}");
    assert!(
        e.message.contains("diameter_m"),
        "lists what is allowed: {e}"
    );
    let e = err(&format!("colour = 1\n{MINIMAL}"), &[]);
    assert!(e.to_string().contains("colour"), "{e}");
}

#[test]
fn wrong_type_is_named() {
    let e = err(MINIMAL, &["robot.diameter_m=\"big\""]);
    assert_eq!(e.key, "robot.diameter_m");
    assert!(
        e.message.contains("f64") || e.message.contains("float"),
        "{e}"
    );
    let e = err(MINIMAL, &["formation.shape=circle"]);
    assert_eq!(e.key, "formation.shape");
    assert!(e.message.contains("line"), "{e}");
}

#[test]
fn negative_diameter_is_named() {
    let e = err(MINIMAL, &["robot.diameter_m=-0.12"]);
    assert_eq!(e.key, "robot.diameter_m");
    assert!(e.message.contains("positive"), "{e}");
}

#[test]
fn no_robots_is_rejected() {
    let text = "name = \"t\"\n[leader]\nwaypoints = [[1.0, 0.0]]\n";
    let e = err(text, &[]);
    assert_eq!(e.key, "robots");
}

#[test]
fn nan_and_infinity_are_rejected() {
    let e = err(MINIMAL, &["formation.speed_mps=nan"]);
    assert_eq!(e.key, "formation.speed_mps");
    assert!(e.message.contains("finite"), "{e}");
    let e = err(MINIMAL, &["robots.0.pose=[0.0, inf, 0.0]"]);
    assert_eq!(e.key, "robots.0.pose.1");
}

#[test]
fn robot_inside_another_is_rejected() {
    let e = err(MINIMAL, &["robots.1.pose=[0.05, 0.0, 0.0]"]);
    assert_eq!(e.key, "robots.1.pose");
    assert!(e.message.contains("robot 0"), "{e}");
}

#[test]
fn robot_inside_an_obstacle_is_rejected() {
    let e = err(BUILTIN_FUNNEL, &["robots.0.pose=[2.0, 0.12, 0.0]"]);
    assert_eq!(e.key, "robots.0.pose");
    assert!(e.message.contains("obstacle"), "{e}");
}

#[test]
fn malformed_toml_and_overrides_give_one_line() {
    let e = err("name = \n", &[]);
    assert!(!e.to_string().contains('\n'), "{e}");
    assert!(e.to_string().contains("line 1"), "{e}");
    let e = err(MINIMAL, &["nonsense"]);
    assert!(e.message.contains("KEY=VALUE"), "{e}");
    let e = err(MINIMAL, &["robots.9.pose=[0.0, 0.0, 0.0]"]);
    assert!(e.message.contains("out of range"), "{e}");
}

#[test]
fn events_take_exactly_one_action() {
    let e = err(&format!("{MINIMAL}\n[[events]]\nat_s = 1.0\n"), &[]);
    assert_eq!(e.key, "events.0");
    let e = err(
        &format!("{MINIMAL}\n[[events]]\nkill = 5\nat_s = 1.0\n"),
        &[],
    );
    assert_eq!(e.key, "events.0.kill");
}

#[test]
fn absurd_magnitudes_are_rejected() {
    let e = err(MINIMAL, &["formation.destination=[1e308, 0.0]"]);
    assert_eq!(e.key, "formation.destination.0");
    assert!(e.message.contains("10000"), "{e}");
    let e = err(MINIMAL, &["duration_s=1e30"]);
    assert_eq!(e.key, "duration_s");
    let e = err(MINIMAL, &["step_deadline_s=1e30"]);
    assert_eq!(e.key, "step_deadline_s");
}
