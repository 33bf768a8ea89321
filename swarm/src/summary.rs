//! The one-screen summary printed after a run.

use serde_json::Value;

fn num(v: &Value, unit: &str) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.3} {unit}"),
        None => "-".into(),
    }
}

/// The summary of a report.
pub fn summary(r: &Value) -> String {
    let outcome = if r["completed"].as_bool() == Some(true) {
        "completed"
    } else {
        "NOT completed"
    };
    let mut lines = vec![
        format!(
            "{} (seed {}, {} robots, {}, {}): {}, ended by {}",
            r["scenario"].as_str().unwrap_or("?"),
            r["seed"],
            r["robots"],
            r["shape"].as_str().unwrap_or("?"),
            r["mode"].as_str().unwrap_or("?"),
            outcome,
            r["ended_by"].as_str().unwrap_or("?")
        ),
        format!(
            "  simulated {} in {} of wall time",
            num(&r["sim_time_s"], "s"),
            num(&r["wall_time_s"], "s")
        ),
        format!(
            "  broken: {}   collisions: {}",
            r["broken"], r["collisions"]
        ),
        format!(
            "  course time: {}   regeneration: {}",
            num(&r["course_time_s"], "s"),
            num(&r["regeneration_time_s"], "s")
        ),
        format!(
            "  FP deviation: mean {}, max {}",
            num(&r["mean_fp_deviation_m"], "m"),
            num(&r["max_fp_deviation_m"], "m")
        ),
        format!(
            "  closest robots: {} apart (centres); closest to an obstacle: {}",
            num(&r["min_robot_distance_m"], "m"),
            num(&r["min_obstacle_clearance_m"], "m")
        ),
    ];
    let failures = r["events"].as_array().map_or(0, |e| {
        e.iter().filter(|e| e["kind"] == "robot_failed").count()
    });
    if failures > 0 {
        lines.push(format!(
            "  robots failed: {failures}   back in place after: {}",
            num(&r["recovery_time_s"], "s")
        ));
    }
    let events = r["events"].as_array().map_or(0, Vec::len);
    lines.push(format!("  events: {events}"));
    lines.join("\n")
}
