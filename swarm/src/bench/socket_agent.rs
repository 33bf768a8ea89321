//! `swarm bench-agent`: one robot's agent in the control loop over Unix datagram sockets
//! ([`super::socket_loop`]). The same core as `robot-agent` ([`Agent::step`]), fed the same
//! way as its lockstep adapter feeds it: step k hears the flags and bids sent before it and
//! the tracker's delivery of step k - 1; it sends its bids and, at its turn, its flags to
//! every other agent, then its command to the world.

use super::wire::{self, Inbox, Tag};
use robot_agent::adapter::{flag_window_steps, sends_flags_at, Frame};
use robot_agent::agent::{Agent, Inputs};
use robot_agent::config::AgentConfig;
use robot_agent::inbox::FlagInbox;
use robot_agent::perception::ScanView;
use shared_types::msg::agent_to_agent::{Bids, Flags};
use shared_types::msg::agent_to_world::Cmd;
use shared_types::msg::tracker_to_agent::Markers;
use shared_types::msg::READY_STEP;
use shared_types::process::termination_requested;
use shared_types::scenario;
use shared_types::services::Run;
use std::os::unix::net::UnixDatagram;
use std::path::Path;
use std::time::Duration;

/// How long an agent waits for the world's next step, or for room in a full queue.
const LIMIT: Duration = Duration::from_secs(30);

/// Why `swarm bench-agent` ended early.
#[derive(Debug)]
pub enum AgentError {
    /// The scenario or the robot index is not usable (exit status 2).
    Usage(String),
    /// The loop failed: a socket, or the world silent.
    Loop(String),
}

/// Runs robot `me`'s agent of the scenario at `scenario_path` until the world says the end
/// or is gone, or SIGINT/SIGTERM.
pub fn run(scenario_path: &Path, me: usize, dir: &Path) -> Result<(), AgentError> {
    let s = scenario::load(scenario_path, &[]).map_err(|e| AgentError::Usage(e.to_string()))?;
    let n = s.robots.len();
    if me >= n {
        return Err(AgentError::Usage(format!(
            "--robot must be below {n}, the scenario's robots"
        )));
    }
    let r = agent(&s, me, dir);
    if termination_requested() {
        return Ok(());
    }
    r.map_err(AgentError::Loop)
}

fn agent(s: &scenario::Scenario, me: usize, dir: &Path) -> Result<(), String> {
    let n = s.robots.len();
    // Flags on the same turns as the run's agents send them, the FL's every 4 steps as well.
    let run = Run::new("bench", n);
    let (turns, my_turn) = (run.flag_turns() as u64, run.flag_turn_of(me) as u64);
    let mut inbox = Inbox::bind(wire::path(dir, &format!("agent-{me}")))?;
    let world = Inbox::connect(&wire::path(dir, "world"))?;
    let mut out = Vec::with_capacity(wire::MAX_DATAGRAM);
    let hello = Cmd {
        step: READY_STEP,
        robot: me as u32,
        ..Cmd::default()
    };
    wire::encode(Tag::Cmd, &hello, &mut out);
    if !inbox.send(&world, &out, LIMIT)? {
        return Err("no world to say hello to".into());
    }

    let mut agent = Agent::new(AgentConfig::from_scenario(s, me));
    let mut flags = FlagInbox::new(n, flag_window_steps(turns));
    let mut bids: Vec<Bids> = Vec::new();
    let mut heard: Vec<Flags> = Vec::new();
    let mut markers = Box::<Markers>::default();
    let mut frame = Frame::default();
    // Connected at the first step: every agent is bound by then (the world waited for all).
    let mut peers: Vec<UnixDatagram> = Vec::new();
    loop {
        let b = inbox.recv(LIMIT)?;
        match wire::tag(b) {
            Some(Tag::End) => return Ok(()),
            Some(Tag::Flags) => heard.extend(wire::decode::<Flags>(b)),
            Some(Tag::Bids) => bids.extend(wire::decode::<Bids>(b)),
            Some(Tag::Step) => {
                let Some(scan) = wire::decode_step(b, &mut markers) else {
                    continue;
                };
                if peers.is_empty() {
                    peers = (0..n)
                        .filter(|&j| j != me)
                        .map(|j| Inbox::connect(&wire::path(dir, &format!("agent-{j}"))))
                        .collect::<Result<_, _>>()?;
                }
                let k = scan.step;
                heard.drain(..).for_each(|f| flags.take(f, k));
                frame.fill(&markers);
                let from = agent.formation().round_id();
                bids.retain(|b| (b.epoch, b.round) >= (from.epoch, from.round));
                let inputs = Inputs {
                    step: k,
                    t_s: scan.t_s,
                    scan: ScanView::of(&scan),
                    markers: &frame.poses,
                    bids: &bids,
                    flags: flags.heard(k),
                    // As in lockstep, a silent agent is taken for failed by its silence alone.
                    departed: &[],
                };
                let o = agent.step(&inputs);
                // An agent hears its own bids and flags too, as a subscriber of the services
                // it publishes on does.
                if let Some(b) = o.bids {
                    wire::encode(Tag::Bids, &b, &mut out);
                    for p in &peers {
                        inbox.send(p, &out, LIMIT)?;
                    }
                    bids.push(b);
                }
                if sends_flags_at(k, turns, my_turn, &o.flags) {
                    wire::encode(Tag::Flags, &o.flags, &mut out);
                    for p in &peers {
                        inbox.send(p, &out, LIMIT)?;
                    }
                    heard.push(o.flags);
                }
                let cmd = Cmd {
                    step: k,
                    robot: me as u32,
                    _pad: 0,
                    v_mps: o.v_mps,
                    omega_radps: o.omega_radps,
                };
                wire::encode(Tag::Cmd, &cmd, &mut out);
                if !inbox.send(&world, &out, LIMIT)? {
                    return Ok(()); // the world is gone: the loop is over
                }
            }
            _ => {}
        }
    }
}
