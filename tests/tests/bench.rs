//! `swarm bench` (issue 6): bench.json has what the contract says, with figures that make
//! sense (no wall-clock limits: the machine is shared), and nothing of its runs is left.

use std::time::Duration;
use swarm_tests::{leftovers_of_runs, read_json, root, swarm, unique};

#[test]
fn bench_writes_every_transport_and_loop_figure() {
    let (id, out) = unique("bench");
    let out_s = out.display().to_string();
    let o = swarm(
        &[
            "bench",
            "--agents",
            "3",
            "--rounds",
            "300",
            "--loop-duration-s",
            "3",
            "--realtime-agents",
            "3",
            "--realtime-duration-s",
            "2",
            "--realtime-dt-s",
            "0.04",
            "--out",
            &out_s,
            "--run-id",
            &id,
        ],
        Duration::from_secs(600),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc = read_json(&out.join("bench.json"));
    let schema = read_json(&root().join("tests/contract/bench.schema.json"));
    let v = jsonschema::validator_for(&schema).unwrap();
    assert!(v.is_valid(&doc), "bench.json against the schema: {doc:#}");
    let t = doc["transport"].as_array().unwrap();
    assert_eq!(t.len(), 6, "three transports, two waits");
    for name in ["scan-service", "iceoryx2-raw", "unix-datagram"] {
        for wait in ["polling", "blocking"] {
            let e = t
                .iter()
                .find(|e| e["name"] == name && e["wait"] == wait)
                .unwrap_or_else(|| panic!("{name} {wait}"));
            assert_eq!(e["payload_bytes"], 40 + 4 * 360);
            let l = &e["one_way_ns"];
            let (a, b, c) = (
                l["p50"].as_u64().unwrap(),
                l["p99"].as_u64().unwrap(),
                l["p999"].as_u64().unwrap(),
            );
            assert!(0 < a && a <= b && b <= c, "{name} {wait}: {l}");
        }
    }
    let l = &doc["loop"].as_array().unwrap()[0];
    assert_eq!(l["agents"], 3);
    assert!(l["realtime_factor"].as_f64().unwrap() > 0.0);
    assert!(l["agent_rss_bytes"].as_u64().unwrap() > 1_000_000, "{l}");
    let s = &l["sense_to_act_ns"];
    assert!(0 < s["p50"].as_u64().unwrap() && s["p50"].as_u64() <= s["p99"].as_u64());
    // The same loop over sockets (the bench fails if its robots did not drive).
    let u = &l["unix_datagram_sense_to_act_ns"];
    assert!(0 < u["p50"].as_u64().unwrap() && u["p50"].as_u64() <= u["p99"].as_u64());
    // The realtime run: world-sim's counts, at most one missed command a robot a step.
    let r = &doc["realtime"].as_array().unwrap()[0];
    assert_eq!(r["agents"], 3);
    assert_eq!(r["dt_s"], 0.04);
    let steps = r["steps"].as_u64().unwrap();
    assert!((45..=51).contains(&steps), "2 s of 0.04 s steps: {r}");
    assert!(
        r["missed_step_deadlines"].as_u64().unwrap() <= 3 * steps,
        "{r}"
    );
    assert!(r["late_world_steps"].as_u64().unwrap() <= steps, "{r}");
    // However late some answers came, the rounds waited for them: the formation was assigned.
    let assigned = r["first_assignment_s"].as_f64();
    assert!(assigned.is_some_and(|t| (0.0..2.0).contains(&t)), "{r}");
    // Three robots standing at their FPs in an open field: nothing to hit, nothing to break.
    assert_eq!(r["collisions"], 0, "{r}");
    assert_eq!(r["broken"], false, "{r}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("scan-service")
            && stdout.contains("3 agents")
            && stdout.contains("realtime")
            && stdout.contains("collisions")
            && stdout.contains(" cores, "),
        "{stdout}"
    );
    assert!(
        leftovers_of_runs(&id).is_empty(),
        "{:?}",
        leftovers_of_runs(&id)
    );
    let socks: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(&id))
        .collect();
    assert!(socks.is_empty(), "socket files left: {socks:?}");
}
