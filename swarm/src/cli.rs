//! The command line of `swarm` (the contract of DESIGN.md).

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "swarm",
    version,
    about = "Leader-follower formations of robot-agent processes over iceoryx2: run, sweep, bench, check."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scenario (default: the built-in funnel) and write report.json and trajectory.svg.
    Run(RunArgs),
    /// Run N trials per value of one scenario key and per starting shape; write sweep.json,
    /// sweep.csv and sweep.svg (success rate against the value).
    Sweep(SweepArgs),
    /// Measure the transport's latency and the control loop's speed, latency and memory at
    /// each agent count; write bench.json and print a table.
    Bench {
        /// Agent counts of the control-loop runs.
        #[arg(long, value_delimiter = ',', default_value = "3,16,64")]
        agents: Vec<usize>,
        /// Output directory (default: swarm-out/bench/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Round trips per transport and wait.
        #[arg(long, default_value_t = 20000)]
        rounds: usize,
        /// Simulated seconds of each control-loop run.
        #[arg(long, default_value_t = 20.0)]
        loop_duration_s: f64,
        /// Agent counts of realtime runs of the open field (none by default): missed step
        /// deadlines, world-sim's late steps, when the formation was assigned, collisions,
        /// whether it broke.
        #[arg(long, value_delimiter = ',')]
        realtime_agents: Vec<usize>,
        /// Simulated (and wall) seconds of each realtime run.
        #[arg(long, default_value_t = 30.0)]
        realtime_duration_s: f64,
        /// Control period of the realtime runs, s (0.02: 50 Hz, as the tracker's frames).
        #[arg(long, default_value_t = 0.02)]
        realtime_dt_s: f64,
        /// Prefix of every run id of the bench (default: made from the pid and time).
        #[arg(long, hide = true)]
        run_id: Option<String>,
    },
    /// The echo end of `swarm bench`'s transport measurements (internal).
    #[command(hide = true)]
    BenchEcho {
        #[arg(long, value_enum)]
        transport: crate::bench::transport::Transport,
        #[arg(long, value_enum)]
        wait: crate::bench::transport::Wait,
        #[arg(long)]
        id: String,
    },
    /// One agent of `swarm bench`'s control loop over Unix datagram sockets (internal).
    #[command(hide = true)]
    BenchAgent {
        /// The loop's scenario file.
        #[arg(long)]
        scenario: PathBuf,
        /// The robot this agent controls.
        #[arg(long)]
        robot: usize,
        /// Where the loop's sockets are.
        #[arg(long)]
        dir: PathBuf,
    },
    /// Check a scenario file and print what it describes.
    Check {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Override a key, e.g. --set formation.speed_mps=0.09.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// The scenario file (TOML); the built-in funnel if none.
    pub scenario: Option<PathBuf>,
    /// The scenario key to sweep, e.g. obstacles.0.funnel.path_width_m.
    #[arg(long, value_name = "KEY")]
    pub param: String,
    /// Its values, e.g. 0.24,0.22,0.20.
    #[arg(
        long,
        value_name = "A,B,C",
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub values: Vec<String>,
    /// Trials per value and shape (seeds 1..N).
    #[arg(long, value_name = "N")]
    pub trials: u32,
    /// Starting shapes.
    #[arg(
        long,
        value_name = "S,S",
        value_delimiter = ',',
        default_value = "line,equilateral,right"
    )]
    pub shapes: Vec<String>,
    /// Output directory (default: swarm-out/sweep-<name>-<key>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override another key in every trial (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Trials at a time (default: the number of cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Prefix of the trials' run ids (default: made from the pid and time).
    #[arg(long, hide = true)]
    pub run_id: Option<String>,
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The scenario file (TOML); the built-in funnel if none.
    pub scenario: Option<PathBuf>,
    /// Output directory (default: swarm-out/<name>-<seed>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Master seed (overrides the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a scenario key, e.g. --set formation.shape=line (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Kill robot ROBOT's agent process (SIGKILL) at simulated time SECONDS (repeatable).
    #[arg(long, value_name = "ROBOT@SECONDS")]
    pub kill: Vec<String>,
    /// Add a robot at pose X,Y,YAW at simulated time SECONDS (repeatable).
    #[arg(long, value_name = "X,Y,YAW@SECONDS", allow_hyphen_values = true)]
    pub spawn: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Also write trace.csv: every robot's pose, FP, mode and command at every step.
    #[arg(long)]
    pub trace: bool,
    /// Run id, the prefix of every service of the run (default: made from the pid and time).
    #[arg(long, hide = true)]
    pub run_id: Option<String>,
}

/// `ROBOT@SECONDS` as (robot, seconds).
pub fn parse_kill(s: &str) -> Result<(usize, f64), String> {
    let (r, t) = s
        .split_once('@')
        .ok_or_else(|| format!("--kill `{s}`: expected ROBOT@SECONDS, e.g. 2@20"))?;
    let robot = r
        .trim()
        .parse()
        .map_err(|_| format!("--kill `{s}`: `{r}` is not a robot index"))?;
    Ok((robot, parse_time(s, "--kill", t)?))
}

/// `X,Y,YAW@SECONDS` as ([x, y, yaw], seconds).
pub fn parse_spawn(s: &str) -> Result<([f64; 3], f64), String> {
    let (p, t) = s
        .split_once('@')
        .ok_or_else(|| format!("--spawn `{s}`: expected X,Y,YAW@SECONDS, e.g. -1.0,0.5,0.0@20"))?;
    let v: Vec<f64> = p
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--spawn `{s}`: `{p}` is not three numbers X,Y,YAW"))?;
    let pose: [f64; 3] = v
        .try_into()
        .map_err(|_| format!("--spawn `{s}`: expected three numbers X,Y,YAW"))?;
    if pose.iter().any(|c| !c.is_finite()) {
        return Err(format!("--spawn `{s}`: the pose must be finite"));
    }
    Ok((pose, parse_time(s, "--spawn", t)?))
}

fn parse_time(s: &str, flag: &str, t: &str) -> Result<f64, String> {
    match t.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "{flag} `{s}`: `{t}` is not a time in seconds (a number >= 0)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kill_and_spawn_forms() {
        assert_eq!(parse_kill("2@20"), Ok((2, 20.0)));
        assert_eq!(parse_kill("0@1.5"), Ok((0, 1.5)));
        assert!(parse_kill("2").is_err());
        assert!(parse_kill("x@1").is_err());
        assert!(parse_kill("1@-3").is_err());
        assert!(parse_kill("1@nan").is_err());
        assert_eq!(parse_spawn("-1,0.5,0@20"), Ok(([-1.0, 0.5, 0.0], 20.0)));
        assert!(parse_spawn("1,2@3").is_err());
        assert!(parse_spawn("1,2,inf@3").is_err());
    }
}
