//! The same scenario and seed, run twice in lockstep, give the same report (wall time aside).

use swarm_tests::run_report;

#[test]
fn same_seed_same_report() {
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    };
    let (a, _, da) = run_report("scenarios/open.toml", "det-a", &["--seed", "4"]);
    let (b, _, db) = run_report("scenarios/open.toml", "det-b", &["--seed", "4"]);
    assert_eq!(strip(a.clone()), strip(b), "two runs of seed 4 differ");
    let csv = |d: &std::path::Path| std::fs::read_to_string(d.join("deviation.csv")).unwrap();
    assert_eq!(csv(&da), csv(&db), "the deviation series differ");
    // And the seed matters: another seed gives another run.
    let (c, _, _) = run_report("scenarios/open.toml", "det-c", &["--seed", "5"]);
    assert_ne!(
        strip(a)["mean_fp_deviation_m"],
        strip(c)["mean_fp_deviation_m"]
    );
}
