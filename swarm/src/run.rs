//! `swarm run`: start a run's processes, watch it over iceoryx2, stop it, report.

use crate::cleaner::Cleaner;
use crate::launch::{self, LaunchError};
use crate::metrics::Metrics;
use crate::report::{report, RunFacts};
use crate::svg::trajectory_svg;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;
use indicatif::{ProgressBar, ProgressStyle};
use shared_types::msg::agent_to_launcher::Status;
use shared_types::msg::launcher_to_world::Control;
use shared_types::msg::world_to_observers::Truth;
use shared_types::process::{termination_requested, wait_failed};
use shared_types::scenario::{Mode, Scenario};
use shared_types::services::{create_node, OpenError, PortResult, PubSub, Run, Svc};
use shared_types::shape::ShapeKind;
use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Where report.json, trajectory.svg and the resolved scenario go.
    pub out_dir: PathBuf,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
    /// Where the binaries are.
    pub bin_dir: PathBuf,
    /// The run's id (service prefix); unique per run.
    pub run_id: String,
    /// Also write trace.csv: every robot's pose and state at every step.
    pub trace: bool,
    /// Have world-sim write each step's sense-to-act time there (`swarm bench`).
    pub step_times: Option<PathBuf>,
    /// Sample the processes' PSS once at this step or the first after it, if the formation is
    /// assigned by then (and at the end): `swarm bench`. None: not sampled, `RunOutcome::pss`
    /// empty.
    pub pss_at_step: Option<u64>,
}

/// A failure of the system (exit status 1), not of the formation.
#[derive(Debug)]
pub enum RunError {
    Io(String),
    Launch(LaunchError),
    Open(OpenError),
    /// A process of the run stopped or never answered.
    Process(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Io(e) => write!(f, "{e}"),
            RunError::Launch(e) => write!(f, "{e}"),
            RunError::Open(e) => write!(f, "{e}"),
            RunError::Process(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<OpenError> for RunError {
    fn from(e: OpenError) -> Self {
        RunError::Open(e)
    }
}
impl From<LaunchError> for RunError {
    fn from(e: LaunchError) -> Self {
        RunError::Launch(e)
    }
}

/// What a run produced.
pub struct RunOutcome {
    /// Each process's peak resident memory (VmHWM) over the run: (name, bytes).
    pub peak_rss: Vec<(String, u64)>,
    /// Each process's largest proportional set size sampled during the run (Pss: its
    /// resident pages, those it shares with N processes counted 1/N): what it costs the
    /// machine. (name, bytes)
    pub pss: Vec<(String, u64)>,
    /// A process of the run that stopped on its own (not one the launcher killed), and how.
    pub crashed: Option<String>,
    pub report: serde_json::Value,
    pub report_path: PathBuf,
    pub svg_path: PathBuf,
}

/// A run id unique on this machine: the launcher's pid and the time.
pub fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!("{}-{:x}", std::process::id(), nanos & 0xffff_ffff_ffff)
}

/// How long world-sim may take to publish its first step, s.
const STARTUP_LIMIT: Duration = Duration::from_secs(30);
/// How long the launcher's last clean-up waits for one of its dead nodes that another process
/// is cleaning up.
pub const CLEANUP_WAIT: Duration = Duration::from_secs(2);
/// How long the launcher waits for a hello before checking on world-sim again.
const STARTUP_POLL: Duration = Duration::from_millis(10);
/// How long the launcher waits on the truth event before checking on the processes.
const POLL: Duration = Duration::from_millis(100);

/// Runs `s` to its end and writes the report.
pub fn run(s: &Scenario, opts: &RunOptions) -> Result<RunOutcome, RunError> {
    let wall = Instant::now();
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| RunError::Io(format!("cannot create {}: {e}", opts.out_dir.display())))?;
    let scenario_path = opts.out_dir.join("scenario.toml");
    std::fs::write(&scenario_path, s.to_toml())
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", scenario_path.display())))?;

    let run = Run::new(&opts.run_id, s.capacity());
    let node = create_node(&opts.run_id, "launcher")?;
    // Whatever a killed run left behind goes now, before this run opens its services.
    node.try_cleanup_dead_nodes();
    // Listening before subscribing: world-sim starts once the truth has its subscribers.
    let truth_event = run.truth_event(&node)?.listener_builder().create().port()?;
    let truth_service = run.truth(&node)?;
    // Woken by the agents' hellos (every few ms until world-sim starts) while it waits for
    // world-sim's truth publisher.
    let hellos = run.cmd_event(&node)?.listener_builder().create().port()?;
    let statuses = (0..run.agents)
        .map(|i| run.status(&node, i)?.subscriber_builder().create().port())
        .collect::<Result<Vec<_>, _>>()?;

    let control = run.control(&node)?.publisher_builder().create().port()?;
    let control_wake = run.cmd_event(&node)?.notifier_builder().create().port()?;
    let kills = s.kill_steps();
    let spawns = s.spawn_steps();
    let place = launch::placement(
        s.mode == Mode::Lockstep,
        s.capacity(),
        &launch::allowed_cpus(),
        launch::current_cpu(),
    );
    let cpu = place.as_ref().map(|p| p.children);
    // Until the run ends (a bench runs several in one process).
    let _pinned = place
        .as_ref()
        .and_then(|p| launch::pin_this_thread(&p.launcher));
    let mut children = Children::start(s, opts, &scenario_path, cpu)?;
    let truth = subscribe_to_truth(&truth_service, &hellos, &mut children)?;
    drop(hellos);
    let mut metrics = Metrics::new(s);
    let bar = progress_bar(s, opts.progress);
    // Until the first step (a few seconds with hundreds of agents): say what it waits for.
    bar.set_message(format!(
        "starting {} agents, world-sim and the tracker",
        s.robots.len()
    ));
    let mut pending: VecDeque<Box<Truth>> = VecDeque::new();
    let mut latest: Vec<VecDeque<Status>> = vec![VecDeque::new(); run.agents];
    let mut current: Vec<Option<Status>> = vec![None; run.agents];
    let max_steps = s.max_steps();
    let started = Instant::now();
    let mut seen_any = false;
    let mut trace = if opts.trace {
        let path = opts.out_dir.join("trace.csv");
        let f = std::fs::File::create(&path)
            .map_err(|e| RunError::Io(format!("cannot write {}: {e}", path.display())))?;
        let mut w = std::io::BufWriter::new(f);
        let _ = writeln!(w, "t_s,robot,x_m,y_m,yaw_rad,slot,fp,lls,shape,scale,mode,lost,sees_obstacle,d_error_m,v_mps,omega_radps");
        Some(w)
    } else {
        None
    };
    let mut crashed = None;
    let (mut last_truth, mut warned_gap) = (None::<u64>, false);
    // In realtime an agent takes a silent member for failed at the heartbeat only once its
    // agent's ports are gone (a live one the machine holds back stays a member), which
    // iceoryx2 sees to when a process cleans up the dead node: the cleaner does, as soon as
    // an agent is killed or has exited. In lockstep the silence alone decides, in steps, and
    // nothing here may change a run.
    let mut cleaner = (s.mode == Mode::Realtime).then(|| Cleaner::start(&opts.run_id));
    let mut pss = PssSamples::default();
    let ended_by: String = 'run: loop {
        if termination_requested() {
            break "interrupted".into();
        }
        // An agent that dies on its own is a robot that failed: the run goes on (world-sim
        // stops the robot at its deadline, the others rebuild). Any other process ends it.
        // An agent also exits, cleanly, once world-sim has told it the run is over, and a
        // launcher behind (woken every 16 steps, on a busy machine) may not have read that
        // truth yet: a clean exit is a failure only if this pass's truth does not end the run.
        let mut clean_exits = Vec::new();
        while let Some((robot, how, clean)) = children.exited_agent() {
            let exit = (robot, how, metrics.sim_time_s);
            if clean {
                clean_exits.push(exit);
            } else {
                agent_failed(&mut metrics, cleaner.as_ref(), exit);
            }
        }
        let exited = children.exited();
        if wait_failed(truth_event.timed_wait(|_| {}, POLL)) {
            break "interrupted".into();
        }
        // Truth first, then status: the status of step k is sent before world-sim can publish
        // step k + 1, so once k + 1 is here every status of k is too.
        while let Ok(Some(t)) = truth.receive() {
            // Failure injection: kill what is due at this step as soon as it is published
            // (world-sim holds the step until then), then let world-sim go on.
            let due: Vec<usize> = kills
                .iter()
                .filter(|(k, _)| *k == t.step)
                .map(|(_, r)| *r)
                .collect();
            if !due.is_empty() {
                for &r in &due {
                    children.kill_agent(r);
                    metrics.record_failure(r, t.t_s, "killed");
                }
                cleaner.iter().for_each(Cleaner::ask);
                let _ = control.send_copy(Control { step: t.step });
                let _ = control_wake.notify();
            }
            // A robot added at this step: world-sim has put it in the world and waits for
            // its agent's hello.
            for &(_, r, pose) in spawns.iter().filter(|(k, _, _)| *k == t.step) {
                if let Err(e) = children.start_agent(opts, &scenario_path, r, cpu) {
                    children.stop();
                    bar.finish_and_clear();
                    return Err(e);
                }
                metrics.record_added(r, t.t_s, pose);
            }
            // Every step's truth comes, in order; one that did not is a fault of the run's
            // transport (see subscribe_to_truth), said once rather than measured around.
            if let Some(last) = last_truth.filter(|&l| t.step > l + 1 && !warned_gap) {
                eprintln!(
                    "swarm: the truth of steps {}..{} did not arrive: the report misses them",
                    last + 1,
                    t.step
                );
                warned_gap = true;
            }
            last_truth = Some(t.step);
            pending.push_back(Box::new(*t));
            seen_any = true;
        }
        for (i, sub) in statuses.iter().enumerate() {
            while let Ok(Some(st)) = sub.receive() {
                latest[i].push_back(*st);
            }
        }
        while pending.len() >= 2 || pending.front().is_some_and(|t| t.end != 0) {
            let t = pending.pop_front().expect("non-empty");
            if t.end != 0 {
                break 'run "world-sim ended".into();
            }
            for (q, cur) in latest.iter_mut().zip(current.iter_mut()) {
                while q.front().is_some_and(|st| st.step <= t.step) {
                    *cur = q.pop_front();
                }
                // A status older than a few steps belongs to an agent that stopped.
                if cur.is_some_and(|st| st.step + 2 < t.step) {
                    *cur = None;
                }
            }
            let n = (t.count as usize).min(t.robots.len());
            if let Some(w) = trace.as_mut() {
                write_trace(w, &t, &current[..n.min(current.len())]);
            }
            metrics.missed_commands = t.missed_commands_total;
            metrics.late_steps = t.late_steps_total;
            metrics.behind_wall_clock_s = t.behind_wall_clock_s;
            metrics.observe(
                t.step,
                t.t_s,
                &t.robots[..n],
                t.contacts_total,
                &current[..n.min(current.len())],
            );
            if t.step.is_multiple_of(25) {
                bar.set_position(t.step);
                bar.set_message(format!(
                    "t {:.0} s, FP deviation {:.3} m, collisions {}",
                    t.t_s, metrics.mean_now_m, metrics.collisions
                ));
            }
            if let Some(why) = metrics.end_reason() {
                break 'run why.into();
            }
            if t.step + 1 >= max_steps {
                break 'run "duration".into();
            }
        }
        for exit in clean_exits {
            agent_failed(&mut metrics, cleaner.as_ref(), exit);
        }
        let pss_due = opts
            .pss_at_step
            .is_some_and(|k| last_truth.is_some_and(|l| l >= k));
        if pss_due && metrics.first_assigned_s.is_some() && !pss.taken {
            pss.sample(&children);
        }
        // Checked before this pass drained the buffers: whatever a child sent before it exited
        // has been taken.
        if let Some((who, how)) = exited {
            if !seen_any {
                children.stop();
                bar.finish_and_clear();
                return Err(RunError::Process(format!(
                    "{who} exited before the run started ({how})"
                )));
            }
            crashed = Some(format!("{who} exited during the run ({how})"));
            break format!("{who} exited");
        }
        if !seen_any && started.elapsed() > STARTUP_LIMIT {
            children.stop();
            bar.finish_and_clear();
            return Err(RunError::Process(format!(
                "world-sim published no step within {} s",
                STARTUP_LIMIT.as_secs()
            )));
        }
    };
    let peak_rss = children.peak_rss();
    if opts.pss_at_step.is_some() {
        pss.sample(&children);
    }
    let pss = pss.largest;
    children.stop();
    bar.finish_and_clear();
    cleaner.iter_mut().for_each(Cleaner::finish);
    drop(statuses);
    drop(truth);
    drop(truth_event);
    // Waiting for a dead node another launcher is cleaning up at the same moment (runs in
    // parallel: a sweep, the tests), so that nothing of this run is left when it returns.
    node.blocking_cleanup_dead_nodes(CLEANUP_WAIT);

    let facts = RunFacts {
        scenario: s,
        wall_time_s: wall.elapsed().as_secs_f64(),
        ended_by: &ended_by,
    };
    let rep = report(&metrics, &facts);
    let report_path = opts.out_dir.join("report.json");
    let svg_path = opts.out_dir.join("trajectory.svg");
    let text = serde_json::to_string_pretty(&rep).expect("a report always serialises");
    std::fs::write(&report_path, text + "\n")
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", report_path.display())))?;
    let csv: String = std::iter::once("t_s,mean_fp_deviation_m,max_fp_deviation_m\n".to_string())
        .chain(
            metrics
                .series
                .iter()
                .map(|(t, mean, max)| format!("{t:.2},{mean:.6},{max:.6}\n")),
        )
        .collect();
    let csv_path = opts.out_dir.join("deviation.csv");
    std::fs::write(&csv_path, csv)
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", csv_path.display())))?;
    std::fs::write(&svg_path, trajectory_svg(s, &metrics))
        .map_err(|e| RunError::Io(format!("cannot write {}: {e}", svg_path.display())))?;
    Ok(RunOutcome {
        peak_rss,
        pss,
        crashed,
        report: rep,
        report_path,
        svg_path,
    })
}

/// Subscribes to `world/truth` once world-sim publishes it (or it exited, or a stop was
/// asked for, or [`STARTUP_LIMIT`] passed: the run's loop says so). A subscriber made before
/// the publisher joins its side of the connection only when it next looks, and until then a
/// full buffer does not hold world-sim back but loses the truth: under load the launcher lost
/// hundreds of steps at the start, and with them the agents' first statuses (a run's report
/// then depended on the machine's load). World-sim starts once this subscriber is there.
fn subscribe_to_truth(
    service: &PubSub<Truth>,
    hellos: &Listener<Svc>,
    children: &mut Children,
) -> Result<Subscriber<Svc, Truth, ()>, RunError> {
    let since = Instant::now();
    while service.dynamic_config().number_of_publishers() == 0
        && !termination_requested()
        && children.exited().is_none()
        && since.elapsed() < STARTUP_LIMIT
    {
        let _ = hellos.timed_wait(|_| {}, STARTUP_POLL);
    }
    Ok(service.subscriber_builder().create().port()?)
}

/// One line per robot of step `t`: the truth and what its agent reported.
fn write_trace(w: &mut impl Write, t: &Truth, statuses: &[Option<Status>]) {
    for (i, r) in t.robots[..(t.count as usize).min(t.robots.len())]
        .iter()
        .enumerate()
    {
        let st = statuses.get(i).copied().flatten();
        let _ = write!(
            w,
            "{:.2},{i},{:.5},{:.5},{:.5},{}",
            t.t_s, r.x_m, r.y_m, r.yaw_rad, r.slot
        );
        match st {
            Some(s) => {
                let lls: Vec<String> = s.lls[..(s.ll_count as usize).min(2)]
                    .iter()
                    .map(u16::to_string)
                    .collect();
                let shape = ShapeKind::from_code(s.shape).map_or("?", ShapeKind::name);
                let _ = writeln!(
                    w,
                    ",{},{},{shape},{:.4},{},{},{},{:.4},{:.4},{:.4}",
                    s.fp,
                    lls.join(" "),
                    s.scale,
                    s.mode,
                    s.lost,
                    s.sees_obstacle,
                    s.d_error_m,
                    s.v_mps,
                    s.omega_radps
                );
            }
            None => {
                let _ = writeln!(w, ",,,,,,,,,,");
            }
        }
    }
}

fn progress_bar(s: &Scenario, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(s.max_steps());
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {msg}")
            .expect("valid template"),
    );
    bar
}

/// The largest PSS of each process of the run sampled (name, bytes). Sampled during the run
/// ([`RunOptions::pss_at_step`]) and at its end: the agents end with the run, as world-sim's
/// last scan reaches them, and one that has ended has none left to read. Once only: a sample
/// at 256 agents (256 smaps_rollup walks of some 1,600 mappings each) takes about 0.2 s of
/// CPU, 0.9 ms a file: sampled every second, a 4 s bench run at 256 agents had a p99 of 128
/// ms (20-56 ms without).
#[derive(Default)]
struct PssSamples {
    largest: Vec<(String, u64)>,
    /// A sample has been taken.
    taken: bool,
}

impl PssSamples {
    fn sample(&mut self, children: &Children) {
        self.taken = true;
        for (n, b) in children.memory("smaps_rollup", "Pss:") {
            match self.largest.iter_mut().find(|(m, _)| *m == n) {
                Some(e) => e.1 = e.1.max(b),
                None => self.largest.push((n, b)),
            }
        }
    }
}

/// The processes of one run.
struct Children {
    /// world-sim, tracker-emulator, then the agents; named for messages.
    procs: Vec<(String, Child)>,
    /// The peak resident memory of those that exited on their own, taken before they were
    /// reaped: (name, bytes).
    exited_peaks: Vec<(String, u64)>,
}

fn common_args(opts: &RunOptions, scenario_path: &Path) -> [String; 4] {
    [
        "--run-id".to_string(),
        opts.run_id.clone(),
        "--scenario".into(),
        scenario_path.display().to_string(),
    ]
}

impl Children {
    fn start(
        s: &Scenario,
        opts: &RunOptions,
        scenario_path: &Path,
        cpu: Option<usize>,
    ) -> Result<Self, RunError> {
        let common = common_args(opts, scenario_path);
        let world_extra = match &opts.step_times {
            Some(p) => vec!["--step-times".to_string(), p.display().to_string()],
            None => vec![],
        };
        let mut list = vec![
            ("world-sim".to_string(), "world-sim", world_extra),
            ("tracker-emulator".into(), "tracker-emulator", vec![]),
        ];
        for i in 0..s.robot_count() {
            list.push((
                format!("robot-agent {i}"),
                "robot-agent",
                vec!["--robot".to_string(), i.to_string()],
            ));
        }
        let mut me = Children {
            procs: vec![],
            exited_peaks: vec![],
        };
        for (name, bin, extra) in list {
            let args: Vec<String> = common.iter().cloned().chain(extra).collect();
            match launch::spawn_on(&opts.bin_dir, bin, &args, cpu) {
                Ok(c) => me.procs.push((name, c)),
                Err(e) => {
                    me.stop();
                    return Err(e.into());
                }
            }
        }
        Ok(me)
    }

    /// Starts the agent of robot `robot`, added to the running world.
    fn start_agent(
        &mut self,
        opts: &RunOptions,
        scenario_path: &Path,
        robot: usize,
        cpu: Option<usize>,
    ) -> Result<(), RunError> {
        let mut args: Vec<String> = common_args(opts, scenario_path).into();
        args.extend(["--robot".to_string(), robot.to_string()]);
        let child = launch::spawn_on(&opts.bin_dir, "robot-agent", &args, cpu)?;
        self.procs.push((format!("robot-agent {robot}"), child));
        Ok(())
    }

    /// Kills robot `robot`'s agent with SIGKILL, as a robot whose computer died, and reaps it.
    fn kill_agent(&mut self, robot: usize) {
        let name = format!("robot-agent {robot}");
        if let Some(k) = self.procs.iter().position(|(n, _)| *n == name) {
            let (_, mut c) = self.procs.remove(k);
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Each running process's memory, from /proc (Linux), bytes: `key` of its `file`, e.g.
    /// `VmHWM:` of `status` (peak resident memory).
    fn memory(&self, file: &str, key: &str) -> Vec<(String, u64)> {
        self.procs
            .iter()
            .filter_map(|(n, c)| {
                let text = std::fs::read_to_string(format!("/proc/{}/{file}", c.id())).ok()?;
                let kb: u64 = text
                    .lines()
                    .find(|l| l.starts_with(key))?
                    .split_whitespace()
                    .nth(1)?
                    .parse()
                    .ok()?;
                Some((n.clone(), kb * 1024))
            })
            .collect()
    }

    /// Each process's peak resident memory (VmHWM), bytes: from /proc while it runs, from
    /// the kernel's account once it has exited (see [`launch::exited_peak_rss`]).
    fn peak_rss(&self) -> Vec<(String, u64)> {
        let mut out = self.exited_peaks.clone();
        let running = self.memory("status", "VmHWM:");
        let noted = |n: &String| self.exited_peaks.iter().any(|(e, _)| e == n);
        for (n, c) in self.procs.iter().filter(|(n, _)| !noted(n)) {
            let peak = running
                .iter()
                .find(|(r, _)| r == n)
                .map(|(_, b)| *b)
                .or_else(|| launch::exited_peak_rss(c.id()))
                .or_else(|| {
                    if exiting(c.id()) {
                        launch::exiting_peak_rss(c.id())
                    } else {
                        None
                    }
                });
            out.extend(peak.map(|b| (n.clone(), b)));
        }
        out
    }

    /// How child `k` ended, if it has, reaped, and whether with status 0; its peak memory
    /// noted first (a reaped child has no figures left, one not yet reaped still has the
    /// kernel's).
    fn reap_if_exited(&mut self, k: usize) -> Option<(String, bool)> {
        let (name, c) = &mut self.procs[k];
        let peak = launch::exited_peak_rss(c.id());
        let ended = match c.try_wait() {
            Ok(None) => return None,
            Ok(Some(status)) => (status.to_string(), status.success()),
            Err(e) => (e.to_string(), false),
        };
        self.exited_peaks.extend(peak.map(|b| (name.clone(), b)));
        Some(ended)
    }

    /// An agent that has exited on its own (reaped and forgotten): its robot, how, and
    /// whether with status 0.
    fn exited_agent(&mut self) -> Option<(usize, String, bool)> {
        let (k, (how, clean)) = (0..self.procs.len()).find_map(|k| {
            if !self.procs[k].0.starts_with("robot-agent ") {
                return None;
            }
            self.reap_if_exited(k).map(|ended| (k, ended))
        })?;
        let (name, _) = self.procs.remove(k);
        let robot = name
            .trim_start_matches("robot-agent ")
            .parse()
            .unwrap_or(usize::MAX);
        Some((robot, how, clean))
    }

    /// The first process that has exited on its own, if any, and how.
    fn exited(&mut self) -> Option<(String, String)> {
        (0..self.procs.len()).find_map(|k| {
            self.reap_if_exited(k)
                .map(|(how, _)| (self.procs[k].0.clone(), how))
        })
    }

    fn stop(&mut self) {
        let mut cs: Vec<Child> = self.procs.drain(..).map(|(_, c)| c).collect();
        launch::stop_all(&mut cs, Duration::from_secs(2));
    }
}

/// An agent that exited on its own, (robot, how, when in s), recorded as a failed robot; in
/// realtime the cleaner removes its ports, so that the others see it gone.
fn agent_failed(metrics: &mut Metrics, cleaner: Option<&Cleaner>, exit: (usize, String, f64)) {
    let (robot, how, t_s) = exit;
    metrics.record_failure(robot, t_s, &format!("its agent exited ({how})"));
    cleaner.iter().for_each(|c| c.ask());
}

/// Whether our child `pid` is on its way out: /proc still shows it, but without its memory
/// (the tracker ends as soon as world-sim has, and may be read in between). A child whose
/// /proc cannot be read is not waited for.
fn exiting(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .is_ok_and(|s| !s.lines().any(|l| l.starts_with("VmHWM:")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    #[test]
    fn a_child_is_exiting_once_its_memory_is_gone_until_it_is_reaped() {
        let mut c = Command::new("sleep")
            .arg("30")
            .spawn()
            .expect("sleep starts");
        assert!(!exiting(c.id()), "running: its memory is in /proc");
        c.kill().expect("killed");
        // A zombie (not reaped yet) has no memory left to show.
        launch::exiting_peak_rss(c.id()).expect("it exits");
        assert!(exiting(c.id()), "a zombie");
        c.wait().expect("reaped");
        assert!(!exiting(c.id()), "reaped: no /proc entry, not waited for");
    }
}
