//! `swarm sweep`: N trials (seeds 1..N) per value of one scenario key and per starting shape,
//! several at a time, each a `swarm run` of its own (its own processes and services), into
//! sweep.json (kept up to date as trials finish), sweep.csv and sweep.svg.

use crate::launch::{self, LaunchError};
use crate::run::RunError;
use crate::sweep_svg::sweep_svg;
use crate::sweep_table::{csv, outcome_json, row_json, table, Outcome, RunFacts};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use shared_types::process::termination_requested;
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// What to sweep.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The scenario file; `None`: the built-in funnel.
    pub scenario: Option<PathBuf>,
    /// The scenario's name, for titles.
    pub name: String,
    pub param: String,
    pub values: Vec<String>,
    pub shapes: Vec<String>,
    pub trials: u32,
    /// Further overrides for every trial.
    pub sets: Vec<String>,
    pub out_dir: PathBuf,
    /// Trials at a time.
    pub jobs: usize,
    pub progress: bool,
    pub bin_dir: PathBuf,
    /// The trials' run ids are `<run_prefix>-<n>`.
    pub run_prefix: String,
}

/// How a sweep ended.
pub struct SweepOutcome {
    pub interrupted: bool,
    pub outcomes: Vec<Outcome>,
    pub json_path: PathBuf,
    pub csv_path: PathBuf,
    pub svg_path: PathBuf,
    pub wall_time_s: f64,
}

/// One trial to run.
#[derive(Clone, Debug, PartialEq)]
struct Trial {
    value: String,
    shape: String,
    seed: u64,
    attempt: u32,
}

impl Trial {
    fn dir(&self, out: &Path) -> PathBuf {
        out.join("trials")
            .join(format!("{}-{}-{}", self.value, self.shape, self.seed))
    }
}

/// A trial that failed to run is tried again this many times.
const RETRIES: u32 = 1;
/// How long the sweep waits for a trial before checking for Ctrl-C.
const POLL: Duration = Duration::from_millis(200);

/// Runs the sweep; Ctrl-C stops the trials under way and keeps those finished.
pub fn sweep(plan: &Plan) -> Result<SweepOutcome, RunError> {
    let wall = Instant::now();
    std::fs::create_dir_all(&plan.out_dir)
        .map_err(|e| RunError::Io(format!("cannot create {}: {e}", plan.out_dir.display())))?;
    let mut queue: VecDeque<Trial> = VecDeque::new();
    for value in &plan.values {
        for shape in &plan.shapes {
            for seed in 1..=plan.trials as u64 {
                queue.push_back(Trial {
                    value: value.clone(),
                    shape: shape.clone(),
                    seed,
                    attempt: 0,
                });
            }
        }
    }
    let total = queue.len() as u64;
    let bar = progress_bar(total, plan.progress);
    let (tx, rx) = mpsc::channel::<(usize, std::io::Result<ExitStatus>)>();
    // Trial id -> the trial, its pid and its CPU.
    let mut running: HashMap<usize, (Trial, u32, Option<usize>)> = HashMap::new();
    // Each trial on a CPU of its own (all of its processes): in lockstep a step is mostly
    // wake-ups, and one from a process on the same CPU costs a few us where one from the
    // other CPU costs 35 (8 funnel trials two at a time: 2.2 s pinned, 4.0 s not).
    let cpus = launch::allowed_cpus();
    let mut next_id = 0usize;
    let mut outcomes: Vec<Outcome> = vec![];
    let mut interrupted = false;
    let json_path = plan.out_dir.join("sweep.json");
    loop {
        if termination_requested() && !interrupted {
            interrupted = true;
            for (_, pid, _) in running.values() {
                unsafe {
                    libc::kill(*pid as libc::pid_t, libc::SIGTERM);
                }
            }
        }
        while !interrupted && running.len() < plan.jobs.max(1) {
            let Some(t) = queue.pop_front() else { break };
            let id = next_id;
            next_id += 1;
            let busy: Vec<usize> = running.values().filter_map(|r| r.2).collect();
            let cpu = launch::least_busy_cpu(&cpus, &busy);
            match start(
                plan,
                &t,
                &format!("{}-{id}", plan.run_prefix),
                id,
                cpu,
                tx.clone(),
            ) {
                Ok(pid) => {
                    running.insert(id, (t, pid, cpu));
                }
                Err(e) => {
                    // The launcher itself cannot be started: no trial can run.
                    bar.finish_and_clear();
                    return Err(e.into());
                }
            }
        }
        if running.is_empty() {
            break;
        }
        let Ok((id, status)) = rx.recv_timeout(POLL) else {
            continue;
        };
        let Some((t, _, _)) = running.remove(&id) else {
            continue;
        };
        if interrupted {
            continue; // stopped half way: not a finished trial
        }
        let result = finished(plan, &t, status);
        match settle(t, result) {
            Settled::Done(o) => outcomes.push(o),
            Settled::Again(t) => {
                queue.push_front(t);
                continue;
            }
        }
        let ok = outcomes
            .iter()
            .filter(|o| o.run.as_ref().is_some_and(RunFacts::success))
            .count();
        bar.set_position(outcomes.len() as u64);
        bar.set_message(format!("{ok} succeeded"));
        write_json(
            plan,
            &outcomes,
            false,
            wall.elapsed().as_secs_f64(),
            &json_path,
        )?;
    }
    bar.finish_and_clear();
    clean_up_after_trials(&plan.run_prefix);
    let wall_time_s = wall.elapsed().as_secs_f64();
    let complete = !interrupted && outcomes.len() as u64 == total;
    write_json(plan, &outcomes, complete, wall_time_s, &json_path)?;
    let rows = table(&plan.values, &plan.shapes, &outcomes);
    let csv_path = plan.out_dir.join("sweep.csv");
    write(&csv_path, &csv(&plan.param, &rows))?;
    let svg_path = plan.out_dir.join("sweep.svg");
    let title = format!(
        "{}: success rate, {} trials per point{}",
        plan.name,
        plan.trials,
        if complete { "" } else { " (incomplete)" }
    );
    write(
        &svg_path,
        &sweep_svg(&title, &plan.param, &plan.values, &plan.shapes, &rows),
    )?;
    Ok(SweepOutcome {
        interrupted,
        outcomes,
        json_path,
        csv_path,
        svg_path,
        wall_time_s,
    })
}

/// Removes what a trial that died by a signal left in shared memory (its node, the services
/// only it held): each trial cleans up after itself, this is for those that could not.
fn clean_up_after_trials(run_prefix: &str) {
    if let Ok(node) = shared_types::services::create_node(run_prefix, "sweep") {
        node.blocking_cleanup_dead_nodes(crate::run::CLEANUP_WAIT);
    }
}

/// What becomes of a trial that ended.
#[derive(Debug, PartialEq)]
enum Settled {
    Done(Outcome),
    /// It could not run: once more.
    Again(Trial),
}

/// A trial that ran is an outcome; one that could not run is tried again [`RETRIES`] times,
/// then recorded as an error.
fn settle(t: Trial, result: Result<RunFacts, String>) -> Settled {
    match result {
        Err(_) if t.attempt < RETRIES => Settled::Again(Trial {
            attempt: t.attempt + 1,
            ..t
        }),
        r => Settled::Done(Outcome {
            value: t.value,
            shape: t.shape,
            seed: t.seed,
            error: r.as_ref().err().cloned(),
            run: r.ok(),
        }),
    }
}

/// Starts trial `t` as a `swarm run` of its own, on CPU `cpu` if given; a thread reports its
/// exit on `tx`. Its pid.
fn start(
    plan: &Plan,
    t: &Trial,
    run_id: &str,
    id: usize,
    cpu: Option<usize>,
    tx: mpsc::Sender<(usize, std::io::Result<ExitStatus>)>,
) -> Result<u32, LaunchError> {
    let dir = t.dir(&plan.out_dir);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    let mut args: Vec<String> = vec!["run".into()];
    if let Some(p) = &plan.scenario {
        args.push(p.display().to_string());
    }
    args.extend([
        "--out".into(),
        dir.display().to_string(),
        "--seed".into(),
        t.seed.to_string(),
        "--set".into(),
        format!("formation.shape={}", t.shape),
        "--set".into(),
        format!("{}={}", plan.param, t.value),
        "--quiet".into(),
        "--run-id".into(),
        run_id.into(),
    ]);
    for s in &plan.sets {
        args.extend(["--set".into(), s.clone()]);
    }
    let log = std::fs::File::create(dir.join("stderr.log"))
        .map(Stdio::from)
        .unwrap_or_else(|_| Stdio::null());
    let mut child = launch::spawn_logged(&plan.bin_dir, "swarm", &args, log, cpu)?;
    let pid = child.id();
    // Waiting blocks a thread per trial; the sweep waits on the channel.
    std::thread::spawn(move || {
        let status = child.wait();
        let _ = tx.send((id, status));
    });
    Ok(pid)
}

/// The figures of a finished trial, or why it did not run.
fn finished(
    plan: &Plan,
    t: &Trial,
    status: std::io::Result<ExitStatus>,
) -> Result<RunFacts, String> {
    let dir = t.dir(&plan.out_dir);
    let why = |what: String| {
        let log = std::fs::read_to_string(dir.join("stderr.log")).unwrap_or_default();
        let last = log.lines().last().unwrap_or("").to_string();
        format!(
            "{what}{}",
            if last.is_empty() {
                String::new()
            } else {
                format!(": {last}")
            }
        )
    };
    let status = status.map_err(|e| why(format!("could not wait for the trial ({e})")))?;
    if !status.success() {
        return Err(why(format!("swarm run {status}")));
    }
    let text = std::fs::read_to_string(dir.join("report.json"))
        .map_err(|e| why(format!("no report.json ({e})")))?;
    let report: Value =
        serde_json::from_str(&text).map_err(|e| why(format!("report.json unreadable ({e})")))?;
    RunFacts::from_report(&report).ok_or_else(|| why("report.json lacks a contract key".into()))
}

fn write(path: &Path, text: &str) -> Result<(), RunError> {
    std::fs::write(path, text)
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", path.display())))
}

/// sweep.json, replaced whole (written aside, then renamed) so that it is never half written.
fn write_json(
    plan: &Plan,
    outcomes: &[Outcome],
    complete: bool,
    wall_time_s: f64,
    path: &Path,
) -> Result<(), RunError> {
    let rows = table(&plan.values, &plan.shapes, outcomes);
    let doc = json!({
        "scenario": plan.name,
        "scenario_file": plan.scenario.as_ref().map(|p| p.display().to_string()),
        "param": plan.param,
        "values": plan.values,
        "shapes": plan.shapes,
        "trials": plan.trials,
        "overrides": plan.sets,
        "jobs": plan.jobs,
        "complete": complete,
        "trials_finished": outcomes.len(),
        "wall_time_s": (wall_time_s * 1e3).round() / 1e3,
        "machine": machine(),
        "success": "completed, not broken, no collision",
        "rows": rows.iter().map(row_json).collect::<Vec<_>>(),
        "runs": outcomes.iter().map(outcome_json).collect::<Vec<_>>(),
    });
    let tmp = path.with_extension("json.part");
    write(
        &tmp,
        &(serde_json::to_string_pretty(&doc).expect("JSON") + "\n"),
    )?;
    std::fs::rename(&tmp, path)
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", path.display())))
}

/// What the sweep ran on.
pub fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    json!({"cpu": cpu, "cores": cores, "os": std::env::consts::OS})
}

fn progress_bar(total: u64, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} trials, {msg}, about {eta} left",
        )
        .expect("valid template"),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(attempt: u32) -> Trial {
        Trial {
            value: "0.2".into(),
            shape: "line".into(),
            seed: 3,
            attempt,
        }
    }

    #[test]
    fn a_trial_that_cannot_run_is_retried_once_then_an_error() {
        let failed = || Err("world-sim could not start".to_string());
        assert_eq!(settle(trial(0), failed()), Settled::Again(trial(1)));
        match settle(trial(1), failed()) {
            Settled::Done(o) => {
                assert_eq!(o.run, None);
                assert_eq!(o.error.as_deref(), Some("world-sim could not start"));
                assert_eq!((o.value.as_str(), o.seed), ("0.2", 3));
            }
            other => panic!("{other:?}"),
        }
        let ran = RunFacts {
            completed: false,
            broken: true,
            collisions: 0,
            regeneration_time_s: None,
            recovery_time_s: None,
            course_time_s: None,
            wall_time_s: 0.4,
        };
        // A run that ran, whatever its outcome, is not retried.
        match settle(trial(0), Ok(ran.clone())) {
            Settled::Done(o) => assert_eq!(o.run, Some(ran)),
            other => panic!("{other:?}"),
        }
    }
}
