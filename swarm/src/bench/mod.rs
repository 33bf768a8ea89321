//! `swarm bench`: the transport's latency, the control loop's sense-to-act time, speed and
//! memory at each agent count; bench.json and a table.

pub mod control_loop;
pub mod socket_agent;
pub mod socket_loop;
pub mod transport;
pub mod wire;

use serde_json::{json, Value};
use shared_types::process::termination_requested;
use std::path::{Path, PathBuf};
use transport::{Transport, Wait};

/// Percentiles of a set of times, ns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Percentiles {
    pub p50: u64,
    pub p99: u64,
    pub p999: u64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `ns` (sorted in place); zeros for none.
    pub fn of(ns: &mut [u64]) -> Self {
        if ns.is_empty() {
            return Self::default();
        }
        ns.sort_unstable();
        let at = |q: f64| ns[(((ns.len() as f64) * q).ceil() as usize).clamp(1, ns.len()) - 1];
        Self {
            p50: at(0.50),
            p99: at(0.99),
            p999: at(0.999),
        }
    }
}

/// What to measure.
pub struct BenchPlan {
    pub agents: Vec<usize>,
    pub out_dir: PathBuf,
    pub bin_dir: PathBuf,
    /// Round trips per transport and wait.
    pub rounds: usize,
    /// Simulated seconds of each loop run.
    pub loop_duration_s: f64,
    /// Every run id of the bench starts with this.
    pub run_prefix: String,
    pub realtime: RealtimePlan,
}

/// The realtime runs of the open field.
pub struct RealtimePlan {
    /// Agent counts (none by default).
    pub agents: Vec<usize>,
    /// Simulated (and wall) seconds of each run.
    pub duration_s: f64,
    /// Control period, s.
    pub dt_s: f64,
}

/// Why a bench wrote no bench.json.
#[derive(Debug, Clone, PartialEq)]
pub enum BenchError {
    /// SIGINT or SIGTERM: the measurement under way was cut short, so none is kept.
    Interrupted,
    /// A measurement could not be made (what, and why).
    Failed(String),
}

impl std::fmt::Display for BenchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BenchError::Interrupted => write!(f, "interrupted"),
            BenchError::Failed(e) => write!(f, "{e}"),
        }
    }
}

/// The result of one measurement; once a stop was asked for, whatever it gave is cut short.
fn kept<T>(r: Result<T, String>) -> Result<T, BenchError> {
    if termination_requested() {
        return Err(BenchError::Interrupted);
    }
    r.map_err(BenchError::Failed)
}

/// Runs every measurement, writes bench.json, returns it.
pub fn bench(plan: &BenchPlan, say: &dyn Fn(&str)) -> Result<Value, BenchError> {
    std::fs::create_dir_all(&plan.out_dir).map_err(|e| {
        BenchError::Failed(format!("cannot create {}: {e}", plan.out_dir.display()))
    })?;
    let mut transport = vec![];
    for t in [
        Transport::ScanService,
        Transport::Iceoryx2Raw,
        Transport::UnixDatagram,
    ] {
        for w in [Wait::Polling, Wait::Blocking] {
            say(&format!("transport {} {}", t.name(), w.name()));
            let id = format!("{}-{}-{}", plan.run_prefix, t.name(), w.name());
            let p = kept(transport::measure(&plan.bin_dir, &id, t, w, plan.rounds))?;
            transport.push(json!({
                "name": t.name(),
                "wait": w.name(),
                "payload_bytes": transport::PAYLOAD_BYTES,
                "rounds": plan.rounds,
                "one_way_ns": {"p50": p.p50, "p99": p.p99, "p999": p.p999},
            }));
        }
    }
    let mut loops = vec![];
    for &n in &plan.agents {
        say(&format!("control loop with {n} agents"));
        let id = format!("{}-loop-{n}", plan.run_prefix);
        let r = kept(control_loop::measure(
            &plan.bin_dir,
            &plan.out_dir,
            &id,
            n,
            plan.loop_duration_s,
        ))?;
        loops.push(json!({
            "agents": r.agents,
            "steps": r.steps,
            "sense_to_act_ns": {"p50": r.sense_to_act.p50, "p99": r.sense_to_act.p99},
            "unix_datagram_sense_to_act_ns": {"p50": r.unix_datagram.p50, "p99": r.unix_datagram.p99},
            "realtime_factor": (r.realtime_factor * 10.0).round() / 10.0,
            "agent_rss_bytes": r.agent_rss_bytes,
            "agent_pss_bytes": r.agent_pss_bytes,
            "peak_rss_bytes": r.peak_rss_bytes.iter().map(|(p, b)| (p.to_string(), json!(b))).collect::<serde_json::Map<_, _>>(),
        }));
    }
    let mut realtime = vec![];
    for &n in &plan.realtime.agents {
        say(&format!("realtime run with {n} agents"));
        let id = format!("{}-realtime-{n}", plan.run_prefix);
        let r = kept(control_loop::realtime(
            &plan.bin_dir,
            &plan.out_dir,
            &id,
            n,
            &plan.realtime,
        ))?;
        realtime.push(json!({
            "agents": r.agents,
            "dt_s": r.dt_s,
            "steps": r.steps,
            "missed_step_deadlines": r.missed_step_deadlines,
            "missed_step_deadlines_after_assignment": r.missed_after_assignment,
            "late_world_steps": r.late_world_steps,
            "behind_wall_clock_s": r.behind_wall_clock_s,
            "first_assignment_s": r.first_assignment_s,
            "collisions": r.collisions,
            "broken": r.broken,
        }));
    }
    let doc = json!({
        "machine": crate::sweep::machine(),
        "build": if cfg!(debug_assertions) { "debug" } else { "release" },
        "transport": transport,
        "loop": loops,
        "realtime": realtime,
    });
    let path = plan.out_dir.join("bench.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&doc).expect("JSON") + "\n",
    )
    .map_err(|e| BenchError::Failed(format!("cannot write {}: {e}", path.display())))?;
    Ok(doc)
}

fn us(ns: &Value) -> String {
    ns.as_u64()
        .map_or("-".into(), |v| format!("{:.1}", v as f64 / 1000.0))
}

/// The table `swarm bench` prints.
pub fn table(doc: &Value) -> String {
    let m = &doc["machine"];
    let mut out = vec![
        format!(
            "machine: {} cores, {}, {} ({} build)",
            m["cores"],
            m["cpu"].as_str().unwrap_or("?"),
            m["os"].as_str().unwrap_or("?"),
            doc["build"].as_str().unwrap_or("?")
        ),
        "transport (one way, us)        p50      p99     p999".to_string(),
    ];
    for t in doc["transport"].as_array().into_iter().flatten() {
        let l = &t["one_way_ns"];
        out.push(format!(
            "  {:<14} {:<9} {:>8} {:>8} {:>8}",
            t["name"].as_str().unwrap_or("?"),
            t["wait"].as_str().unwrap_or("?"),
            us(&l["p50"]),
            us(&l["p99"]),
            us(&l["p999"])
        ));
    }
    out.push(
        "control loop       sense-to-act us (p50 / p99)   unix datagram (p50 / p99)   x real time   agent RSS (PSS)   world-sim, tracker RSS"
            .into(),
    );
    for l in doc["loop"].as_array().into_iter().flatten() {
        out.push(format!(
            "  {:>3} agents       {:>8} / {:<8}             {:>8} / {:<8}      {:>8}   {:>6.1} MB ({:.1})   {:.1}, {:.1} MB",
            l["agents"].as_u64().unwrap_or(0),
            us(&l["sense_to_act_ns"]["p50"]),
            us(&l["sense_to_act_ns"]["p99"]),
            us(&l["unix_datagram_sense_to_act_ns"]["p50"]),
            us(&l["unix_datagram_sense_to_act_ns"]["p99"]),
            l["realtime_factor"],
            l["agent_rss_bytes"].as_f64().unwrap_or(0.0) / 1e6,
            l["agent_pss_bytes"].as_f64().unwrap_or(0.0) / 1e6,
            l["peak_rss_bytes"]["world-sim"].as_f64().unwrap_or(0.0) / 1e6,
            l["peak_rss_bytes"]["tracker-emulator"].as_f64().unwrap_or(0.0) / 1e6
        ));
    }
    let realtime = doc["realtime"].as_array().into_iter().flatten();
    for (i, r) in realtime.enumerate() {
        if i == 0 {
            out.push(
                "realtime           steps   missed step deadlines (after assigned)   late world steps (behind)   assigned at   collisions   broken"
                    .into(),
            );
        }
        let commands = r["steps"].as_f64().unwrap_or(0.0) * r["agents"].as_f64().unwrap_or(0.0);
        let missed = r["missed_step_deadlines"].as_f64().unwrap_or(0.0);
        out.push(format!(
            "  {:>3} agents     {:>7}   {:>38}   {:>25}   {:>11}   {:>10}   {}",
            r["agents"].as_u64().unwrap_or(0),
            r["steps"].as_u64().unwrap_or(0),
            format!(
                "{missed} ({:.2}%) ({})",
                100.0 * missed / commands.max(1.0),
                r["missed_step_deadlines_after_assignment"]
                    .as_u64()
                    .map_or("-".into(), |a| a.to_string())
            ),
            format!(
                "{} ({:.2} s)",
                r["late_world_steps"].as_u64().unwrap_or(0),
                r["behind_wall_clock_s"].as_f64().unwrap_or(0.0)
            ),
            r["first_assignment_s"]
                .as_f64()
                .map_or("never".into(), |t| format!("{t:.2} s")),
            r["collisions"].as_u64().unwrap_or(0),
            if r["broken"].as_bool().unwrap_or(false) {
                "yes"
            } else {
                "no"
            }
        ));
    }
    out.join("\n")
}

/// Where bench.json goes by default.
pub fn default_out() -> &'static Path {
    Path::new("swarm-out/bench")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let mut v: Vec<u64> = (1..=1000).rev().collect();
        let p = Percentiles::of(&mut v);
        assert_eq!((p.p50, p.p99, p.p999), (500, 990, 999));
        assert_eq!(Percentiles::of(&mut []), Percentiles::default());
        let mut one = [7];
        assert_eq!(Percentiles::of(&mut one).p999, 7);
    }

    #[test]
    fn the_realtime_row_gives_the_missed_share_to_a_hundredth_of_a_percent() {
        // 54 of 256 x 1,500 commands: 0.014%, which one decimal showed as 0.0%.
        let doc = serde_json::json!({"realtime": [{
            "agents": 256, "steps": 1500, "missed_step_deadlines": 54,
            "missed_step_deadlines_after_assignment": 4, "late_world_steps": 22,
            "behind_wall_clock_s": 0.18, "first_assignment_s": 3.84, "collisions": 0,
            "broken": false,
        }]});
        let t = table(&doc);
        let row = t
            .lines()
            .find(|l| l.contains("256 agents"))
            .expect("a 256-agent row");
        assert!(row.contains("54 (0.01%) (4)"), "{row}");
        assert!(
            row.contains("22 (0.18 s)") && row.contains("3.84 s"),
            "{row}"
        );
    }
}
