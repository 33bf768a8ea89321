//! The control loop at N agents: a generated open-field scenario run in lockstep, world-sim
//! timing each step from its first scan sent to the last command back (sense to act); its
//! speed against real time; the agents' peak resident memory. Beside it, the same loop shape
//! over Unix datagram sockets: world to N echo processes and back, a scan-sized message each
//! way, with no control in between.

use super::transport::{Transport, Wait};
use super::Percentiles;
use crate::run::{run, RunOptions};
use shared_types::scenario;
use shared_types::shape::{Shape, ShapeKind};
use std::path::Path;
use std::time::{Duration, Instant};

/// What one agent count came to.
pub struct LoopResult {
    pub agents: usize,
    pub sense_to_act: Percentiles,
    pub unix_datagram: Percentiles,
    /// Simulated seconds per wall second while stepping.
    pub realtime_factor: f64,
    /// The largest peak resident memory of an agent process, bytes.
    pub agent_rss_bytes: u64,
    pub steps: usize,
}

/// An open-field scenario of `n` robots standing at the FPs of an equilateral lattice behind
/// the leader, driving straight for `duration_s` at a control period of `dt_s`, in `mode`
/// ("lockstep" or "realtime").
pub fn open_field(n: usize, duration_s: f64, dt_s: f64, mode: &str) -> String {
    let shape = Shape::new(ShapeKind::Equilateral, n, 0.36);
    let robots: String = shape
        .ideal_m
        .iter()
        .map(|p| format!("[[robots]]\npose = [{:.3}, {:.3}, 0.0]\n", p.x, p.y))
        .collect();
    format!(
        "name = \"bench-open-{n}\"\nseed = 1\nmode = \"{mode}\"\ndt_s = {dt_s}\nduration_s = {duration_s}\n\
         [formation]\nshape = \"equilateral\"\nshapes = [\"equilateral\"]\nspeed_mps = 0.07\ndestination = [30.0, 0.0]\n\
         [leader]\nwaypoints = [[0.0, 0.0], [30.0, 0.0]]\n{robots}"
    )
}

/// [`open_field`], parsed and checked.
fn open_field_scenario(
    n: usize,
    duration_s: f64,
    dt_s: f64,
    mode: &str,
) -> Result<scenario::Scenario, String> {
    let s =
        scenario::parse(&open_field(n, duration_s, dt_s, mode), &[]).map_err(|e| e.to_string())?;
    scenario::validate(&s).map_err(|e| e.to_string())?;
    Ok(s)
}

/// Runs the loop with `n` agents for `duration_s` simulated seconds.
pub fn measure(
    bin_dir: &Path,
    out: &Path,
    run_id: &str,
    n: usize,
    duration_s: f64,
) -> Result<LoopResult, String> {
    let s = open_field_scenario(n, duration_s, 0.02, "lockstep")?;
    let dir = out.join(format!("loop-{n}"));
    let times = dir.join("step_times.txt");
    let opts = RunOptions {
        out_dir: dir.clone(),
        progress: false,
        bin_dir: bin_dir.to_path_buf(),
        run_id: run_id.to_string(),
        trace: false,
        step_times: Some(times.clone()),
    };
    let outcome = run(&s, &opts).map_err(|e| e.to_string())?;
    if let Some(why) = outcome.crashed {
        return Err(why);
    }
    let text = std::fs::read_to_string(&times).map_err(|e| format!("{}: {e}", times.display()))?;
    let mut ns: Vec<u64> = text.lines().filter_map(|l| l.trim().parse().ok()).collect();
    let steps = ns.len();
    if steps < 10 {
        return Err(format!("only {steps} steps timed"));
    }
    // The steps' wall time from world-sim's own clock: first line after the timings.
    let loop_s = loop_seconds(&text)
        .unwrap_or_else(|| outcome.report["wall_time_s"].as_f64().unwrap_or(f64::NAN));
    let realtime_factor = steps as f64 * s.dt_s / loop_s;
    // The first steps include the agents' start-up (the election); leave them out.
    let mut steady: Vec<u64> = ns.split_off(ns.len().min(50));
    let sense_to_act = Percentiles::of(&mut steady);
    let agent_rss_bytes = outcome
        .peak_rss
        .iter()
        .filter(|(name, _)| name.starts_with("robot-agent"))
        .map(|(_, b)| *b)
        .max()
        .unwrap_or(0);
    let unix_datagram = unix_loop(bin_dir, &format!("{run_id}-unix"), n, steps.min(2000))?;
    Ok(LoopResult {
        agents: n,
        sense_to_act,
        unix_datagram,
        realtime_factor,
        agent_rss_bytes,
        steps,
    })
}

/// What a realtime run of N agents came to.
pub struct RealtimeResult {
    pub agents: usize,
    pub dt_s: f64,
    pub steps: u64,
    /// Commands of active robots not in by the end of their step (world-sim's count).
    pub missed_step_deadlines: u64,
    /// Steps whose scans world-sim sent after the step had ended.
    pub late_world_steps: u64,
    /// When every robot first had its FP, s; `None` if never.
    pub first_assignment_s: Option<f64>,
    /// Collisions in the run (the report's count).
    pub collisions: u64,
    /// Whether the formation broke (the report's flag).
    pub broken: bool,
}

/// Runs the open field with `n` agents in realtime for the duration and at the control period
/// `plan` gives.
pub fn realtime(
    bin_dir: &Path,
    out: &Path,
    run_id: &str,
    n: usize,
    plan: &super::RealtimePlan,
) -> Result<RealtimeResult, String> {
    let s = open_field_scenario(n, plan.duration_s, plan.dt_s, "realtime")?;
    let opts = RunOptions {
        out_dir: out.join(format!("realtime-{n}")),
        progress: false,
        bin_dir: bin_dir.to_path_buf(),
        run_id: run_id.to_string(),
        trace: false,
        step_times: None,
    };
    let outcome = run(&s, &opts).map_err(|e| e.to_string())?;
    if let Some(why) = outcome.crashed {
        return Err(why);
    }
    let r = &outcome.report;
    let count = |k: &str| r[k].as_u64().ok_or(format!("report.json has no {k}"));
    Ok(RealtimeResult {
        agents: n,
        dt_s: s.dt_s,
        steps: count("steps")?,
        missed_step_deadlines: count("missed_step_deadlines")?,
        late_world_steps: count("late_world_steps")?,
        first_assignment_s: r["first_assignment_s"].as_f64(),
        collisions: count("collisions")?,
        broken: r["broken"]
            .as_bool()
            .ok_or("report.json has no broken".to_string())?,
    })
}

/// world-sim's `# loop_s S` line, if written.
fn loop_seconds(text: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix("# loop_s "))
        .and_then(|v| v.trim().parse().ok())
}

/// The same loop shape over Unix datagram sockets, blocking: per step, a scan-sized datagram
/// to each of `n` echo processes, which send a flags-sized datagram to each other (as the
/// agents' flags go to every agent) and answer; ns per step from the first scan sent to the
/// last answer. No physics, control or tracker: only the messages.
pub fn unix_loop(
    bin_dir: &Path,
    base: &str,
    n: usize,
    steps: usize,
) -> Result<Percentiles, String> {
    // Placed as a lockstep run of n agents is: with few, the bench (world-sim's part here)
    // and the echoes share one CPU.
    let place = crate::launch::placement(
        true,
        n,
        &crate::launch::allowed_cpus(),
        crate::launch::current_cpu(),
    );
    let cpu = place.map(|p| p.children);
    let _pinned = cpu.and_then(|c| crate::launch::pin_this_thread(&[c]));
    let mut ends = vec![];
    let mut children = vec![];
    for i in 0..n {
        let id = format!("{base}-{i}");
        let peers = format!("{i}/{n}");
        ends.push(super::transport::End::open(
            Transport::UnixDatagram,
            &id,
            true,
            Wait::Blocking,
        )?);
        let args: Vec<String> = [
            "bench-echo",
            "--transport",
            "unix-datagram",
            "--wait",
            "blocking",
            "--id",
            &id,
            "--peers",
            &peers,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        children.push(
            crate::launch::spawn_on(bin_dir, "swarm", &args, cpu).map_err(|e| e.to_string())?,
        );
    }
    let result = (|| {
        for e in ends.iter_mut() {
            e.hello(Wait::Blocking)?;
        }
        let mut ns = Vec::with_capacity(steps);
        for k in 1..=steps as u64 {
            let t0 = Instant::now();
            for e in ends.iter_mut() {
                e.send(k);
            }
            for e in ends.iter_mut() {
                e.recv_seq(k, Wait::Blocking)?;
            }
            ns.push(t0.elapsed().as_nanos() as u64);
        }
        let mut steady = ns.split_off(ns.len().min(50));
        Ok(Percentiles::of(&mut steady))
    })();
    for e in ends.iter_mut() {
        e.send(super::transport::END);
    }
    for c in children.iter_mut() {
        let _ = crate::launch::wait_or_kill(c, Duration::from_secs(2));
    }
    result
}
