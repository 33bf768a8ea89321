//! One agent step and one assignment round (`cargo bench -p robot-agent`).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use robot_agent::agent::{Agent, Inputs};
use robot_agent::assignment::{Assignment, Bid};
use robot_agent::config::AgentConfig;
use robot_agent::perception::ScanView;
use shared_types::geometry::Pose;
use shared_types::msg::agent_to_agent::{Bids, Flags};
use shared_types::scenario::{open_field, parse, BUILTIN_FUNNEL};
use shared_types::shape::ShapeKind;

/// The inputs of step `k`.
fn inputs<'a>(
    k: u64,
    scan: ScanView<'a>,
    markers: &'a [Option<Pose>],
    bids: &'a [Bids],
    flags: &'a [Flags],
) -> Inputs<'a> {
    Inputs {
        step: k,
        t_s: k as f64 * 0.02,
        scan,
        markers,
        bids,
        flags,
        departed: &[],
    }
}

/// A follower's step in the open part of the funnel: a wall 0.3 m to its left, its two
/// companions in sight, their flags heard, after the formation has been assigned.
fn agent_step(c: &mut Criterion) {
    let s = parse(BUILTIN_FUNNEL, &[]).unwrap();
    let poses: Vec<Pose> = s.robots.iter().map(|r| r.pose()).collect();
    let markers: Vec<Option<Pose>> = poses.iter().copied().map(Some).collect();
    let mut ranges = [f32::INFINITY; 360];
    for r in ranges.iter_mut().skip(240).take(60) {
        *r = 0.3;
    }
    let scan = ScanView {
        angle_min_rad: -core::f64::consts::PI,
        angle_increment_rad: core::f64::consts::TAU / 360.0,
        ranges_m: &ranges,
    };
    let mut agents: Vec<Agent> = (0..3)
        .map(|i| Agent::new(AgentConfig::from_scenario(&s, i)))
        .collect();
    // Let the three elect and assign, as in a run.
    let mut bids = vec![];
    let mut flags: Vec<Flags> = vec![];
    for k in 0..20u64 {
        let mut out_bids = vec![];
        let mut out_flags = vec![];
        for a in agents.iter_mut() {
            let o = a.step(&inputs(k, scan, &markers, &bids, &flags));
            out_bids.extend(o.bids);
            out_flags.push(o.flags);
        }
        bids = out_bids;
        flags = out_flags;
    }
    let mut a = agents[1].clone();
    assert!(
        a.assignment().fp_of(1).is_some(),
        "the bench steps an assigned follower"
    );
    let mut k = 20u64;
    c.bench_function("agent step: follower, 3 robots, a wall", |b| {
        b.iter(|| {
            k += 1;
            let o = a.step(&inputs(k, scan, &markers, &bids, &flags));
            black_box(o.v_mps);
        })
    });
}

/// What a robot at `me` of `poses` scans: the beams towards each other robot within 1 m cut at
/// its disc (0.06 m), nothing else in view. Occlusion is left out: the step's cost is its
/// objects and sightings, not the exact ranges.
fn lattice_scan(me: usize, poses: &[Pose]) -> [f32; 360] {
    let mut ranges = [f32::INFINITY; 360];
    let inc = core::f64::consts::TAU / 360.0;
    let own = poses[me];
    for (j, p) in poses.iter().enumerate() {
        let rel = own.to_body(p.p() - own.p());
        let d = rel.length();
        if j == me || d > 1.0 {
            continue;
        }
        let (bearing, half) = (rel.y.atan2(rel.x), (0.06 / d).min(1.0).asin());
        let first = ((bearing - half + core::f64::consts::PI) / inc).ceil() as i64;
        let last = ((bearing + half + core::f64::consts::PI) / inc).floor() as i64;
        for i in first..=last {
            let r = &mut ranges[i.rem_euclid(360) as usize];
            *r = r.min((d - 0.06) as f32);
        }
    }
    ranges
}

/// `n` robots at the FPs of an equilateral lattice in open field (`mode`: "lockstep" or
/// "realtime"): their agents, the camera's markers and each robot's scan.
struct Lattice {
    agents: Vec<Agent>,
    markers: Vec<Option<Pose>>,
    scans: Vec<[f32; 360]>,
}

impl Lattice {
    fn new(n: usize, mode: &str) -> Self {
        let s = parse(&open_field(n, 10.0, 0.02, mode), &[]).unwrap();
        let poses: Vec<Pose> = s.robots.iter().map(|r| r.pose()).collect();
        Self {
            agents: (0..n)
                .map(|i| Agent::new(AgentConfig::from_scenario(&s, i)))
                .collect(),
            markers: poses.iter().copied().map(Some).collect(),
            scans: (0..n).map(|i| lattice_scan(i, &poses)).collect(),
        }
    }

    fn view(&self, i: usize) -> ScanView<'_> {
        ScanView {
            angle_min_rad: -core::f64::consts::PI,
            angle_increment_rad: core::f64::consts::TAU / 360.0,
            ranges_m: &self.scans[i],
        }
    }
}

/// A follower's step in the middle of a 256-robot lattice (robot 200), once the formation is
/// assigned: 256 markers, 256 robots' flags, a dozen robots in sight. At this size an agent
/// step is mostly its loops over the other robots.
fn agent_step_256(c: &mut Criterion) {
    let n = 256;
    let l = Lattice::new(n, "lockstep");
    let (markers, view) = (&l.markers, |i| l.view(i));
    let mut agents = l.agents.clone();
    // The election and every round, each agent hearing every flag and bid of the step before.
    let (mut bids, mut flags) = (vec![], vec![]);
    let mut k = 0u64;
    let assigned = |a: &Agent| a.assignment().open_fps().is_empty() && !a.formation().round_open();
    while k < 300 && !agents.iter().all(assigned) {
        let mut out_bids = vec![];
        let mut out_flags = vec![];
        for (i, a) in agents.iter_mut().enumerate() {
            let o = a.step(&inputs(k, view(i), markers, &bids, &flags));
            out_bids.extend(o.bids);
            out_flags.push(o.flags);
        }
        (bids, flags) = (out_bids, out_flags);
        k += 1;
    }
    let mut a = agents[200].clone();
    assert!(
        a.assignment().fp_of(200).is_some() && agents.iter().all(assigned),
        "the bench steps an assigned follower of an assigned formation"
    );
    let scan = view(200);
    c.bench_function("agent step: follower, 256 robots in a lattice", |b| {
        b.iter(|| {
            k += 1;
            // Every robot heard from in the step before, as in a run (a few ns a flag).
            flags.iter_mut().for_each(|f| f.step = k - 1);
            let o = a.step(&inputs(k, scan, markers, &[], &flags));
            black_box(o.v_mps);
        })
    });
    // In a run the other 255 agents step between two steps of this one and take the CPU's
    // caches: before each step here, a walk through more memory than the L2 holds (8 MiB).
    let mut other = vec![0u64; 1 << 20];
    c.bench_function(
        "agent step: follower, 256 robots in a lattice, caches cold",
        |b| {
            b.iter_batched_ref(
                || {
                    k += 1;
                    flags.iter_mut().for_each(|f| f.step = k - 1);
                    let heard = flags.clone();
                    other.iter_mut().step_by(8).for_each(|x| *x += 1);
                    (k, heard)
                },
                |(k, flags)| black_box(a.step(&inputs(*k, scan, markers, &[], flags)).v_mps),
                criterion::BatchSize::PerIteration,
            )
        },
    );
    black_box(&other);
}

/// The realtime election of a 256-robot lattice, every agent's steps until all are assigned
/// (48 steps, the passes included): each agent hears every answer sent in the steps before and
/// keeps those of rounds it has not closed, as the adapter does. The agents' side of the
/// election; what iceoryx2 costs to carry the answers is not in it.
fn election_256(c: &mut Criterion) {
    let n = 256;
    let l = Lattice::new(n, "realtime");
    let (markers, view, agents) = (&l.markers, |i| l.view(i), &l.agents);
    let assigned = |a: &Agent| a.assignment().open_fps().is_empty() && !a.formation().round_open();
    let elect = |mut agents: Vec<Agent>| {
        let mut kept: Vec<Vec<Bids>> = vec![vec![]; n];
        let mut flags: Vec<Flags> = vec![];
        let mut k = 0u64;
        while k < 300 && !agents.iter().all(assigned) {
            let (mut sent, mut out_flags) = (vec![], vec![]);
            for (i, a) in agents.iter_mut().enumerate() {
                let o = a.step(&inputs(k, view(i), markers, &kept[i], &flags));
                sent.extend(o.bids);
                out_flags.push(o.flags);
            }
            for (a, bids) in agents.iter().zip(kept.iter_mut()) {
                let from = a.formation().round_id();
                bids.retain(|b| from.may_be_answered_by(b));
                bids.extend_from_slice(&sent);
            }
            flags = out_flags;
            k += 1;
        }
        (k, agents)
    };
    let (steps, done) = elect(agents.clone());
    assert!(
        done.iter().all(assigned) && done.iter().all(|a| a.assignment() == done[0].assignment()),
        "the election ends, every agent with the same assignment ({steps} steps)"
    );
    let mut group = c.benchmark_group("election");
    group.sample_size(10);
    group.bench_function(
        "256 robots in a lattice, realtime, every agent's steps",
        |b| {
            b.iter_batched(
                || agents.clone(),
                |a| black_box(elect(a).0),
                criterion::BatchSize::LargeInput,
            )
        },
    );
    group.finish();
}

/// Assigning 64 robots to an equilateral lattice: the election, then rounds until done.
fn assignment(c: &mut Criterion) {
    let n = 64;
    c.bench_function("assignment: 64 robots, every round", |b| {
        b.iter(|| {
            let mut a = Assignment::new(ShapeKind::Equilateral, 0.36);
            let fl: Vec<Bid> = (0..n)
                .map(|r| Bid {
                    robot: r,
                    shape: ShapeKind::Equilateral,
                    fp: 0,
                    cost_m: r as f64,
                })
                .collect();
            a.resolve(&fl);
            while !a.open_fps().is_empty() {
                let open = a.open_fps();
                let bids: Vec<Bid> = (0..n)
                    .filter(|&r| a.fp_of(r).is_none())
                    .flat_map(|r| {
                        open.iter().map(move |&fp| Bid {
                            robot: r,
                            shape: ShapeKind::Equilateral,
                            fp,
                            cost_m: ((r * 7 + fp * 13) % 29) as f64 * 0.01,
                        })
                    })
                    .collect();
                a.resolve(&bids);
            }
            black_box(a.total_cost_m());
        })
    });
}

criterion_group!(
    benches,
    agent_step,
    agent_step_256,
    election_256,
    assignment
);
criterion_main!(benches);
