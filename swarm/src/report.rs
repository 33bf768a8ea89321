//! `report.json`: the contract's keys (see `contract/report.schema.json`) and a few more.

use crate::metrics::Metrics;
use serde_json::{json, Map, Value};
use shared_types::scenario::Scenario;

/// Everything the report says beyond the metrics.
pub struct RunFacts<'a> {
    pub scenario: &'a Scenario,
    pub wall_time_s: f64,
    /// Why the run stopped: "settled", "duration", "interrupted", or a failure.
    pub ended_by: &'a str,
}

/// Rounds to a micrometre / microsecond so that the report reads well; the rounding is the
/// same on every run, so determinism is kept.
fn r6(v: f64) -> Value {
    if v.is_finite() {
        json!((v * 1e6).round() / 1e6)
    } else {
        Value::Null
    }
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, r6)
}

/// The report as JSON.
pub fn report(m: &Metrics, f: &RunFacts) -> Value {
    let s = f.scenario;
    let events: Vec<Value> = m
        .events
        .iter()
        .map(|e| {
            let mut o = Map::new();
            o.insert("t_s".into(), r6(e.t_s));
            o.insert("kind".into(), json!(e.kind));
            o.extend(e.detail.clone());
            Value::Object(o)
        })
        .collect();
    json!({
        "scenario": s.name,
        "seed": s.seed,
        "mode": s.mode.name(),
        "robots": s.robot_count(),
        "shape": s.formation.shape.name(),
        "sim_time_s": r6(m.sim_time_s),
        "steps": m.steps,
        "wall_time_s": r6(f.wall_time_s),
        "ended_by": f.ended_by,
        "completed": m.completed(),
        "broken": m.broken,
        "collisions": m.collisions,
        "missed_step_deadlines": m.missed_commands,
        // The steady state's share, the election's apart: it costs more than the rest.
        "missed_step_deadlines_after_assignment": m
            .missed_commands_at_assignment
            .map(|at| m.missed_commands.saturating_sub(at)),
        "late_world_steps": m.late_steps,
        "behind_wall_clock_s": m.behind_wall_clock_s,
        "course_time_s": opt(m.arrived_s),
        "regeneration_time_s": opt(m.regeneration_time_s),
        "recovery_time_s": opt(m.recovery_time_s()),
        "mean_fp_deviation_m": opt(m.mean_fp_deviation_m()),
        "max_fp_deviation_m": opt(m.max_fp_deviation_m),
        "min_robot_distance_m": opt(m.min_robot_distance_m),
        "min_obstacle_clearance_m": opt(m.min_obstacle_clearance_m),
        "formation_leader": m.fl,
        "first_assignment_s": opt(m.first_assigned_s),
        "events": events,
    })
}
