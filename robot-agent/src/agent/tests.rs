//! Agents driven directly, several in one test, with hand-made inputs.

use super::*;
use crate::assignment::Phase;
use glam::DVec2;
use proptest::prelude::*;
use shared_types::scenario::{parse, Mode, Scenario};
use shared_types::services::Run;

const SCENARIO: &str = r#"
name = "agents"
[formation]
shape = "equilateral"
destination = [5.0, 0.0]
[leader]
waypoints = [[0.0, 0.0], [5.0, 0.0]]
[[robots]]
pose = [-0.312, 0.18, 0.0]
[[robots]]
pose = [0.0, 0.0, 0.0]
[[robots]]
pose = [-0.312, -0.18, 0.0]
"#;

fn scenario() -> Scenario {
    parse(SCENARIO, &[]).unwrap()
}

const OPEN: [f32; 360] = [f32::INFINITY; 360];

fn scan() -> ScanView<'static> {
    ScanView {
        angle_min_rad: -core::f64::consts::PI,
        angle_increment_rad: core::f64::consts::TAU / 360.0,
        ranges_m: &OPEN,
    }
}

/// Steps every agent once with the same markers and what they all sent the step before.
fn step_all(
    agents: &mut [Agent],
    k: u64,
    markers: &[Option<Pose>],
    bids: &mut Vec<Bids>,
    flags: &mut Vec<Flags>,
) -> Vec<Outputs> {
    step_all_with(agents, k, markers, bids, flags, &[])
}

/// [`step_all`], the agents of the robots `departed` known to have ended.
fn step_all_with(
    agents: &mut [Agent],
    k: u64,
    markers: &[Option<Pose>],
    bids: &mut Vec<Bids>,
    flags: &mut Vec<Flags>,
    departed: &[usize],
) -> Vec<Outputs> {
    let heard_bids = bids.clone();
    let heard_flags = flags.clone();
    let outs: Vec<Outputs> = agents
        .iter_mut()
        .map(|a| {
            a.step(&Inputs {
                step: k,
                t_s: k as f64 * 0.02,
                scan: scan(),
                markers,
                bids: &heard_bids,
                flags: &heard_flags,
                departed,
            })
        })
        .collect();
    bids.extend(outs.iter().filter_map(|o| o.bids));
    flags.extend(outs.iter().map(|o| o.flags));
    outs
}

#[test]
fn every_agent_reaches_the_same_assignment_without_a_coordinator() {
    let s = scenario();
    let mut agents: Vec<Agent> = (0..3)
        .map(|i| Agent::new(AgentConfig::from_scenario(&s, i)))
        .collect();
    let markers: Vec<Option<Pose>> = s.robots.iter().map(|r| Some(r.pose())).collect();
    let (mut bids, mut flags) = (vec![], vec![]);
    for k in 0..4 {
        step_all(&mut agents, k, &markers, &mut bids, &mut flags);
    }
    let first = agents[0].assignment().clone();
    assert_eq!(first.phase, Phase::Done);
    // Robot 1 is nearest the destination: it leads.
    assert_eq!(first.leader(), Some(1));
    // Robot 0 (behind-left) takes FP1 (behind-left of the FL), robot 2 FP2.
    assert_eq!(first.robot_of_fp, vec![Some(1), Some(0), Some(2)]);
    for a in &agents {
        assert_eq!(a.assignment(), &first);
    }
    let adj = first.adjacency(3);
    assert_eq!((adj[(0, 1)], adj[(2, 1)], adj[(2, 0)]), (1, 1, 1));
}

#[test]
fn in_realtime_a_bid_for_the_fl_is_also_a_pass_for_the_rounds_after() {
    let s = scenario();
    let mut a = Agent::new(AgentConfig::from_scenario(&s, 2));
    a.formation.open_round_for_test(0);
    a.own = Some(Pose::new(-0.312, -0.18, 0.0));
    let seen = [Sighting {
        robot: 0,
        rel_m: DVec2::new(0.0, 0.36),
    }];
    // Lockstep: the bid alone.
    let b = a.make_bids(&scan(), &seen).unwrap();
    assert_eq!((b.count, b.entries()[0].fp, b.pass_rounds), (1, 0, 0));
    // Realtime: the bid, and a pass naming robot 0.
    a.cfg.round_timeout_steps = 250;
    let b = a.make_bids(&scan(), &seen).unwrap();
    assert_eq!((b.count, b.entries()[0].fp), (1, 0));
    assert_eq!((b.pass_rounds, b.neighbours()), (14, &[0u16][..]));
    // It stands for the next round (the FL elected: robot 1) while robot 0 has no FP: the
    // agents count robot 2 as answered.
    let id = RoundId { epoch: 0, round: 1 };
    let answers = decode_answers(&[b], id);
    assert!(answers.from.is_empty() && answers.bids.is_empty());
    let mut has_fp = vec![false, true, false];
    assert!(answers.passed(2, &has_fp));
    has_fp[0] = true;
    assert!(!answers.passed(2, &has_fp), "robot 0 has an FP");
    // After the FL failed in a small formation the rounds after the election are global and
    // take no pass: the bid alone.
    a.formation.current.global = true;
    assert_eq!(a.make_bids(&scan(), &seen).unwrap().pass_rounds, 0);
}

#[test]
fn a_bid_counts_only_the_leaders_in_sight() {
    let s = scenario();
    let mut a = Agent::new(AgentConfig::from_scenario(&s, 2));
    // Elect robot 1 and give FP1 to robot 0 by hand: FP2's LLs are the FL (robot 1) and robot 0.
    a.formation.current.resolve(&[
        Bid {
            robot: 1,
            shape: ShapeKind::Equilateral,
            fp: 0,
            cost_m: 1.0,
        },
        Bid {
            robot: 0,
            shape: ShapeKind::Equilateral,
            fp: 0,
            cost_m: 2.0,
        },
        Bid {
            robot: 2,
            shape: ShapeKind::Equilateral,
            fp: 0,
            cost_m: 3.0,
        },
    ]);
    a.formation.current.resolve(&[Bid {
        robot: 0,
        shape: ShapeKind::Equilateral,
        fp: 1,
        cost_m: 0.0,
    }]);
    a.formation.members = vec![0, 1, 2];
    a.formation.open_round_for_test(7);
    a.own = Some(Pose::new(-0.312, -0.18, 0.0));
    // Robot 2 sees robot 0 where FP2 wants it (0.36 m to its left) but the FL 0.05 m off.
    let h = 0.36 * 3f64.sqrt() / 2.0;
    let seen = [
        Sighting {
            robot: 0,
            rel_m: DVec2::new(0.0, 0.36),
        },
        Sighting {
            robot: 1,
            rel_m: DVec2::new(h + 0.05, 0.18),
        },
    ];
    let b = a.make_bids(&scan(), &seen).unwrap();
    assert_eq!(b.entries()[0].fp, 2);
    // Mean of 0.0 (robot 0) and 0.05 (the FL).
    assert!((b.entries()[0].cost_m as f64 - 0.025).abs() < 1e-6);
    // With the FL beyond R_scan only robot 0 counts.
    let b = a.make_bids(&scan(), &seen[..1]).unwrap();
    assert!((b.entries()[0].cost_m as f64).abs() < 1e-6);
    // With neither in sight the robot cannot bid. In lockstep the round closes at the next
    // step whoever answered: it does not answer.
    assert_eq!(a.cfg.round_timeout_steps, 1);
    assert!(a.make_bids(&scan(), &[]).is_none());
    // In realtime the round waits for every answer: it answers with no bid. With none in
    // sight it can bid for nothing until one it sees has an FP: a pass naming those it sees.
    a.cfg.round_timeout_steps = 250;
    let b = a.make_bids(&scan(), &[]).unwrap();
    assert_eq!((b.count, b.epoch, b.round, b.robot), (0, 0, 0, 2));
    assert_eq!((b.pass_rounds, b.neighbours()), (14, &[][..]));
    let nobody = [Sighting {
        robot: 3,
        rel_m: DVec2::new(0.5, 0.0),
    }];
    let b = a.make_bids(&scan(), &nobody).unwrap();
    assert_eq!(
        (b.count, b.pass_rounds, b.neighbours()),
        (0, 14, &[3u16][..])
    );
    // While it holds, the robot sends nothing, even with its LLs in sight; once a robot it
    // named has an FP it answers again.
    a.passes.push(b);
    a.formation.close_round_for_test();
    a.formation.open_round_for_test(8);
    assert_eq!(a.formation.open_round().map(|r| r.round), Some(1));
    assert!(a.make_bids(&scan(), &seen).is_none(), "its pass stands");
    a.formation.current.robot_of_fp[2] = Some(3);
    assert_eq!(
        a.make_bids(&scan(), &nobody)
            .map(|b| (b.count, b.pass_rounds)),
        Some((0, 0)),
        "an answer for this round alone: robot 3, in sight, has an FP"
    );
    a.formation.current.robot_of_fp[2] = None;
    a.passes.clear();
    a.own = None;
    assert_eq!(
        a.make_bids(&scan(), &seen).map(|b| b.count),
        Some(0),
        "no pose yet"
    );
    a.cfg.round_timeout_steps = 1;
    assert!(a.make_bids(&scan(), &seen).is_none());
    // Robot 0 has its FP: it does not answer.
    let mut zero = Agent::new(AgentConfig::from_scenario(&s, 0));
    zero.formation = a.formation.clone();
    zero.own = Some(Pose::new(-0.312, 0.18, 0.0));
    assert!(zero.make_bids(&scan(), &seen).is_none());
}

#[test]
fn followers_keep_pace_once_assigned() {
    let s = scenario();
    let mut agents: Vec<Agent> = (0..3)
        .map(|i| Agent::new(AgentConfig::from_scenario(&s, i)))
        .collect();
    let markers: Vec<Option<Pose>> = s.robots.iter().map(|r| Some(r.pose())).collect();
    let (mut bids, mut flags) = (vec![], vec![]);
    let mut outs = vec![];
    for k in 0..6 {
        outs = step_all(&mut agents, k, &markers, &mut bids, &mut flags);
    }
    // The FL drives at the formation speed; followers at their FPs match it.
    assert!((outs[1].v_mps - 0.07).abs() < 1e-9, "FL {}", outs[1].v_mps);
    for i in [0, 2] {
        assert!(
            (outs[i].v_mps - 0.07).abs() < 0.01,
            "follower {i}: {}",
            outs[i].v_mps
        );
        assert!(outs[i].omega_radps.abs() < 0.05);
        assert!(outs[i].status.d_error_m < 0.002);
    }
}

fn garbage() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        -1e6f64..1e6,
        -2.0f64..2.0
    ]
}

#[test]
fn the_formation_is_held_only_by_the_current_fl_saying_so() {
    let flag = |robot: u16, bits: u32| Flags {
        step: 3,
        robot,
        bits,
        ..Flags::default()
    };
    let both = FLAG_LEADER | FLAG_HOLDING;
    assert!(hear(&[flag(0, 0), flag(2, both)], true, 0, Some(2)).held);
    // A failed FL's last flag, or a follower's bit without FLAG_LEADER, holds nothing.
    assert!(!hear(&[flag(0, both), flag(2, FLAG_LEADER)], true, 0, Some(2)).held);
    assert!(!hear(&[flag(2, FLAG_HOLDING)], true, 0, Some(2)).held);
    assert!(!hear(&[flag(2, both)], true, 0, None).held);
}

proptest! {
    /// Whatever arrives (NaN, infinities, wild values in markers, scans, flags and bids), the
    /// command is finite and within the wheel limits.
    #[test]
    fn commands_stay_finite_and_within_limits(
        xs in proptest::collection::vec((garbage(), garbage(), garbage()), 3),
        ranges in proptest::collection::vec(prop_oneof![Just(f32::NAN), Just(f32::INFINITY), 0.0f32..2.0], 360),
        heading in garbage(), speed in garbage(), cost in garbage(), steps in 1u64..8,
    ) {
        let s = scenario();
        let cfg = AgentConfig::from_scenario(&s, 0);
        let limit = cfg.max_wheel_speed_mps;
        let half_base = cfg.wheel_base_m / 2.0;
        let mut a = Agent::new(cfg);
        let markers: Vec<Option<Pose>> = xs.iter().map(|&(x, y, yaw)| Some(Pose { x, y, yaw })).collect();
        let scan = ScanView { angle_min_rad: -core::f64::consts::PI, angle_increment_rad: core::f64::consts::TAU / 360.0, ranges_m: &ranges };
        let mut bids = vec![];
        for r in 0..3u16 {
            let mut b = Bids { epoch: 0, round: 0, robot: r, ..Bids::default() };
            b.push(BidEntry { fp: 0, shape: 1, _pad: 0, cost_m: if r == 1 { cost as f32 } else { 9.0 } });
            bids.push(b);
        }
        let flags = vec![Flags { step: 0, robot: 1, bits: FLAG_LEADER, heading_rad: heading, speed_mps: speed, ..Flags::default() }];
        for k in 0..steps {
            let out = a.step(&Inputs { step: k, t_s: 0.0, scan, markers: &markers, bids: &bids, flags: &flags, departed: &[] });
            prop_assert!(out.v_mps.is_finite() && out.omega_radps.is_finite());
            let (l, r) = (out.v_mps - out.omega_radps * half_base, out.v_mps + out.omega_radps * half_base);
            prop_assert!(l.abs() <= limit + 1e-9 && r.abs() <= limit + 1e-9, "wheels {l} {r}");
        }
    }
}

/// `robots` robots in realtime, one at each FP of an equilateral lattice, in order.
fn realtime_lattice(robots: usize) -> Scenario {
    realtime_shape(ShapeKind::Equilateral, robots)
}

/// `robots` robots in realtime, one at each FP of shape `kind`, in order.
fn realtime_shape(kind: ShapeKind, robots: usize) -> Scenario {
    let shape = shared_types::shape::Shape::new(kind, robots, 0.36);
    let poses: String = shape
        .ideal_m
        .iter()
        .map(|p| format!("[[robots]]\npose = [{:.3}, {:.3}, 0.0]\n", p.x, p.y))
        .collect();
    let text = format!(
        "name = \"lattice\"\nmode = \"realtime\"\n[formation]\nshape = \"{}\"\n\
         destination = [5.0, 0.0]\n[leader]\nwaypoints = [[0.0, 0.0], [5.0, 0.0]]\n{poses}",
        kind.name()
    );
    parse(&text, &[]).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// In realtime agents run late and skip steps, and an answer reaches each agent after a
    /// delay of its own: every agent still resolves every round with the same answers, so
    /// all hold the same assignment, one robot to each FP.
    #[test]
    fn late_answers_and_skipped_steps_do_not_split_the_assignment(
        delays in proptest::collection::vec(0u64..10, 7 * 7 * 200),
        skips in proptest::collection::vec(proptest::bool::weighted(0.3), 7 * 200),
    ) {
        assign_late(&realtime_lattice(7), &delays, &skips, 1)?;
    }

    /// The same along a line of 10, where the robots beyond R_scan (1 m) of the front pass:
    /// a robot whose pass holds sends nothing, and the others close the round without it.
    #[test]
    fn passes_do_not_split_the_assignment(
        delays in proptest::collection::vec(0u64..10, 10 * 10 * 400),
        skips in proptest::collection::vec(proptest::bool::weighted(0.3), 10 * 400),
    ) {
        let sent = assign_late(&realtime_shape(ShapeKind::Line, 10), &delays, &skips, 1)?;
        // Round 1 (FP 1, after the FL's election) closed without the answers of the robots
        // out of the FL's sight: their passes, sent with their bids for the FL, stood in.
        let mut round_1: Vec<u16> = sent
            .iter()
            .filter(|b| (b.epoch, b.round) == (0, 1))
            .map(|b| b.robot)
            .collect();
        round_1.sort_unstable();
        round_1.dedup();
        prop_assert!(
            !round_1.is_empty() && round_1.len() < 9,
            "robots answering round 1: {round_1:?}"
        );
    }

    /// The same with the agents taking turns to close rounds (as beyond 128 robots in
    /// realtime): each resolves a round at a step of its own turn, with the same answers.
    #[test]
    fn rounds_closed_in_turns_do_not_split_the_assignment(
        delays in proptest::collection::vec(0u64..10, 10 * 10 * 400),
        skips in proptest::collection::vec(proptest::bool::weighted(0.3), 10 * 400),
        turns in 2u64..5,
    ) {
        assign_late(&realtime_shape(ShapeKind::Line, 10), &delays, &skips, turns)?;
    }
}

#[test]
fn beyond_128_robots_in_realtime_agents_take_turns_to_close_rounds() {
    let turns = |s: &Scenario, i| {
        let c = AgentConfig::from_scenario(s, i);
        (c.round_turns, c.round_turn)
    };
    assert_eq!(turns(&scenario(), 2), (1, 0), "lockstep");
    assert_eq!(turns(&realtime_lattice(128), 127), (1, 0));
    assert_eq!(turns(&realtime_lattice(129), 4), (3, 1));
    let s = realtime_lattice(256);
    assert_eq!(turns(&s, 0), (4, 0));
    assert_eq!(turns(&s, 255), (4, 3));
    // A quarter of the agents at each step.
    let at = |t| (0..256).filter(|&i| turns(&s, i).1 == t).count();
    assert!((0..4).all(|t| at(t) == 64));
}

/// Runs the agents of `s` in realtime, each answer reaching agent j `1 + delays[..]` steps
/// after it was sent, agent i skipping the steps `skips` says (as many steps as `skips` has
/// for each robot), agent i closing rounds at turn i % `turns`; checks that every agent then
/// holds the same complete assignment, one robot to each FP. Returns every answer sent.
fn assign_late(
    s: &Scenario,
    delays: &[u64],
    skips: &[bool],
    turns: u64,
) -> Result<Vec<Bids>, TestCaseError> {
    let n = s.robots.len();
    let steps = skips.len() / n;
    let mut agents: Vec<Agent> = (0..n)
        .map(|i| {
            let mut c = AgentConfig::from_scenario(s, i);
            (c.round_turns, c.round_turn) = (turns, i as u64 % turns);
            Agent::new(c)
        })
        .collect();
    let markers: Vec<Option<Pose>> = s.robots.iter().map(|r| Some(r.pose())).collect();
    // Everything sent: (step it arrives at agent i, for i), the message.
    let mut sent: Vec<(Vec<u64>, Bids)> = vec![];
    let mut flags: Vec<Flags> = vec![];
    for k in 0..steps as u64 {
        let mut out_flags = vec![];
        for (i, a) in agents.iter_mut().enumerate() {
            if skips[i * steps + k as usize] {
                continue;
            }
            let heard: Vec<Bids> = sent
                .iter()
                .filter(|(at, _)| at[i] <= k)
                .map(|(_, b)| *b)
                .collect();
            let out = a.step(&Inputs {
                step: k,
                t_s: k as f64 * 0.02,
                scan: scan(),
                markers: &markers,
                bids: &heard,
                flags: &flags,
                departed: &[],
            });
            if let Some(b) = out.bids {
                let at = (0..n)
                    .map(|j| k + 1 + delays[((i * n + j) * steps) + k as usize])
                    .collect();
                sent.push((at, b));
            }
            out_flags.push(out.flags);
        }
        flags.extend(out_flags);
    }
    let first = agents[0].assignment().clone();
    prop_assert_eq!(first.phase, Phase::Done);
    for a in &agents {
        prop_assert_eq!(a.assignment(), &first);
    }
    let mut robots: Vec<usize> = first.robot_of_fp.iter().flatten().copied().collect();
    robots.sort_unstable();
    prop_assert_eq!(robots, (0..n).collect::<Vec<_>>());
    Ok(sent.into_iter().map(|(_, b)| b).collect())
}

#[test]
fn no_obstacle_is_flagged_before_the_first_camera_frame() {
    let s = scenario();
    let mut ranges = [f32::INFINITY; 360];
    ranges[180] = 0.3; // something 0.3 m ahead
    let scan = ScanView {
        angle_min_rad: -core::f64::consts::PI,
        angle_increment_rad: core::f64::consts::TAU / 360.0,
        ranges_m: &ranges,
    };
    let step = |a: &mut Agent, k: u64, markers: &[Option<Pose>]| {
        let inputs = Inputs {
            step: k,
            t_s: k as f64 * 0.02,
            scan,
            markers,
            bids: &[],
            flags: &[],
            departed: &[],
        };
        a.step(&inputs).flags.bits & (FLAG_OBSTACLE_IN_SCAN | FLAG_OBSTACLE_IN_AVOID)
    };
    let mut a = Agent::new(AgentConfig::from_scenario(&s, 1));
    assert_eq!(
        step(&mut a, 0, &[]),
        0,
        "no frame: robots and obstacles look alike"
    );
    // Its own marker, and nobody where the return is: an obstacle.
    let markers: Vec<Option<Pose>> = s.robots.iter().map(|r| Some(r.pose())).collect();
    assert_ne!(step(&mut a, 1, &markers) & FLAG_OBSTACLE_IN_SCAN, 0);
}

/// Robot 2 of three goes silent once they are assigned; the step at which robot 0 first asks
/// for a rebuild from robot 2's FP, with `departed` as given from `gone_at` on, if it does
/// within `steps`.
fn rebuild_asked_at(s: &Scenario, gone_at: Option<u64>, steps: u64) -> Option<u64> {
    let mut agents: Vec<Agent> = (0..3)
        .map(|i| Agent::new(AgentConfig::from_scenario(s, i)))
        .collect();
    let markers: Vec<Option<Pose>> = s.robots.iter().map(|r| Some(r.pose())).collect();
    let (mut bids, mut flags) = (vec![], vec![]);
    for k in 0..6 {
        step_all(&mut agents, k, &markers, &mut bids, &mut flags);
    }
    assert_eq!(agents[0].assignment().phase, Phase::Done);
    let alive = &mut agents[..2];
    for k in 6..6 + steps {
        let departed: &[usize] = if gone_at.is_some_and(|g| k >= g) {
            &[2]
        } else {
            &[]
        };
        let outs = step_all_with(alive, k, &markers, &mut bids, &mut flags, departed);
        if s.mode == Mode::Realtime {
            // Past the heartbeat robot 2 is a suspect, for the adapter to look for.
            let expected = if k > 5 + 40 && k <= 5 + 250 {
                vec![2]
            } else {
                vec![]
            };
            assert_eq!(alive[0].suspects(k), expected, "step {k}");
        }
        if outs[0].flags.bits & FLAG_REBUILD != 0 {
            assert_eq!(outs[0].flags.rebuild_robot, 2);
            return Some(k);
        }
    }
    None
}

#[test]
fn in_realtime_a_silent_member_has_failed_once_its_agent_is_gone_or_after_the_deadline() {
    let realtime = parse(SCENARIO, &["mode=realtime".into()]).unwrap();
    let cfg = AgentConfig::from_scenario(&realtime, 0);
    assert_eq!(
        (cfg.heartbeat_loss_steps, cfg.silence_limit_steps),
        (40, 250)
    );
    // Robot 2 last heard at step 5: silent past the heartbeat (40 steps) from step 46.
    // Its agent known gone at step 20: taken for failed at the heartbeat.
    assert_eq!(rebuild_asked_at(&realtime, Some(20), 300), Some(46));
    // Known gone only later: at once.
    assert_eq!(rebuild_asked_at(&realtime, Some(100), 300), Some(100));
    // Never known gone (a live agent the machine holds back, or a hung one): at the deadline,
    // 5 s, when world-sim stops its robot.
    assert_eq!(rebuild_asked_at(&realtime, None, 300), Some(256));
    // Lockstep: the silence alone, 25 steps; `departed` is not read.
    let lockstep = scenario();
    assert_eq!(
        AgentConfig::from_scenario(&lockstep, 0).silence_limit_steps,
        25
    );
    assert_eq!(rebuild_asked_at(&lockstep, None, 100), Some(31));
}

#[test]
fn passes_sent_in_one_round_end_over_eight_rounds() {
    // Robots 0 to 7 stand 12 to 19 rounds, and so on for every eight robots.
    let rounds: Vec<u16> = (0..8).map(pass_rounds).collect();
    assert_eq!(rounds, [12, 13, 14, 15, 16, 17, 18, 19]);
    assert_eq!((pass_rounds(8), pass_rounds(255)), (12, 19));
}

#[test]
fn every_robot_is_heard_again_within_the_heartbeat() {
    // A robot's flags come every `flag_turns` steps and are heard a step later at the latest
    // in lockstep: a heartbeat shorter than that takes every robot for failed in turn.
    for n in [3, 64, 65, 128, 256] {
        for mode in [Mode::Lockstep, Mode::Realtime] {
            let mut s = realtime_lattice(n);
            s.mode = mode;
            let heartbeat = AgentConfig::from_scenario(&s, 0).heartbeat_loss_steps;
            let turns = Run::new("t", s.capacity()).flag_turns() as u64;
            assert!(
                turns < heartbeat,
                "{n} robots, {mode:?}: flags every {turns} steps, heartbeat {heartbeat}"
            );
        }
    }
    // 256 robots in lockstep: flags every 32 steps, the heartbeat 34 (0.68 s), not 25.
    let mut s = realtime_lattice(256);
    s.mode = Mode::Lockstep;
    assert_eq!(AgentConfig::from_scenario(&s, 0).heartbeat_loss_steps, 34);
    assert_eq!(
        AgentConfig::from_scenario(&scenario(), 0).heartbeat_loss_steps,
        25
    );
}

#[test]
fn a_missing_marker_is_held_for_a_few_steps_and_a_failed_robots_never() {
    let s = scenario();
    let mut a = Agent::new(AgentConfig::from_scenario(&s, 1));
    let p = |x: f64| Some(Pose::new(x, 0.0, 0.0));
    a.remember_markers(10, &[p(1.0), p(2.0), p(3.0)]);
    assert_eq!(a.markers(), &[p(1.0), p(2.0), p(3.0)]);
    // Robot 0's marker missing from step 11 on: held at its step-10 pose until 10 + 5.
    for k in 11..=15 {
        a.remember_markers(k, &[None, p(2.0 + k as f64), p(3.0)]);
        assert_eq!(a.markers()[0], p(1.0), "step {k}");
        assert_eq!(a.markers()[1], p(2.0 + k as f64), "step {k}");
    }
    a.remember_markers(16, &[None, p(2.0), p(3.0)]);
    assert_eq!(a.markers()[0], None, "beyond the hold");
    // Seen again: back at once.
    a.remember_markers(17, &[p(0.5), p(2.0), p(3.0)]);
    assert_eq!(a.markers()[0], p(0.5));
    // A frame of fewer robots is this step's (two), and robot 2's marker is kept for a
    // later one within the hold.
    a.remember_markers(18, &[p(0.5), p(2.0)]);
    assert_eq!(a.markers(), &[p(0.5), p(2.0)]);
    a.remember_markers(19, &[p(0.5), p(2.0), None]);
    assert_eq!(a.markers()[2], p(3.0));
    // A failed robot is left out, seen or not.
    a.formation.failed.push(2);
    a.remember_markers(20, &[p(0.5), p(2.0), p(3.0)]);
    assert_eq!(a.markers(), &[p(0.5), p(2.0), None]);
    a.remember_markers(21, &[p(0.5), p(2.0), None]);
    assert_eq!(a.markers(), &[p(0.5), p(2.0), None]);
}
