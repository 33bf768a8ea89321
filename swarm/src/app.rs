//! What each command does, and its exit status: 0 for a run that executed (whatever its
//! outcome), 2 for bad input, 1 for a failure of the system.

use crate::cli::{parse_kill, parse_spawn, Cli, Command, RunArgs, SweepArgs};
use crate::run::{new_run_id, run, RunOptions};
use crate::summary::summary;
use crate::sweep::{sweep, Plan};
use crate::sweep_table::table;
use clap::Parser;
use shared_types::scenario::{self, EventSpec, Scenario, ScenarioError, BUILTIN_FUNNEL};
use shared_types::shape::ShapeKind;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Runs the command line; returns the exit status.
pub fn main() -> i32 {
    shared_types::process::catch_signals();
    let cli = Cli::parse();
    match cli.command {
        Command::Check { scenario, set } => match scenario::load(&scenario, &set) {
            Ok(s) => {
                println!("{}: ok", scenario.display());
                println!("{}", describe(&s));
                0
            }
            Err(e) => user_error(&e.to_string()),
        },
        Command::Run(args) => run_command(args),
        Command::Sweep(args) => sweep_command(args),
        Command::Bench {
            agents,
            out,
            rounds,
            loop_duration_s,
            realtime_agents,
            realtime_duration_s,
            realtime_dt_s,
            run_id,
        } => bench_command(
            agents,
            out,
            rounds,
            loop_duration_s,
            crate::bench::RealtimePlan {
                agents: realtime_agents,
                duration_s: realtime_duration_s,
                dt_s: realtime_dt_s,
            },
            run_id,
        ),
        Command::BenchEcho {
            transport,
            wait,
            id,
        } => match crate::bench::transport::echo(transport, wait, &id) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("swarm bench-echo: {e}");
                1
            }
        },
        Command::BenchAgent {
            scenario,
            robot,
            dir,
        } => match crate::bench::socket_agent::run(&scenario, robot, &dir) {
            Ok(()) => 0,
            Err(crate::bench::socket_agent::AgentError::Usage(e)) => {
                eprintln!("swarm bench-agent: {e}");
                2
            }
            Err(crate::bench::socket_agent::AgentError::Loop(e)) => {
                eprintln!("swarm bench-agent {robot}: {e}");
                1
            }
        },
    }
}

fn bench_command(
    agents: Vec<usize>,
    out: Option<PathBuf>,
    rounds: usize,
    loop_duration_s: f64,
    realtime: crate::bench::RealtimePlan,
    run_id: Option<String>,
) -> i32 {
    let bad = |ns: &[usize]| ns.iter().any(|&n| n == 0 || n > shared_types::MAX_ROBOTS);
    if agents.is_empty() || bad(&agents) {
        return user_error(&format!(
            "--agents {agents:?} is not allowed: each from 1 to {}",
            shared_types::MAX_ROBOTS
        ));
    }
    if bad(&realtime.agents) {
        return user_error(&format!(
            "--realtime-agents {:?} is not allowed: each from 1 to {}",
            realtime.agents,
            shared_types::MAX_ROBOTS
        ));
    }
    let ranges = [
        ("--realtime-duration-s", realtime.duration_s, 1.0, 600.0),
        ("--realtime-dt-s", realtime.dt_s, 0.005, 0.5),
        ("--loop-duration-s", loop_duration_s, 2.0, 600.0),
    ];
    for (flag, v, lo, hi) in ranges {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            return user_error(&format!("{flag} {v} is not allowed: must be {lo} to {hi}"));
        }
    }
    if rounds < 100 {
        return user_error(&format!(
            "--rounds {rounds} is not allowed: must be at least 100"
        ));
    }
    let plan = crate::bench::BenchPlan {
        agents,
        out_dir: out.unwrap_or_else(|| crate::bench::default_out().to_path_buf()),
        bin_dir: crate::launch::bin_dir(),
        rounds,
        loop_duration_s,
        run_prefix: run_id.unwrap_or_else(new_run_id),
        realtime,
    };
    let say = |m: &str| eprintln!("bench: {m}");
    match crate::bench::bench(&plan, &say) {
        Ok(doc) => {
            println!("{}", crate::bench::table(&doc));
            println!("bench.json: {}", plan.out_dir.join("bench.json").display());
            0
        }
        Err(crate::bench::BenchError::Interrupted) => {
            eprintln!("swarm: bench interrupted: the measurement under way was cut short, no bench.json written");
            130
        }
        Err(e) => {
            eprintln!("swarm: bench failed: {e}");
            1
        }
    }
}

/// The plan of `swarm sweep`, every value and shape checked first: a bad one is a user error
/// before any trial runs.
fn sweep_plan(args: &SweepArgs) -> Result<Plan, String> {
    if args.trials == 0 {
        return Err("--trials 0 is not allowed: must be at least 1".into());
    }
    if args.values.iter().any(|v| v.trim().is_empty()) {
        return Err("--values: an empty value is not allowed (e.g. --values 0.24,0.22)".into());
    }
    for s in &args.shapes {
        if ShapeKind::from_name(s).is_none() {
            return Err(format!(
                "--shapes: `{s}` is not allowed: must be line, equilateral or right"
            ));
        }
    }
    if args.jobs == Some(0) {
        return Err("--jobs 0 is not allowed: must be at least 1".into());
    }
    let load = |extra: Vec<String>| {
        let mut o = args.set.clone();
        o.extend(extra);
        match &args.scenario {
            Some(p) => scenario::load(p, &o),
            None => scenario::parse(BUILTIN_FUNNEL, &o),
        }
        .and_then(|s| scenario::validate(&s).map(|_| s))
    };
    let base = load(vec![]).map_err(|e| e.to_string())?;
    for v in &args.values {
        for s in &args.shapes {
            load(vec![
                format!("{}={v}", args.param),
                format!("formation.shape={s}"),
            ])
            .map_err(|e| format!("--param {} --values {v}: {e}", args.param))?;
        }
    }
    let last = args.param.rsplit('.').next().unwrap_or(&args.param);
    let scenario = match &args.scenario {
        Some(p) => Some(std::fs::canonicalize(p).map_err(|e| format!("{}: {e}", p.display()))?),
        None => None,
    };
    Ok(Plan {
        scenario,
        name: base.name.clone(),
        param: args.param.clone(),
        values: args.values.iter().map(|v| v.trim().to_string()).collect(),
        shapes: args.shapes.clone(),
        trials: args.trials,
        sets: args.set.clone(),
        out_dir: args.out.clone().unwrap_or_else(|| {
            PathBuf::from("swarm-out").join(format!("sweep-{}-{last}", base.name))
        }),
        jobs: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        progress: !args.quiet && std::io::stderr().is_terminal(),
        bin_dir: crate::launch::bin_dir(),
        run_prefix: args.run_id.clone().unwrap_or_else(new_run_id),
    })
}

fn sweep_command(args: SweepArgs) -> i32 {
    let plan = match sweep_plan(&args) {
        Ok(p) => p,
        Err(e) => return user_error(&e),
    };
    match sweep(&plan) {
        Ok(out) => {
            let rows = table(&plan.values, &plan.shapes, &out.outcomes);
            println!("{}", sweep_summary(&plan, &rows, out.wall_time_s));
            println!("sweep.json: {}", out.json_path.display());
            println!("sweep.csv:  {}", out.csv_path.display());
            println!("sweep.svg:  {}", out.svg_path.display());
            if out.interrupted {
                eprintln!(
                    "swarm: sweep interrupted: {} trials finished and kept in sweep.json",
                    out.outcomes.len()
                );
                130
            } else {
                0
            }
        }
        Err(e) => {
            eprintln!("swarm: sweep failed: {e}");
            1
        }
    }
}

/// The table a sweep prints: successes over trials per value and shape.
fn sweep_summary(plan: &Plan, rows: &[crate::sweep_table::Row], wall_time_s: f64) -> String {
    let mut lines = vec![format!(
        "{} sweep of {} ({} trials per point, {} at a time): {:.0} s of wall time",
        plan.name, plan.param, plan.trials, plan.jobs, wall_time_s
    )];
    let mut header = format!("{:>10}", "value");
    for s in &plan.shapes {
        header.push_str(&format!(" {s:>14}"));
    }
    lines.push(header);
    for v in &plan.values {
        let mut line = format!("{v:>10}");
        for s in &plan.shapes {
            let cell =
                rows.iter()
                    .find(|r| &r.value == v && &r.shape == s)
                    .map_or("-".to_string(), |r| {
                        let e = if r.errors > 0 {
                            format!(" ({} err)", r.errors)
                        } else {
                            String::new()
                        };
                        format!("{}/{}{e}", r.successes, r.trials)
                    });
            line.push_str(&format!(" {cell:>14}"));
        }
        lines.push(line);
    }
    lines.join("\n")
}

fn user_error(msg: &str) -> i32 {
    eprintln!("swarm: {msg}");
    2
}

/// The scenario of `swarm run`: the file or the built-in funnel, the overrides, --seed, the
/// failure events of the command line.
pub fn resolve(args: &RunArgs) -> Result<Scenario, ScenarioError> {
    let mut overrides = args.set.clone();
    if let Some(seed) = args.seed {
        overrides.push(format!("seed={seed}"));
    }
    let mut s = match &args.scenario {
        Some(p) => scenario::load(p, &overrides)?,
        None => scenario::parse(BUILTIN_FUNNEL, &overrides)?,
    };
    for k in &args.kill {
        let (robot, at_s) = parse_kill(k).map_err(|m| ScenarioError::new("", m))?;
        s.events.push(EventSpec {
            kill: Some(robot),
            spawn: None,
            at_s,
        });
    }
    for p in &args.spawn {
        let (pose, at_s) = parse_spawn(p).map_err(|m| ScenarioError::new("", m))?;
        s.events.push(EventSpec {
            kill: None,
            spawn: Some(pose),
            at_s,
        });
    }
    scenario::validate(&s)?;
    Ok(s)
}

fn run_command(args: RunArgs) -> i32 {
    let s = match resolve(&args) {
        Ok(s) => s,
        Err(e) => return user_error(&e.to_string()),
    };
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("swarm-out").join(format!("{}-{}", s.name, s.seed)));
    let opts = RunOptions {
        out_dir,
        progress: !args.quiet && std::io::stderr().is_terminal(),
        bin_dir: crate::launch::bin_dir(),
        run_id: args.run_id.clone().unwrap_or_else(new_run_id),
        trace: args.trace,
        step_times: None,
        pss_at_step: None,
    };
    match run(&s, &opts) {
        Ok(outcome) => {
            println!("{}", summary(&outcome.report));
            println!("report:     {}", outcome.report_path.display());
            println!("trajectory: {}", outcome.svg_path.display());
            // A process of the run that died on its own is a failure of the system, even
            // though the report of what happened until then is written.
            match &outcome.crashed {
                Some(why) => {
                    eprintln!("swarm: run failed: {why}; report.json has the run until then");
                    1
                }
                None => 0,
            }
        }
        Err(e) => {
            eprintln!("swarm: run failed: {e}");
            1
        }
    }
}

/// A few lines on what a scenario describes.
pub fn describe(s: &Scenario) -> String {
    let o = s.obstacles();
    format!(
        "{}: {} robots, {} shape at {} m/s, {} mode, dt {} s, up to {} s; {} wall segments, {} pillars; seed {}",
        s.name,
        s.robot_count(),
        s.formation.shape.name(),
        s.formation.speed_mps,
        s.mode.name(),
        s.dt_s,
        s.duration_s,
        o.segments.len(),
        o.circles.len(),
        s.seed
    )
}
