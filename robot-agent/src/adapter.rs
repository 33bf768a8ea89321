//! The robot-agent process: owns the iceoryx2 ports, turns messages into the core's
//! [`Inputs`], and sends what [`Agent::step`] returns.
//!
//! It waits on its `robot/<i>/wake` event (notified by world-sim with each scan and by the
//! tracker with a frame that came late: in lockstep, or at step 0), never by sleeping. In
//! realtime the agent steps on its scan with the tracker's newest delivery, but waits for the
//! first (see [`delivery_for_step`]). In lockstep the
//! step for scan k uses the tracker's delivery of step k-1 (step 0: of step 0), which the
//! tracker produces while the agents work on step k-1, so the tracker stays off the critical
//! path and the inputs of every step are fixed: the run is deterministic.

use crate::agent::{Agent, Inputs};
use crate::config::AgentConfig;
use crate::inbox::FlagInbox;
use crate::perception::{marker_pose, ScanView};
use iceoryx2::port::update_connections::UpdateConnections;
use shared_types::geometry::Pose;
use shared_types::msg::agent_to_agent::{Bids, Flags, FLAG_LEADER};
use shared_types::msg::agent_to_world::Cmd;
use shared_types::msg::tracker_to_agent::Markers;
use shared_types::msg::world_to_agent::Scan;
use shared_types::msg::{world_waits_for_commands, READY_STEP};
use shared_types::process::{termination_requested, wait_failed, ChildArgs};
use shared_types::scenario::Mode;
use shared_types::services::{create_agent_node, flag_senders, OpenError, PortResult, Run};
use std::collections::VecDeque;
use std::time::Duration;

/// How long one wait lasts before the agent checks for a stop request again.
const POLL: Duration = Duration::from_millis(200);
/// How often the hello is repeated until world-sim starts.
const STARTUP_POLL: Duration = Duration::from_millis(10);
/// Tracker deliveries kept, newest last.
const MARKER_HISTORY: usize = 8;
/// Steps a robot's newest flags are heard for (its heartbeat older than that: not heard), at
/// the least; see [`flag_window_steps`].
pub const FLAG_WINDOW_STEPS: u64 = 16;

/// Steps a robot's newest flags are heard for when robots send theirs every `turns` steps:
/// two turns, at least [`FLAG_WINDOW_STEPS`] (32 at 256 agents, 16 up to 128).
pub fn flag_window_steps(turns: u64) -> u64 {
    FLAG_WINDOW_STEPS.max(2 * turns)
}

/// Runs agent `args.robot` until the run ends or SIGINT/SIGTERM.
pub fn run(args: &ChildArgs) -> Result<(), OpenError> {
    let scenario = args.load_scenario("robot-agent");
    let Some(me) = args.robot.filter(|&r| r < scenario.capacity()) else {
        eprintln!(
            "robot-agent: --robot must be an index below {}",
            scenario.capacity()
        );
        std::process::exit(2);
    };
    let run = Run::new(&args.run_id, scenario.capacity());
    let node = create_agent_node(&args.run_id, me)?;
    let scan_sub = run.scan(&node, me)?.subscriber_builder().create().port()?;
    let wake = run.wake(&node, me)?.listener_builder().create().port()?;
    let cmd_pub = run.cmd(&node, me)?.publisher_builder().create().port()?;
    let cmd_event = run.cmd_event(&node)?.notifier_builder().create().port()?;
    let markers_sub = run.markers(&node)?.subscriber_builder().create().port()?;
    let bids_pub = run
        .bids(&node, run.bid_group_of(me))?
        .publisher_builder()
        .create()
        .port()?;
    let bids_subs = (0..run.bid_groups())
        .map(|g| run.bids(&node, g)?.subscriber_builder().create().port())
        .collect::<Result<Vec<_>, _>>()?;
    let (turns, my_turn) = (run.flag_turns() as u64, run.flag_turn_of(me) as u64);
    let flags_services = (0..run.flag_services())
        .map(|t| run.flags(&node, t))
        .collect::<Result<Vec<_>, _>>()?;
    let flags_pub = flags_services[run.flag_service_of(me)]
        .publisher_builder()
        .name(&Run::flags_publisher_name(me))
        .create()
        .port()?;
    let flags_subs = flags_services
        .iter()
        .map(|f| f.subscriber_builder().create().port())
        .collect::<Result<Vec<_>, _>>()?;
    let status_pub = run.status(&node, me)?.publisher_builder().create().port()?;

    // Hello: world-sim starts stepping once every agent has said it is listening. Said again
    // until the first scan comes, since world-sim may not have been connected to hear it.
    let hello = Cmd {
        step: READY_STEP,
        robot: me as u32,
        ..Cmd::default()
    };

    let lockstep = scenario.mode == Mode::Lockstep;
    let mut agent = Agent::new(AgentConfig::from_scenario(&scenario, me));
    let mut last_bids_look: Option<u64> = None;
    let mut markers: VecDeque<Frame> = VecDeque::with_capacity(MARKER_HISTORY);
    // The newest scan not yet stepped on, copied out of its sample into one buffer for the
    // run (a box a step was most of an agent's allocations).
    let mut scan: Box<Scan> = Box::default();
    let mut have_scan = false;
    let mut bids: Vec<Bids> = Vec::new();
    let mut last_step: Option<u64> = None;
    let mut inbox = FlagInbox::new(run.agents, flag_window_steps(turns));
    let (mut departed, mut present) = (Vec::<usize>::new(), Vec::<usize>::new());

    loop {
        if termination_requested() {
            return Ok(());
        }
        if last_step.is_none() && !have_scan {
            cmd_pub.send_copy(hello).port()?;
            cmd_event.notify().port()?;
        }
        let wait = if last_step.is_none() {
            STARTUP_POLL
        } else {
            POLL
        };
        if wait_failed(wake.timed_wait(|_| {}, wait)) {
            return Ok(());
        }
        while let Ok(Some(m)) = markers_sub.receive() {
            // The poses only, not the message sized for the largest swarm (8 KB).
            let mut frame = match markers.len() {
                MARKER_HISTORY => markers.pop_front().expect("full"),
                _ => Frame::default(),
            };
            frame.fill(&m);
            markers.push_back(frame);
        }
        while let Ok(Some(s)) = scan_sub.receive() {
            if s.end != 0 {
                return Ok(());
            }
            if last_step.is_none_or(|l| s.step > l) {
                *scan = *s;
                have_scan = true;
            }
        }
        if !have_scan {
            continue;
        }
        let s: &Scan = &scan;
        let k = s.step;
        // Only at a step where the agent may close the open round (its turn) are the answers
        // of use, and a look costs a look at every agent's connection.
        if agent.formation().takes_answers_at(k, last_bids_look) {
            // In whatever order the services give them: the agent orders a round's bids.
            for sub in &bids_subs {
                while let Ok(Some(b)) = sub.receive() {
                    bids.push(b.used_copy());
                }
            }
            last_bids_look = Some(k);
        }
        if last_step.is_none() {
            // Every other process's ports exist by the first scan (world-sim starts once all
            // agents are listening): connect to them all now, in a step world-sim waits for,
            // and not in the first step each port is used in. With 256 agents that is some 1,500
            // shared-memory segments an agent maps, which in realtime made the first second's
            // steps miss their deadlines.
            let ports: [&dyn UpdateConnections; 6] = [
                &scan_sub,
                &markers_sub,
                &cmd_pub,
                &bids_pub,
                &flags_pub,
                &status_pub,
            ];
            let subs = bids_subs.iter().map(|s| s as &dyn UpdateConnections);
            let subs = subs.chain(flags_subs.iter().map(|s| s as &dyn UpdateConnections));
            for port in ports.into_iter().chain(subs) {
                let _ = port.update_connections();
            }
        }
        // The flags of step k - 1 are on the services of its turn, and every 4 steps the FL's
        // on its own: look there only (a look goes through every publisher of a service). In
        // lockstep all of them are in before step k begins; in realtime one sent late is taken
        // at that service's next turn. An agent that skipped steps (realtime, the machine
        // behind) looks at the turns of the steps it skipped too: one that kept skipping the
        // same turns would hear nothing from their robots and take them for failed.
        let fl = agent.formation().current.leader().filter(|&fl| fl != me);
        for f in flag_services_due(&run, flag_steps_due(last_step, k, turns), fl) {
            while let Ok(Some(flag)) = flags_subs[f].receive() {
                inbox.take(*flag, k);
            }
        }
        let Delivery::Use(frame) = delivery_for_step(&markers, k, lockstep, last_step.is_none())
        else {
            continue; // not delivered yet: wait for the tracker's wake-up
        };
        let marker_poses = frame.map_or(&[][..], |f| &f.poses[..]);
        // Answers to rounds this agent has closed are of no use, unless a pass that may stand
        // for a later one; those to a later round are from an agent ahead, and kept for it.
        // (Keeping every bid of the last steps made 4,000 of them to look through each step
        // of a 256-robot election.)
        let from = agent.formation().round_id();
        bids.retain(|b| from.may_be_answered_by(b));
        // A member silent past the heartbeat: is its agent still on its flags service?
        let suspects = agent.suspects(k);
        if !suspects.is_empty() {
            present.clear();
            let mut services: Vec<usize> =
                suspects.iter().map(|&r| run.flag_service_of(r)).collect();
            services.sort_unstable();
            services.dedup();
            services
                .into_iter()
                .for_each(|f| flag_senders(&flags_services[f], &mut present));
            departed.extend(suspects.iter().filter(|r| !present.contains(r)));
            departed.sort_unstable();
            departed.dedup();
        }
        let inputs = Inputs {
            step: k,
            t_s: s.t_s,
            scan: ScanView::of(s),
            markers: marker_poses,
            bids: &bids,
            flags: inbox.heard(k),
            departed: &departed,
        };
        let out = agent.step(&inputs);
        if let Some(b) = out.bids {
            let _ = bids_pub.send_copy(b);
        }
        if sends_flags_at(k, turns, my_turn, &out.flags) {
            let _ = flags_pub.send_copy(out.flags);
        }
        let _ = status_pub.send_copy(out.status);
        let cmd = Cmd {
            step: k,
            robot: me as u32,
            _pad: 0,
            v_mps: out.v_mps,
            omega_radps: out.omega_radps,
        };
        let _ = cmd_pub.send_copy(cmd);
        // In realtime world-sim takes the commands in when its step ends (after the warm-up):
        // a notification would only wake it for nothing.
        if world_waits_for_commands(lockstep, k) {
            let _ = cmd_event.notify();
        }
        last_step = Some(k);
        have_scan = false;
    }
}

/// The steps whose turns' flags step `k` looks at, when the last step taken was `last`: those
/// since it (k - 1 alone when none was skipped, and at the first step), at most one a turn.
fn flag_steps_due(last: Option<u64>, k: u64, turns: u64) -> std::ops::Range<u64> {
    let from = match last {
        Some(l) if l < k => l.max(k.saturating_sub(turns)),
        _ => k.saturating_sub(1),
    };
    from..k.max(1)
}

/// The flags services to look at for the flags of steps `due`: those of the steps' turns,
/// and, where one of the steps is one the FL (`fl`, another robot) sends at besides its turn
/// ([`FL_FLAG_STEPS`]), the FL's; each once.
fn flag_services_due(
    run: &Run,
    due: std::ops::Range<u64>,
    fl: Option<usize>,
) -> impl Iterator<Item = usize> + '_ {
    let turns = run.flag_turns() as u64;
    let of_turn = move |t: u64| run.flag_services_of_turn((t % turns) as usize);
    let fl_service = fl
        .filter(|&fl| fl < run.agents)
        .map(|fl| run.flag_service_of(fl))
        .filter(|_| due.clone().any(fl_sends_besides_its_turn))
        .filter(|f| !due.clone().any(|t| of_turn(t).contains(f)));
    due.flat_map(of_turn).chain(fl_service)
}

/// Whether an agent whose turn is `my_turn` of `turns` sends `flags`, its flags of step `k`:
/// at its turn, and the FL every [`FL_FLAG_STEPS`] steps as well, since every follower steers
/// by the FL's heading and speed (at 256 agents a turn comes every 0.64 s).
pub fn sends_flags_at(k: u64, turns: u64, my_turn: u64, flags: &Flags) -> bool {
    k % turns.max(1) == my_turn || (flags.bits & FLAG_LEADER != 0 && fl_sends_besides_its_turn(k))
}

/// Whether the FL sends its flags at step `k` whatever its turn: every [`FL_FLAG_STEPS`].
fn fl_sends_besides_its_turn(k: u64) -> bool {
    k.is_multiple_of(FL_FLAG_STEPS)
}

/// The FL sends its flags every this many steps (0.08 s), besides its turn. At 256 agents in
/// lockstep (10 s) that took the FP deviation from a mean of 1.84 mm and a max of 14.5 mm to
/// 1.12 and 6.3 (every step: 1.04 and 4.3, at four times the cost: each agent takes in the
/// FL's flags, and the FL sends to every agent).
pub const FL_FLAG_STEPS: u64 = 4;

/// Which of the tracker's deliveries a step uses.
pub enum Delivery<'a> {
    /// This one (none: the step goes on without markers).
    Use(Option<&'a Frame>),
    /// The one it needs is yet to come: wait for the tracker's wake-up.
    Wait,
}

/// The tracker's delivery step `k` uses, of those kept (oldest first); `first`: this agent's
/// first step. In lockstep exactly the delivery of step k - 1 (step 0: of step 0), which makes
/// every step's inputs fixed. In realtime the newest, but the run's first step, which
/// world-sim waits for, waits for the tracker's first delivery: without it the robot would
/// not know where it is and would answer the leader's election without a bid, and the
/// election would wait a round for it (at 256 robots 256 more answers, each taken in by
/// every agent).
pub fn delivery_for_step(
    frames: &VecDeque<Frame>,
    k: u64,
    lockstep: bool,
    first: bool,
) -> Delivery<'_> {
    if !lockstep {
        return match frames.iter().rev().find(|m| m.step <= k) {
            None if first && world_waits_for_commands(false, k) => Delivery::Wait,
            m => Delivery::Use(m),
        };
    }
    let want = k.saturating_sub(1);
    match frames.iter().rev().find(|m| m.step == want) {
        Some(m) => Delivery::Use(Some(m)),
        None if frames.back().is_some_and(|m| m.step > want) => Delivery::Use(None),
        // An agent started during the run (a robot added) missed that delivery.
        None if first && k > 0 => Delivery::Use(None),
        None => Delivery::Wait,
    }
}

/// One tracker delivery as the agent keeps it: its step and the poses it gave.
#[derive(Default)]
pub struct Frame {
    pub step: u64,
    /// Robot i's marker pose, if detected.
    pub poses: Vec<Option<Pose>>,
}

impl Frame {
    /// This frame as the delivery `m`, reusing its storage.
    pub fn fill(&mut self, m: &Markers) {
        let n = (m.count as usize).min(m.markers.len());
        self.step = m.step;
        self.poses.clear();
        self.poses.extend(
            m.markers[..n]
                .iter()
                .map(|m| marker_pose(m.x_m, m.y_m, m.yaw_rad, m.valid != 0)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::{
        delivery_for_step, flag_services_due, flag_steps_due, flag_window_steps, sends_flags_at,
        Delivery, Frame,
    };
    use shared_types::msg::agent_to_agent::{Flags, FLAG_LEADER};
    use shared_types::services::Run;
    use std::collections::VecDeque;

    fn frames(steps: &[u64]) -> VecDeque<Frame> {
        let frame = |&step: &u64| Frame {
            step,
            poses: vec![],
        };
        steps.iter().map(frame).collect()
    }

    fn used(d: Delivery) -> Option<Option<u64>> {
        match d {
            Delivery::Use(f) => Some(f.map(|f| f.step)),
            Delivery::Wait => None,
        }
    }

    #[test]
    fn lockstep_uses_the_delivery_of_the_step_before_and_waits_for_it() {
        let f = frames(&[3, 4]);
        assert_eq!(used(delivery_for_step(&f, 5, true, false)), Some(Some(4)));
        assert_eq!(used(delivery_for_step(&f, 6, true, false)), None);
        // Step 0 uses the delivery of step 0.
        assert_eq!(
            used(delivery_for_step(&frames(&[0]), 0, true, true)),
            Some(Some(0))
        );
        assert_eq!(used(delivery_for_step(&frames(&[]), 0, true, true)), None);
        // Gone by (only later ones kept), or missed by an agent added during the run.
        assert_eq!(
            used(delivery_for_step(&frames(&[7]), 5, true, false)),
            Some(None)
        );
        assert_eq!(
            used(delivery_for_step(&frames(&[]), 500, true, true)),
            Some(None)
        );
    }

    #[test]
    fn realtime_uses_the_newest_and_waits_only_for_the_first_at_the_warm_up() {
        let f = frames(&[3, 5, 9]);
        assert_eq!(used(delivery_for_step(&f, 7, false, false)), Some(Some(5)));
        assert_eq!(used(delivery_for_step(&f, 2, false, false)), Some(None));
        // The run's first steps (world-sim waits for them): the tracker's first delivery.
        assert_eq!(used(delivery_for_step(&frames(&[]), 0, false, true)), None);
        assert_eq!(used(delivery_for_step(&frames(&[]), 1, false, true)), None);
        assert_eq!(
            used(delivery_for_step(&frames(&[0]), 0, false, true)),
            Some(Some(0))
        );
        // Past the warm-up (an agent added during the run), or once stepping: never.
        assert_eq!(
            used(delivery_for_step(&frames(&[]), 2, false, true)),
            Some(None)
        );
        assert_eq!(
            used(delivery_for_step(&frames(&[]), 1, false, false)),
            Some(None)
        );
    }

    #[test]
    fn a_robots_flags_are_heard_for_two_of_its_turns_and_at_least_16_steps() {
        assert_eq!(flag_window_steps(1), 16);
        assert_eq!(flag_window_steps(8), 16);
        assert_eq!(flag_window_steps(9), 18);
        assert_eq!(flag_window_steps(16), 32);
    }

    #[test]
    fn flags_are_looked_for_at_the_turns_of_every_step_since_the_last() {
        // Every step taken: step k - 1's turn alone, as in lockstep.
        assert_eq!(flag_steps_due(Some(9), 10, 8), 9..10);
        assert_eq!(flag_steps_due(None, 0, 8), 0..1);
        assert_eq!(
            flag_steps_due(None, 500, 8),
            499..500,
            "a robot added mid-run"
        );
        // Steps 10 to 13 skipped: their turns too.
        assert_eq!(flag_steps_due(Some(10), 14, 8), 10..14);
        // More skipped than there are turns: every turn once.
        assert_eq!(flag_steps_due(Some(10), 30, 8), 22..30);
        assert_eq!(flag_steps_due(Some(10), 30, 1), 29..30);
    }

    #[test]
    fn the_fl_sends_its_flags_every_4_steps_the_others_at_their_turn() {
        let follower = Flags::default();
        let fl = Flags {
            bits: FLAG_LEADER,
            ..Flags::default()
        };
        // 32 turns (256 agents), this robot's turn 5.
        assert!(sends_flags_at(37, 32, 5, &follower));
        assert!(!sends_flags_at(40, 32, 5, &follower));
        // The FL at its turn, and every 4 steps.
        assert!(sends_flags_at(37, 32, 5, &fl));
        assert!(sends_flags_at(40, 32, 5, &fl));
        assert!(!sends_flags_at(41, 32, 5, &fl));
        // One turn (up to 64 agents): every step.
        assert!(sends_flags_at(38, 1, 0, &follower));
    }

    #[test]
    fn the_fls_service_is_looked_at_for_its_steps_once() {
        let run = Run::new("t", 256);
        let services = |due, fl| flag_services_due(&run, due, fl).collect::<Vec<_>>();
        let turn = |t: u64| run.flag_services_of_turn(t as usize).collect::<Vec<_>>();
        let fl = 77;
        let (fl_service, fl_turn) = (run.flag_service_of(fl), run.flag_turn_of(fl) as u64);
        // A step the FL sends at (a multiple of 4) whose turn is on other services.
        let other = (0..32)
            .find(|&t| t % 4 == 0 && !turn(t).contains(&fl_service))
            .expect("a turn");
        let mut want = turn(other);
        want.push(fl_service);
        assert_eq!(services(other..other + 1, Some(fl)), want);
        assert_eq!(services(other..other + 1, None), turn(other));
        // Not at the steps between, unless on the FL's turn.
        assert_eq!(services(other + 1..other + 2, Some(fl)), turn(other + 1));
        assert_eq!(
            services(other + 1..other + 4, Some(fl)).len(),
            3 * turn(0).len()
        );
        // Skipped steps that hold one it sends at: its service once.
        assert_eq!(
            services(other + 1..other + 5, Some(fl)).last(),
            Some(&fl_service)
        );
        // At a turn on the FL's service, that service once.
        let at_turn = (fl_turn..fl_turn + 1).chain((fl_turn + 32)..(fl_turn + 33));
        for t in at_turn {
            assert_eq!(services(t..t + 1, Some(fl)), turn(fl_turn));
        }
        // One turn (64 agents): every service at every step, none twice.
        let small = Run::new("t", 64);
        let all: Vec<usize> = (0..small.flag_services()).collect();
        assert_eq!(
            flag_services_due(&small, 9..10, Some(3)).collect::<Vec<_>>(),
            all
        );
    }
}
