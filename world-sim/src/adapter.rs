//! The world-sim process: owns the iceoryx2 ports and drives the pure [`World`].
//!
//! Each step k: publish `world/truth` (tracker, launcher), cast and publish every active
//! robot's scan and wake its agent; then collect the agents' commands for step k and advance.
//! - lockstep: step k+1 once every active agent has answered step k; an agent silent past the
//!   deadline is stopped (its robot stands still and stays in the world);
//! - realtime: step on the wall clock at dt (after the warm-up steps taken as in lockstep,
//!   [`shared_types::msg::REALTIME_WARMUP_STEPS`]), woken by the clock alone, not by each
//!   command; a late command keeps the last one, a command older than the deadline stops the
//!   robot. A step whose scans went out after its period had ended (world-sim behind) is
//!   late, and the clock goes on from its start: simulated time falls behind the wall clock
//!   by the overrun instead of catching up with steps shorter than dt.

use crate::kinematics::DriveLimits;
use crate::lidar::{add_noise, LaserParams};
use crate::world::{step, World, WorldParams};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::PortFactory;
use rand_chacha::ChaCha8Rng;
use shared_types::geometry::Pose;
use shared_types::msg::agent_to_world::Cmd;
use shared_types::msg::launcher_to_world::Control;
use shared_types::msg::world_to_agent::Scan;
use shared_types::msg::world_to_observers::{RobotTruth, Truth, SLOT_ACTIVE};
use shared_types::msg::{world_waits_for_commands, READY_STEP};
use shared_types::noise::{stream, Source};
use shared_types::process::{termination_requested, wait_at_most, ChildArgs};
use shared_types::scenario::{Mode, Scenario};
use shared_types::services::{create_node, OpenError, PortResult, Run, Svc, OBSERVER_WAKE_STEPS};
use std::time::{Duration, Instant};

/// How long the world waits for every agent and observer to come up.
const STARTUP_LIMIT: Duration = Duration::from_secs(30);
/// How long one wait lasts before checking for a stop request.
const POLL: Duration = Duration::from_millis(100);
/// Subscribers of `world/truth` that must be there before step 0: the tracker, the launcher.
const TRUTH_OBSERVERS: usize = 2;
/// Longest the world waits on a full truth buffer (the launcher behind) before dropping.
const TRUTH_BACKPRESSURE_LIMIT: Duration = Duration::from_secs(10);

/// Why the world stopped early.
#[derive(Debug)]
pub enum WorldError {
    Open(OpenError),
    /// Not every agent or observer came up in time.
    Startup(String),
}

impl std::fmt::Display for WorldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WorldError::Open(e) => write!(f, "{e}"),
            WorldError::Startup(e) => write!(f, "{e}"),
        }
    }
}

impl From<OpenError> for WorldError {
    fn from(e: OpenError) -> Self {
        WorldError::Open(e)
    }
}

/// The world's physics and laser, from the scenario.
pub fn world_params(s: &Scenario) -> (WorldParams, LaserParams) {
    let wp = WorldParams {
        dt_s: s.dt_s,
        robot_radius_m: s.robot.radius_m(),
        drive: DriveLimits {
            wheel_base_m: s.robot.wheel_base_m,
            max_wheel_speed_mps: s.robot.max_wheel_speed_mps,
        },
    };
    let lp = LaserParams {
        beams: s.laser.beams,
        range_max_m: s.laser.range_max_m,
        range_noise_sd_m: s.laser.range_noise_sd_m,
    };
    (wp, lp)
}

/// Robot `i`'s scan of step `k` at `t_s`: its laser's true ranges (into `buf`, one per beam), its
/// noise from `rng`, as the message an agent gets.
pub fn sense(
    world: &World,
    i: usize,
    (params, laser): (&WorldParams, &LaserParams),
    rng: &mut ChaCha8Rng,
    buf: &mut [f32],
    (k, t_s): (u64, f64),
) -> Scan {
    world.cast_scan(i, params, laser, buf);
    add_noise(buf, laser.range_noise_sd_m, laser.range_max_m, rng);
    let mut scan = Scan {
        step: k,
        t_s,
        angle_min_rad: -core::f32::consts::PI,
        angle_increment_rad: core::f32::consts::TAU / laser.beams as f32,
        range_min_m: 0.0,
        range_max_m: laser.range_max_m as f32,
        beams: laser.beams as u32,
        ..Scan::default()
    };
    scan.ranges_m[..laser.beams].copy_from_slice(buf);
    scan
}

/// A command as the world will drive it: finite, or nothing.
pub fn sane(c: &Cmd) -> (f64, f64) {
    if c.v_mps.is_finite() && c.omega_radps.is_finite() {
        (c.v_mps, c.omega_radps)
    } else {
        (0.0, 0.0)
    }
}

/// Runs the world until the run's duration, or SIGINT/SIGTERM.
pub fn run(args: &ChildArgs) -> Result<(), WorldError> {
    let s = args.load_scenario("world-sim");
    let run = Run::new(&args.run_id, s.capacity());
    let node = create_node(&args.run_id, "world")?;
    let truth_service = run.truth(&node)?;
    let truth_pub = truth_service
        .publisher_builder()
        .set_backpressure_handler(|info: &BackpressureInfo| {
            if termination_requested() || info.elapsed_time > TRUTH_BACKPRESSURE_LIMIT {
                BackpressureAction::DiscardData
            } else {
                std::thread::yield_now();
                BackpressureAction::Retry
            }
        })
        .create()
        .port()?;
    let truth_event = run.truth_event(&node)?.notifier_builder().create().port()?;
    let tracker_wake = run
        .tracker_wake(&node)?
        .notifier_builder()
        .create()
        .port()?;
    let cmd_event = run.cmd_event(&node)?.listener_builder().create().port()?;
    let control = run.control(&node)?.subscriber_builder().create().port()?;
    let kills = s.kill_steps();
    let spawns = s.spawn_steps();
    let mut scans = Vec::with_capacity(run.agents);
    let mut wakes = Vec::with_capacity(run.agents);
    let mut cmds_in = Vec::with_capacity(run.agents);
    for i in 0..run.agents {
        scans.push(run.scan(&node, i)?.publisher_builder().create().port()?);
        wakes.push(run.wake(&node, i)?.notifier_builder().create().port()?);
        cmds_in.push(run.cmd(&node, i)?.subscriber_builder().create().port()?);
    }

    let (params, laser) = world_params(&s);
    let poses: Vec<Pose> = s.robots.iter().map(|r| r.pose()).collect();
    let mut world = World::new(&poses, s.obstacles());
    let mut rngs: Vec<ChaCha8Rng> = (0..run.agents)
        .map(|i| stream(s.seed, Source::Laser(i)))
        .collect();
    let n = world.robots.len();

    // Step 0 waits for every agent's hello and for the tracker and launcher to listen.
    let started = Instant::now();
    let mut ready = vec![false; n];
    loop {
        if termination_requested() {
            return Ok(());
        }
        for (i, sub) in cmds_in.iter().enumerate().take(n) {
            while let Ok(Some(c)) = sub.receive() {
                ready[i] |= c.step == READY_STEP;
            }
        }
        let observers = truth_service.dynamic_config().number_of_subscribers();
        if ready.iter().all(|&r| r) && observers >= TRUTH_OBSERVERS {
            break;
        }
        if started.elapsed() > STARTUP_LIMIT {
            let missing: Vec<String> = ready
                .iter()
                .enumerate()
                .filter(|(_, r)| !**r)
                .map(|(i, _)| i.to_string())
                .collect();
            return Err(WorldError::Startup(format!(
                "not ready after {} s: agents [{}] silent, {observers} of {TRUTH_OBSERVERS} observers listening",
                STARTUP_LIMIT.as_secs(),
                missing.join(", ")
            )));
        }
        let _ = cmd_event.timed_wait(|_| {}, Duration::from_millis(5));
    }

    let lockstep = s.mode == Mode::Lockstep;
    let deadline = if lockstep {
        Duration::from_secs_f64(s.step_deadline_s)
    } else {
        Duration::from_secs_f64(s.step_deadline_s.max(s.dt_s))
    };
    let dt = Duration::from_secs_f64(s.dt_s);
    let cap = run.agents;
    let mut cmds = vec![(0.0, 0.0); cap];
    let mut answered = vec![false; cap];
    let mut on_time = vec![false; cap];
    let mut missed = Deadlines::default();
    let mut last_heard = vec![Instant::now(); cap];
    let mut scan_buf = vec![f32::INFINITY; laser.beams];
    let mut clock0 = Instant::now();
    let max_steps = s.max_steps() + 1;
    let mut step_ns = StepTimes::new(args.step_times.clone(), max_steps as usize, clock0);

    for k in 0..=max_steps {
        let begun = Instant::now();
        let t_s = k as f64 * s.dt_s;
        let end = k == max_steps;
        // A robot added at this step is in the world from this step's truth on, which tells
        // the launcher to start its agent; in lockstep the step then waits for its hello.
        let added: Vec<usize> = spawns
            .iter()
            .filter(|(ks, i, _)| *ks == k && *i < cap)
            .map(|&(_, i, pose)| {
                // Robots are added in the order Scenario::spawn_steps numbers them.
                let j = world.add_robot(pose);
                debug_assert_eq!(i, j);
                last_heard[j] = Instant::now();
                j
            })
            .collect();
        let n = world.robots.len();
        let due: Vec<usize> = kills
            .iter()
            .filter(|(ks, _)| *ks == k)
            .map(|(_, r)| *r)
            .collect();
        publish_truth(&truth_pub, &world, k, t_s, end, &missed);
        let _ = tracker_wake.notify();
        // The launcher reads every truth, but must be woken at once only when it acts on one.
        if k % OBSERVER_WAKE_STEPS == 0 || end || !due.is_empty() || !added.is_empty() {
            let _ = truth_event.notify();
        }
        if end {
            // Tell every agent the run is over.
            for (scan, wake) in scans.iter().zip(&wakes).take(n) {
                let _ = scan.send_copy(Scan {
                    step: k,
                    t_s,
                    end: 1,
                    ..Scan::default()
                });
                let _ = wake.notify();
            }
            break;
        }
        // A robot killed at this step stops now; in lockstep the step waits until the
        // launcher has killed its agent, so that no agent acts on it first.
        if !due.is_empty() {
            due.iter()
                .filter(|&&r| r < n)
                .for_each(|&r| world.stop_robot(r));
            if lockstep && !wait_for_control(&control, &cmd_event, k) {
                return Ok(());
            }
        }
        if lockstep && !added.is_empty() {
            match wait_for_hello(&cmds_in, &cmd_event, &added) {
                Hello::Ready => {}
                Hello::Stop => return Ok(()),
                // Its agent never started: the robot stands in the world, stopped.
                Hello::Silent(silent) => silent.into_iter().for_each(|i| world.stop_robot(i)),
            }
        }
        let sensed = Instant::now();
        for i in 0..n {
            if world.robots[i].slot != SLOT_ACTIVE {
                continue;
            }
            let scan = sense(
                &world,
                i,
                (&params, &laser),
                &mut rngs[i],
                &mut scan_buf,
                (k, t_s),
            );
            let _ = scans[i].send_copy(scan);
            let _ = wakes[i].notify();
        }

        // Collect the commands for step k.
        answered.iter_mut().for_each(|a| *a = false);
        on_time.iter_mut().for_each(|a| *a = false);
        let step_start = Instant::now();
        let mut wake_at = clock0 + dt.mul_f64((k + 1) as f64);
        let waiting = world_waits_for_commands(lockstep, k);
        let warming = waiting && !lockstep;
        if !waiting && step_start > wake_at {
            missed.late_steps += 1;
            // Behind the clock: this step's period begins when the step did, as a realtime
            // loop that overran goes on (ROS's Rate), rather than steps back to back until
            // the clock is caught up, each giving its agents less than a period.
            let from = begun.checked_sub(dt.mul_f64(k as f64)).unwrap_or(clock0);
            missed.behind += from.saturating_duration_since(clock0);
            clock0 = from;
            wake_at = clock0 + dt.mul_f64((k + 1) as f64);
        }
        loop {
            if termination_requested() {
                return Ok(());
            }
            for (i, sub) in cmds_in.iter().enumerate().take(n) {
                while let Ok(Some(c)) = sub.receive() {
                    if c.step == k || (!lockstep && c.step != READY_STEP && c.step <= k) {
                        cmds[i] = sane(&c);
                        answered[i] = true;
                        on_time[i] |= c.step == k;
                        last_heard[i] = Instant::now();
                    }
                }
            }
            let active = |i: &usize| world.robots[*i].slot == SLOT_ACTIVE;
            if waiting {
                if (0..n).filter(active).all(|i| answered[i]) {
                    step_ns.push(sensed.elapsed());
                    break;
                }
                let waited = step_start.elapsed();
                if waited >= deadline {
                    let silent: Vec<usize> =
                        (0..n).filter(|i| active(i) && !answered[*i]).collect();
                    silent.into_iter().for_each(|i| world.stop_robot(i));
                    break;
                }
                let _ = wait_at_most(&cmd_event, (deadline - waited).min(POLL));
            } else {
                let now = Instant::now();
                if now >= wake_at {
                    missed.commands += (0..n).filter(|i| active(i) && !on_time[*i]).count() as u64;
                    let silent: Vec<usize> = (0..n)
                        .filter(|i| active(i) && now.duration_since(last_heard[*i]) > deadline)
                        .collect();
                    silent.into_iter().for_each(|i| world.stop_robot(i));
                    break;
                }
                let _ = wait_at_most(&cmd_event, (wake_at - now).min(POLL));
            }
        }
        if warming {
            // The clock starts now: step k + 1 ends dt from here.
            clock0 = Instant::now() - dt.mul_f64((k + 1) as f64);
        }
        step(&mut world, &params, &cmds);
    }
    Ok(())
}

/// Each step's sense-to-act time, written to a file when world-sim ends, however it ends
/// (`swarm bench`; the launcher stops a run with SIGTERM).
struct StepTimes {
    path: Option<std::path::PathBuf>,
    ns: Vec<u64>,
    since: Instant,
}

impl StepTimes {
    fn new(path: Option<std::path::PathBuf>, steps: usize, since: Instant) -> Self {
        let cap = if path.is_some() { steps + 1 } else { 0 };
        Self {
            path,
            ns: Vec::with_capacity(cap),
            since,
        }
    }

    fn push(&mut self, d: Duration) {
        if self.path.is_some() {
            self.ns.push(d.as_nanos() as u64);
        }
    }
}

impl Drop for StepTimes {
    fn drop(&mut self) {
        if let Some(path) = &self.path {
            let mut text: String = self.ns.iter().map(|t| format!("{t}\n")).collect();
            text.push_str(&format!(
                "# loop_s {}\n",
                self.since.elapsed().as_secs_f64()
            ));
            let _ = std::fs::write(path, text);
        }
    }
}

/// How waiting for a new agent's hello ended.
enum Hello {
    Ready,
    Stop,
    /// These agents did not say hello within [`STARTUP_LIMIT`].
    Silent(Vec<usize>),
}

/// Waits for the hello of the agents of robots `added`, started by the launcher.
fn wait_for_hello(
    cmds: &[Subscriber<Svc, Cmd, ()>],
    wake: &Listener<Svc>,
    added: &[usize],
) -> Hello {
    let since = Instant::now();
    let mut ready = vec![false; added.len()];
    loop {
        for (k, &i) in added.iter().enumerate() {
            while let Ok(Some(c)) = cmds[i].receive() {
                ready[k] |= c.step == READY_STEP;
            }
        }
        if ready.iter().all(|&r| r) {
            return Hello::Ready;
        }
        if termination_requested() {
            return Hello::Stop;
        }
        if since.elapsed() > STARTUP_LIMIT {
            return Hello::Silent(
                added
                    .iter()
                    .zip(&ready)
                    .filter(|(_, r)| !**r)
                    .map(|(i, _)| *i)
                    .collect(),
            );
        }
        let _ = wake.timed_wait(|_| {}, POLL);
    }
}

/// Waits until the launcher says the events of step `k` are done; false on a stop request.
fn wait_for_control(control: &Subscriber<Svc, Control, ()>, wake: &Listener<Svc>, k: u64) -> bool {
    let since = Instant::now();
    loop {
        while let Ok(Some(c)) = control.receive() {
            if c.step >= k {
                return true;
            }
        }
        if termination_requested() {
            return false;
        }
        // The launcher is a process of the run: if it never answers, the run goes on anyway.
        if since.elapsed() > STARTUP_LIMIT {
            return true;
        }
        let _ = wake.timed_wait(|_| {}, POLL);
    }
}

/// Realtime: what missed its deadline so far.
#[derive(Default)]
struct Deadlines {
    /// Active robots' commands not in by the end of their step.
    commands: u64,
    /// Steps whose scans went out after the step had ended.
    late_steps: u64,
    /// How far the clock has moved on for late steps: simulated time behind the wall clock.
    behind: Duration,
}

fn publish_truth(
    publisher: &Publisher<Svc, Truth, ()>,
    world: &World,
    k: u64,
    t_s: f64,
    end: bool,
    missed: &Deadlines,
) {
    let Ok(sample) = publisher.loan_uninit() else {
        return;
    };
    let mut sample = sample.write_payload(Truth::default());
    let t = sample.payload_mut();
    t.step = k;
    t.t_s = t_s;
    t.count = world.robots.len() as u32;
    t.end = end as u32;
    t.contacts_total = world.contacts_total;
    t.missed_commands_total = missed.commands;
    t.late_steps_total = missed.late_steps;
    t.behind_wall_clock_s = missed.behind.as_secs_f64();
    for (out, r) in t.robots.iter_mut().zip(&world.robots) {
        *out = RobotTruth {
            x_m: r.pose.x,
            y_m: r.pose.y,
            yaw_rad: r.pose.yaw,
            v_mps: r.v_mps,
            omega_radps: r.omega_radps,
            slot: r.slot,
            contact: r.contact,
            new_contact: r.new_contact,
            _pad: [0; 5],
        };
    }
    let _ = sample.send();
}
