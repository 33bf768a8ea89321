//! `swarm sweep` (issue 5): trials per value and shape, each a run of its own; sweep.csv,
//! sweep.json and sweep.svg agree with the trials' own reports; Ctrl-C keeps what finished.

use serde_json::Value;
use std::time::{Duration, Instant};
use swarm_tests::{
    interrupt, leftovers_of_runs, processes_with, read_json, start_swarm, swarm, unique,
};

#[test]
fn a_sweep_tables_the_trials_reports() {
    let (id, out) = unique("sweep");
    let out_s = out.display().to_string();
    let o = swarm(
        &[
            "sweep",
            "scenarios/funnel.toml",
            "--param",
            "formation.speed_mps",
            "--values",
            "0.07,0.11",
            "--trials",
            "2",
            "--shapes",
            "line,equilateral",
            "--out",
            &out_s,
            "--run-id",
            &id,
            "--quiet",
        ],
        Duration::from_secs(600),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "param,value,shape,trials,successes,success_rate,mean_regeneration_time_s,collisions,errors"
    );
    assert_eq!(lines.len(), 1 + 2 * 2, "a row per value and shape: {csv}");
    let doc = read_json(&out.join("sweep.json"));
    assert_eq!(doc["complete"], true);
    assert_eq!(doc["runs"].as_array().unwrap().len(), 8);
    // Every row recounted from the trials' own report.json files.
    for line in &lines[1..] {
        let c: Vec<&str> = line.split(',').collect();
        assert_eq!(c[0], "formation.speed_mps");
        let (value, shape) = (c[1], c[2]);
        let mut successes = 0;
        let mut collisions = 0;
        for seed in 1..=2 {
            let r = read_json(
                &out.join("trials")
                    .join(format!("{value}-{shape}-{seed}"))
                    .join("report.json"),
            );
            assert_eq!(r["seed"], seed);
            assert_eq!(r["shape"], shape);
            let ok = r["completed"] == true && r["broken"] == false && r["collisions"] == 0;
            successes += ok as u32;
            collisions += r["collisions"].as_u64().unwrap();
        }
        assert_eq!(c[3], "2", "{line}");
        assert_eq!(c[4], successes.to_string(), "{line}");
        assert_eq!(c[7], collisions.to_string(), "{line}");
        assert_eq!(c[8], "0", "{line}");
    }
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 2, "a line per shape");
    assert!(leftovers_of_runs(&id).is_empty());
}

#[test]
fn bad_sweep_input_is_a_user_error() {
    for (args, says) in [
        (
            "--param formation.speed_mps --values 0.07 --trials 0",
            "--trials",
        ),
        (
            "--param formation.nonsense --values 1 --trials 1",
            "nonsense",
        ),
        (
            "--param formation.speed_mps --values fast --trials 1",
            "fast",
        ),
        (
            "--param formation.speed_mps --values 0.07 --trials 1 --shapes circle",
            "circle",
        ),
    ] {
        let mut a = vec!["sweep"];
        a.extend(args.split_whitespace());
        let o = swarm(&a, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(err.contains(says), "{a:?}: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
}

#[test]
fn an_interrupted_sweep_keeps_the_finished_trials_and_leaves_nothing() {
    let (id, out) = unique("sweep-int");
    let out_s = out.display().to_string();
    let child = start_swarm(&[
        "sweep",
        "scenarios/open.toml",
        "--param",
        "formation.speed_mps",
        "--values",
        "0.07,0.08,0.09",
        "--trials",
        "20",
        "--jobs",
        "1",
        "--out",
        &out_s,
        "--run-id",
        &id,
        "--quiet",
    ]);
    // Once two trials are in sweep.json (a watchdog, not a time limit), Ctrl-C.
    let json = out.join("sweep.json");
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(300) {
        if std::fs::read_to_string(&json)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .is_some_and(|d| d["trials_finished"].as_u64() >= Some(2))
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let err = interrupt(child);
    assert!(err.contains("interrupted"), "{err}");
    let doc = read_json(&json);
    assert_eq!(doc["complete"], false);
    let runs = doc["runs"].as_array().unwrap();
    assert!(
        runs.len() >= 2 && runs.len() < 60,
        "{} trials kept",
        runs.len()
    );
    // What is kept is what finished: each with its own complete report.
    for r in runs {
        let dir = out.join("trials").join(format!(
            "{}-{}-{}",
            r["value"].as_str().unwrap(),
            r["shape"].as_str().unwrap(),
            r["seed"]
        ));
        let rep = read_json(&dir.join("report.json"));
        assert_eq!(rep["completed"], r["completed"]);
        assert_ne!(rep["ended_by"], "interrupted");
    }
    let out_s = out.display().to_string();
    assert!(
        processes_with(&out_s).is_empty(),
        "{:?}",
        processes_with(&out_s)
    );
    assert!(
        leftovers_of_runs(&id).is_empty(),
        "{:?}",
        leftovers_of_runs(&id)
    );
}
