//! The same control loop over Unix datagram sockets: the bench plays world-sim (the same
//! physics, laser and noise streams) and the tracker (the same camera), `swarm bench-agent`
//! processes run the same agent core ([`super::socket_agent`]); only the transport differs.
//! Timed as world-sim times it: from the first scan sent to the last command back.
//!
//! Left out, in the sockets' favour: the truth world-sim publishes and the status the agents
//! publish (for the launcher), and the tracker's own process and wake-ups (its frame is
//! computed here, outside the timed part of a step).

use super::wire::{self, Inbox, Tag};
use shared_types::geometry::Pose;
use shared_types::msg::agent_to_world::Cmd;
use shared_types::msg::tracker_to_agent::Markers;
use shared_types::msg::READY_STEP;
use shared_types::noise::{stream, Source};
use shared_types::scenario::Scenario;
use std::path::Path;
use std::time::{Duration, Instant};
use tracker_emulator::adapter::fill_markers;
use tracker_emulator::camera::Camera;
use world_sim::adapter::{sane, sense, world_params};
use world_sim::world::{step, World};

/// How long the world waits for an agent's hello or command.
const LIMIT: Duration = Duration::from_secs(20);

/// What the loop over sockets came to.
pub struct SocketLoop {
    /// Each step's sense-to-act time, ns, in order.
    pub step_ns: Vec<u64>,
    /// Every robot's pose after the steps (as a run's truth of the step after the last).
    pub poses: Vec<Pose>,
}

/// Runs `steps` steps of scenario `s` (written at `scenario_path`, for the agents) with its
/// robots' agents as `swarm bench-agent` processes; sockets in `dir`.
pub fn measure(
    bin_dir: &Path,
    dir: &Path,
    scenario_path: &Path,
    s: &Scenario,
    steps: usize,
) -> Result<SocketLoop, String> {
    let n = s.robots.len();
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut inbox = Inbox::bind(wire::path(dir, "world"))?;
    // Placed as a lockstep run of n agents is: with few, world and agents share one CPU.
    let place = crate::launch::placement(
        true,
        n,
        &crate::launch::allowed_cpus(),
        crate::launch::current_cpu(),
    );
    let cpu = place.map(|p| p.children);
    let _pinned = cpu.and_then(|c| crate::launch::pin_this_thread(&[c]));
    let mut children = vec![];
    for i in 0..n {
        let args: Vec<String> = [
            "bench-agent",
            "--scenario",
            &scenario_path.to_string_lossy(),
            "--robot",
            &i.to_string(),
            "--dir",
            &dir.to_string_lossy(),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect();
        match crate::launch::spawn_on(bin_dir, "swarm", &args, cpu) {
            Ok(c) => children.push(c),
            Err(e) => {
                stop(&mut inbox, &mut children, &[]);
                return Err(e.to_string());
            }
        }
    }
    let mut agents = vec![];
    let result = (|| {
        // Every agent's hello: its socket is bound.
        let mut ready = vec![false; n];
        while !ready.iter().all(|&r| r) {
            let b = inbox
                .recv(LIMIT)
                .map_err(|e| format!("agents' hellos: {e}"))?;
            if let Some(c) = wire::decode_tagged::<Cmd>(b, Tag::Cmd) {
                if c.step == READY_STEP && (c.robot as usize) < n {
                    ready[c.robot as usize] = true;
                }
            }
        }
        for i in 0..n {
            agents.push(Inbox::connect(&wire::path(dir, &format!("agent-{i}")))?);
        }
        run_steps(s, &mut inbox, &agents, steps)
    })();
    stop(&mut inbox, &mut children, &agents);
    result
}

/// The loop itself: world and tracker here, the agents behind `agents`.
fn run_steps(
    s: &Scenario,
    inbox: &mut Inbox,
    agents: &[std::os::unix::net::UnixDatagram],
    steps: usize,
) -> Result<SocketLoop, String> {
    let n = agents.len();
    let (params, laser) = world_params(s);
    let poses: Vec<Pose> = s.robots.iter().map(|r| r.pose()).collect();
    let mut world = World::new(&poses, s.obstacles());
    let mut rngs: Vec<_> = (0..n).map(|i| stream(s.seed, Source::Laser(i))).collect();
    let mut camera = Camera::new(s.tracker.clone(), s.seed);
    let mut scan_buf = vec![f32::INFINITY; laser.beams];
    let mut cmds = vec![(0.0, 0.0); n];
    let mut answered = vec![false; n];
    let mut markers = Box::<Markers>::default();
    let mut out = Vec::with_capacity(wire::MAX_DATAGRAM);
    let mut ns = Vec::with_capacity(steps);
    let observe = |camera: &mut Camera, world: &World, k: u64, m: &mut Markers| {
        let truth: Vec<Option<Pose>> = world.poses().iter().map(|p| Some(*p)).collect();
        *m = Markers::default();
        let frame = camera.observe(k as f64 * s.dt_s, &truth);
        fill_markers(m, k, n, frame);
    };
    // Step 0 uses the tracker's delivery of step 0, step k that of k - 1 (as in lockstep).
    observe(&mut camera, &world, 0, &mut markers);
    for k in 0..steps as u64 {
        let t_s = k as f64 * s.dt_s;
        let t0 = Instant::now();
        for (i, to) in agents.iter().enumerate() {
            let scan = sense(
                &world,
                i,
                (&params, &laser),
                &mut rngs[i],
                &mut scan_buf,
                (k, t_s),
            );
            wire::encode_step(&scan, &markers, &mut out);
            if !inbox.send(to, &out, LIMIT)? {
                return Err(format!("agent {i} is gone"));
            }
        }
        answered.fill(false);
        let mut left = n;
        while left > 0 {
            let b = inbox
                .recv(LIMIT)
                .map_err(|e| format!("step {k}'s commands: {e}"))?;
            let Some(c) = wire::decode_tagged::<Cmd>(b, Tag::Cmd) else {
                continue;
            };
            let i = c.robot as usize;
            if c.step == k && i < n && !answered[i] {
                answered[i] = true;
                left -= 1;
                cmds[i] = sane(&c);
            }
        }
        ns.push(t0.elapsed().as_nanos() as u64);
        observe(&mut camera, &world, k, &mut markers);
        step(&mut world, &params, &cmds);
    }
    Ok(SocketLoop {
        step_ns: ns,
        poses: world.poses().to_vec(),
    })
}

/// Tells every agent the run is over (taking in what they still send) and waits for them all.
fn stop(
    inbox: &mut Inbox,
    children: &mut [std::process::Child],
    agents: &[std::os::unix::net::UnixDatagram],
) {
    let end = (Tag::End as u64).to_le_bytes();
    for a in agents {
        let _ = inbox.send(a, &end, Duration::from_secs(1));
    }
    for c in children.iter_mut() {
        let _ = crate::launch::wait_or_kill(c, Duration::from_secs(2));
    }
}
