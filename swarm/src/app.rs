//! What each command does, and its exit status: 0 for a run that executed (whatever its
//! outcome), 2 for bad input, 1 for a failure of the system.

use crate::cli::{parse_kill, parse_spawn, Cli, Command, RunArgs};
use crate::run::{new_run_id, run, RunOptions};
use crate::summary::summary;
use clap::Parser;
use shared_types::scenario::{self, EventSpec, Scenario, ScenarioError, BUILTIN_FUNNEL};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Runs the command line; returns the exit status.
pub fn main() -> i32 {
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
    }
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
