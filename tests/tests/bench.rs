//! `swarm bench` (issue 6): bench.json has what the contract says, with figures that make
//! sense (no wall-clock limits: the machine is shared), and nothing of its runs is left.

use std::time::{Duration, Instant};
use swarm_tests::{
    bin_dir, interrupt, leftovers_of_runs, processes_with, read_json, root, run_report,
    start_swarm, swarm, unique,
};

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
    // Its share of the machine: no more than its resident memory, at its peak.
    let pss = l["agent_pss_bytes"].as_u64().unwrap();
    assert!(
        pss > 0 && pss <= l["agent_rss_bytes"].as_u64().unwrap(),
        "{l}"
    );
    // Every kind of process of the run, the agent's being the largest agent's.
    let peaks = &l["peak_rss_bytes"];
    assert_eq!(peaks["robot-agent"], l["agent_rss_bytes"], "{l}");
    for p in ["world-sim", "tracker-emulator"] {
        assert!(peaks[p].as_u64().is_some_and(|b| b > 1_000_000), "{p}: {l}");
    }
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
    let after = r["missed_step_deadlines_after_assignment"].as_u64();
    assert!(
        after.is_some_and(|a| a <= r["missed_step_deadlines"].as_u64().unwrap()),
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

/// Ctrl-C during a bench ends it at once, with exit status 130, no bench.json (the
/// measurement under way was cut short), and nothing of its runs left behind.
#[test]
fn an_interrupted_bench_writes_nothing_and_leaves_nothing() {
    let (id, out) = unique("bench-int");
    let out_s = out.display().to_string();
    let args = [
        "bench",
        "--agents",
        "3",
        "--rounds",
        "100",
        "--loop-duration-s",
        "600",
        "--out",
        &out_s,
        "--run-id",
        &id,
    ];
    let child = start_swarm(&args);
    // Interrupted once the control loop's agents are up (the transport is measured first).
    let loop_id = format!("{id}-loop-3");
    let start = Instant::now();
    while processes_with(&format!("{loop_id} ")).len() < 3
        && start.elapsed() < Duration::from_secs(60)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        processes_with(&format!("{loop_id} ")).len() >= 3,
        "the loop's agents never started"
    );
    let stderr = interrupt(child);
    assert!(stderr.contains("bench interrupted"), "{stderr}");
    assert!(
        !out.join("bench.json").exists(),
        "a cut-short bench.json was written"
    );
    assert!(processes_with(&id).is_empty(), "{:?}", processes_with(&id));
    assert!(
        leftovers_of_runs(&id).is_empty(),
        "{:?}",
        leftovers_of_runs(&id)
    );
}

/// The socket column is the same loop: run over Unix datagram sockets, the same world,
/// tracker and agent code drive the robots where a lockstep run over iceoryx2 drives them (to
/// trace.csv's 10 um), so what differs between the two is the transport alone.
#[test]
fn the_loop_over_sockets_drives_the_robots_as_a_run_does() {
    let (id, out) = unique("same-loop");
    std::fs::create_dir_all(&out).unwrap();
    let path = out.join("open-3.toml");
    let text = shared_types::scenario::open_field(3, 3.0, 0.02, "lockstep");
    std::fs::write(&path, &text).unwrap();
    let (report, _, run_out) =
        run_report(&path.display().to_string(), "same-loop-run", &["--trace"]);
    assert_eq!(report["ended_by"], "duration", "{report}");
    assert_eq!(report["broken"], false, "{report}");

    let steps = 120; // 2.4 s: the election, then the formation under way
    let s = shared_types::scenario::load(&path, &[]).unwrap();
    let sockets = std::env::temp_dir().join(format!("swarm-{id}-sockets"));
    let got = swarm::bench::socket_loop::measure(&bin_dir(), &sockets, &path, &s, steps);
    let _ = std::fs::remove_dir_all(&sockets);
    let got = got.expect("the loop over sockets runs");

    // The run's truth at t = 120 steps is the world after 120 steps.
    let t = format!("{:.2}", steps as f64 * s.dt_s);
    let trace = std::fs::read_to_string(run_out.join("trace.csv")).unwrap();
    let rows: Vec<Vec<f64>> = trace
        .lines()
        .skip(1)
        .filter(|l| l.split(',').next() == Some(t.as_str()))
        .map(|l| l.split(',').take(5).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3, "three robots at t = {t}");
    for r in &rows {
        let i = r[1] as usize;
        let p = got.poses[i];
        let start = s.robots[i].pose();
        assert!(p.x - start.x > 0.1, "robot {i} drove: {p:?} from {start:?}");
        for (ours, run) in [(p.x, r[2]), (p.y, r[3]), (p.yaw, r[4])] {
            assert!(
                (ours - run).abs() <= 1e-5,
                "robot {i} at t = {t}: sockets {p:?}, the run {r:?}"
            );
        }
    }
}
