//! What a sweep found: one outcome per trial, and the table of success rates per value and
//! shape that sweep.csv, sweep.json and sweep.svg show. Pure.

use serde_json::{json, Value};

/// What one trial (one run of one value, shape and seed) came to.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub value: String,
    pub shape: String,
    pub seed: u64,
    /// `None`: the trial could not run (twice); `error` says why.
    pub run: Option<RunFacts>,
    pub error: Option<String>,
}

/// The figures of a run's report that a sweep uses.
#[derive(Clone, Debug, PartialEq)]
pub struct RunFacts {
    pub completed: bool,
    pub broken: bool,
    pub collisions: u64,
    pub regeneration_time_s: Option<f64>,
    pub recovery_time_s: Option<f64>,
    pub course_time_s: Option<f64>,
    pub wall_time_s: f64,
}

impl RunFacts {
    /// From a report.json; `None` if a key the contract promises is missing.
    pub fn from_report(r: &Value) -> Option<Self> {
        Some(Self {
            completed: r["completed"].as_bool()?,
            broken: r["broken"].as_bool()?,
            collisions: r["collisions"].as_u64()?,
            regeneration_time_s: r["regeneration_time_s"].as_f64(),
            recovery_time_s: r["recovery_time_s"].as_f64(),
            course_time_s: r["course_time_s"].as_f64(),
            wall_time_s: r["wall_time_s"].as_f64().unwrap_or(0.0),
        })
    }

    /// The paper's success: the course completed, the formation never broken, no collision.
    pub fn success(&self) -> bool {
        self.completed && !self.broken && self.collisions == 0
    }
}

/// One row of sweep.csv: a value and a shape over its trials.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub value: String,
    pub shape: String,
    /// Trials that ran (errors not counted).
    pub trials: u32,
    pub successes: u32,
    /// Successes over trials that ran; `None` if none ran.
    pub success_rate: Option<f64>,
    /// Mean over the trials that regenerated, s.
    pub mean_regeneration_time_s: Option<f64>,
    /// Mean over the trials whose failures were recovered from, s.
    pub mean_recovery_time_s: Option<f64>,
    /// Collisions summed over the trials.
    pub collisions: u64,
    /// Trials that could not run.
    pub errors: u32,
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (n, sum) = xs.fold((0u32, 0.0), |(n, s), x| (n + 1, s + x));
    (n > 0).then(|| sum / n as f64)
}

/// The table, a row per (value, shape) in the order given.
pub fn table(values: &[String], shapes: &[String], outcomes: &[Outcome]) -> Vec<Row> {
    let mut rows = vec![];
    for v in values {
        for s in shapes {
            let of: Vec<&Outcome> = outcomes
                .iter()
                .filter(|o| &o.value == v && &o.shape == s)
                .collect();
            let ran: Vec<&RunFacts> = of.iter().filter_map(|o| o.run.as_ref()).collect();
            let successes = ran.iter().filter(|r| r.success()).count() as u32;
            let trials = ran.len() as u32;
            rows.push(Row {
                value: v.clone(),
                shape: s.clone(),
                trials,
                successes,
                success_rate: (trials > 0).then(|| successes as f64 / trials as f64),
                mean_regeneration_time_s: mean(ran.iter().filter_map(|r| r.regeneration_time_s)),
                mean_recovery_time_s: mean(ran.iter().filter_map(|r| r.recovery_time_s)),
                collisions: ran.iter().map(|r| r.collisions).sum(),
                errors: of.iter().filter(|o| o.run.is_none()).count() as u32,
            });
        }
    }
    rows
}

/// The header of sweep.csv (the contract's columns).
pub const CSV_HEADER: &str =
    "param,value,shape,trials,successes,success_rate,mean_regeneration_time_s,collisions,errors";

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.digits$}"))
}

/// sweep.csv: the header and a line per row; an empty cell where there is no figure.
pub fn csv(param: &str, rows: &[Row]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows {
        out.push_str(&format!(
            "{param},{},{},{},{},{},{},{},{}\n",
            r.value,
            r.shape,
            r.trials,
            r.successes,
            opt(r.success_rate, 4),
            opt(r.mean_regeneration_time_s, 3),
            r.collisions,
            r.errors
        ));
    }
    out
}

/// A row as JSON.
pub fn row_json(r: &Row) -> Value {
    json!({
        "value": r.value,
        "shape": r.shape,
        "trials": r.trials,
        "successes": r.successes,
        "success_rate": r.success_rate,
        "mean_regeneration_time_s": r.mean_regeneration_time_s,
        "mean_recovery_time_s": r.mean_recovery_time_s,
        "collisions": r.collisions,
        "errors": r.errors,
    })
}

/// A trial as JSON.
pub fn outcome_json(o: &Outcome) -> Value {
    match &o.run {
        Some(r) => json!({
            "value": o.value, "shape": o.shape, "seed": o.seed,
            "success": r.success(), "completed": r.completed, "broken": r.broken,
            "collisions": r.collisions, "regeneration_time_s": r.regeneration_time_s,
            "recovery_time_s": r.recovery_time_s, "course_time_s": r.course_time_s,
            "wall_time_s": r.wall_time_s,
        }),
        None => json!({
            "value": o.value, "shape": o.shape, "seed": o.seed, "error": o.error,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ran(value: &str, shape: &str, seed: u64, ok: bool, regen: Option<f64>) -> Outcome {
        Outcome {
            value: value.into(),
            shape: shape.into(),
            seed,
            run: Some(RunFacts {
                completed: ok,
                broken: false,
                collisions: if ok { 0 } else { 2 },
                regeneration_time_s: regen,
                recovery_time_s: None,
                course_time_s: Some(80.0),
                wall_time_s: 0.5,
            }),
            error: None,
        }
    }

    #[test]
    fn rows_count_successes_means_and_errors() {
        let values = vec!["0.24".to_string(), "0.12".to_string()];
        let shapes = vec!["line".to_string()];
        let mut outcomes = vec![
            ran("0.24", "line", 1, true, Some(5.0)),
            ran("0.24", "line", 2, true, Some(6.0)),
            ran("0.24", "line", 3, false, None),
        ];
        outcomes.push(Outcome {
            value: "0.24".into(),
            shape: "line".into(),
            seed: 4,
            run: None,
            error: Some("world-sim could not start".into()),
        });
        let rows = table(&values, &shapes, &outcomes);
        assert_eq!(rows.len(), 2);
        let r = &rows[0];
        assert_eq!(
            (r.trials, r.successes, r.errors, r.collisions),
            (3, 2, 1, 2)
        );
        assert!((r.success_rate.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert!((r.mean_regeneration_time_s.unwrap() - 5.5).abs() < 1e-12);
        // No trial of 0.12: no rate, no mean.
        assert_eq!((rows[1].trials, rows[1].success_rate), (0, None));
        let text = csv("obstacles.0.funnel.path_width_m", &rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(
            lines[1],
            "obstacles.0.funnel.path_width_m,0.24,line,3,2,0.6667,5.500,2,1"
        );
        assert_eq!(
            lines[2],
            "obstacles.0.funnel.path_width_m,0.12,line,0,0,,,0,0"
        );
    }

    #[test]
    fn success_is_completed_unbroken_and_without_collision() {
        let mut f = ran("v", "line", 1, true, None).run.unwrap();
        assert!(f.success());
        f.broken = true;
        assert!(!f.success());
        f.broken = false;
        f.collisions = 1;
        assert!(!f.success());
    }
}
