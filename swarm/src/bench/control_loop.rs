//! The control loop at N agents: a generated open-field scenario run in lockstep, world-sim
//! timing each step from its first scan sent to the last command back (sense to act); its
//! speed against real time; the agents' peak resident memory. Beside it, the same loop over
//! Unix datagram sockets ([`super::socket_loop`]): the same world, tracker and agent code,
//! as many steps.

use super::socket_loop;
use super::Percentiles;
use crate::run::{run, RunOptions};
use shared_types::scenario;
use std::path::Path;

/// What one agent count came to.
pub struct LoopResult {
    pub agents: usize,
    pub sense_to_act: Percentiles,
    pub unix_datagram: Percentiles,
    /// Simulated seconds per wall second while stepping.
    pub realtime_factor: f64,
    /// The largest peak resident memory of an agent process, bytes.
    pub agent_rss_bytes: u64,
    /// The largest proportional set size of an agent process during the run, bytes: with the
    /// binary's, the libraries' and the shared memory's pages shared among the agents.
    pub agent_pss_bytes: u64,
    /// Peak resident memory of each kind of process of the run (the largest agent's for
    /// robot-agent), bytes, in the order [`PROCESSES`] names them.
    pub peak_rss_bytes: Vec<(&'static str, u64)>,
    pub steps: usize,
}

/// The run's processes whose peak resident memory the bench reports, the agents first (the
/// launcher runs in the bench's own process, beside the other measurements, so its peak is
/// not the run's).
pub const PROCESSES: [&str; 3] = ["robot-agent", "world-sim", "tracker-emulator"];

/// The largest of the figures `of` gives for processes of binary `binary` (named `binary`,
/// or `binary <robot>` for the agents); 0 if none.
fn largest_of(of: &[(String, u64)], binary: &str) -> u64 {
    of.iter()
        .filter(|(name, _)| name.split(' ').next() == Some(binary))
        .map(|(_, b)| *b)
        .max()
        .unwrap_or(0)
}

/// Steps left out of the sense-to-act figures at least (the start-up).
const MIN_SKIPPED_STEPS: usize = 50;

/// The percentiles of the step times `ns` after the first `skip`.
fn steady(mut ns: Vec<u64>, skip: usize) -> Percentiles {
    let mut rest = ns.split_off(ns.len().min(skip));
    Percentiles::of(&mut rest)
}

/// [`scenario::open_field`], parsed and checked.
fn open_field_scenario(
    n: usize,
    duration_s: f64,
    dt_s: f64,
    mode: &str,
) -> Result<scenario::Scenario, String> {
    let s = scenario::parse(&scenario::open_field(n, duration_s, dt_s, mode), &[])
        .map_err(|e| e.to_string())?;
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
        // After the start-up, when the bench's figures begin.
        pss_at_step: Some(MIN_SKIPPED_STEPS as u64),
    };
    let outcome = run(&s, &opts).map_err(|e| e.to_string())?;
    if let Some(why) = outcome.crashed {
        return Err(why);
    }
    let text = std::fs::read_to_string(&times).map_err(|e| format!("{}: {e}", times.display()))?;
    let ns: Vec<u64> = text.lines().filter_map(|l| l.trim().parse().ok()).collect();
    let steps = ns.len();
    if steps < 10 {
        return Err(format!("only {steps} steps timed"));
    }
    // The steps' wall time from world-sim's own clock: first line after the timings.
    let loop_s = loop_seconds(&text)
        .unwrap_or_else(|| outcome.report["wall_time_s"].as_f64().unwrap_or(f64::NAN));
    let realtime_factor = steps as f64 * s.dt_s / loop_s;
    // The first steps are the agents' start-up and the election (at 256 agents 94 steps):
    // left out, on both sides.
    let elected = outcome.report["first_assignment_s"]
        .as_f64()
        .map_or(0, |t| (t / s.dt_s).round() as usize);
    let skip = elected.max(MIN_SKIPPED_STEPS);
    let sense_to_act = steady(ns, skip);
    let peak_rss_bytes: Vec<(&str, u64)> = PROCESSES
        .iter()
        .map(|&p| (p, largest_of(&outcome.peak_rss, p)))
        .collect();
    let agent_rss_bytes = peak_rss_bytes[0].1; // PROCESSES begins with robot-agent
    let agent_pss_bytes = largest_of(&outcome.pss, "robot-agent");
    // The same loop over sockets, as many steps (the agents read the scenario from a file).
    let scenario_path = dir.join("scenario.toml");
    std::fs::write(
        &scenario_path,
        scenario::open_field(n, duration_s, 0.02, "lockstep"),
    )
    .map_err(|e| format!("{}: {e}", scenario_path.display()))?;
    // Socket paths are short (108 bytes at most), so not under `out`.
    let sock_dir = std::env::temp_dir().join(format!("swarm-{run_id}-sockets"));
    let sockets = socket_loop::measure(bin_dir, &sock_dir, &scenario_path, &s, steps);
    let _ = std::fs::remove_dir_all(&sock_dir);
    let sockets = sockets.map_err(|e| format!("the loop over Unix datagram sockets: {e}"))?;
    let course_m = s.formation.speed_mps * steps as f64 * s.dt_s;
    let travel_m: Vec<f64> = (sockets.poses.iter().zip(&s.robots))
        .map(|(p, r)| p.x - r.pose().x)
        .collect();
    drove_the_course(&travel_m, course_m)
        .map_err(|e| format!("the loop over Unix datagram sockets: {e}"))?;
    let unix_datagram = steady(sockets.step_ns, skip);
    Ok(LoopResult {
        agents: n,
        sense_to_act,
        unix_datagram,
        realtime_factor,
        agent_rss_bytes,
        agent_pss_bytes,
        peak_rss_bytes,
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
    /// Of those, the ones after every robot first had its FP; `None` if never.
    pub missed_after_assignment: Option<u64>,
    /// Steps whose scans world-sim sent after the step had ended.
    pub late_world_steps: u64,
    /// How far simulated time fell behind the wall clock, s (the late steps' overruns).
    pub behind_wall_clock_s: f64,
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
        pss_at_step: None,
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
        missed_after_assignment: r["missed_step_deadlines_after_assignment"].as_u64(),
        late_world_steps: count("late_world_steps")?,
        behind_wall_clock_s: r["behind_wall_clock_s"]
            .as_f64()
            .ok_or("report.json has no behind_wall_clock_s".to_string())?,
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

/// Whether the agents did the agents' work: every robot drove at least a quarter of the
/// `course_m` the leader's speed makes (not all of it: the election takes the first seconds
/// at 256 robots).
fn drove_the_course(travel_m: &[f64], course_m: f64) -> Result<(), String> {
    match travel_m
        .iter()
        .enumerate()
        .find(|(_, d)| d.is_nan() || **d <= 0.25 * course_m)
    {
        Some((i, d)) => Err(format!(
            "robot {i} drove {d:.3} m of the {course_m:.3} m course"
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::{drove_the_course, steady};

    #[test]
    fn a_robot_that_stood_still_fails_the_loop() {
        assert!(drove_the_course(&[0.70, 0.69, 0.69], 0.7).is_ok());
        let e = drove_the_course(&[0.70, 0.1, f64::NAN], 0.7).unwrap_err();
        assert_eq!(e, "robot 1 drove 0.100 m of the 0.700 m course");
        assert!(drove_the_course(&[0.70, f64::NAN], 0.7).is_err());
    }

    #[test]
    fn the_start_up_steps_are_left_out() {
        // Two slow election steps, then 1, 2 and 3 us.
        let p = steady(vec![9_000, 8_000, 1_000, 2_000, 3_000], 2);
        assert_eq!((p.p50, p.p99), (2_000, 3_000));
        assert_eq!(steady(vec![5, 6], 50).p50, 0, "nothing left: no figure");
    }
}
