//! What the launcher measures, from `world/truth` and the agents' status only. Pure: steps
//! come in as arguments, in order.

use glam::DVec2;
use serde_json::{json, Map, Value};
use shared_types::geometry::{Obstacles, Pose};
use shared_types::msg::agent_to_launcher::{Status, MODE_ESCAPING, MODE_WALL_FOLLOWING, NONE};
use shared_types::msg::world_to_observers::{
    RobotTruth, CONTACT_OBSTACLE, CONTACT_ROBOT, SLOT_ACTIVE, SLOT_EMPTY, SLOT_STOPPED,
};
use shared_types::scenario::Scenario;
use shared_types::shape::{fp_from_lls, ShapeKind};

/// A follower within this of its FP is in place, m (the contract's 0.05 m).
pub const IN_PLACE_M: f64 = 0.05;
/// The FL within this of the destination has reached it, m.
pub const ARRIVED_M: f64 = 0.05;
/// The formation has settled when it has been in place this long after the FL arrived, s.
const SETTLE_S: f64 = 1.0;
/// The run ends this long after the FL arrived even if the formation never settles, s.
const SETTLE_LIMIT_S: f64 = 20.0;
/// A robot out of a mode for less than this and back in is the same episode, s.
const EPISODE_GAP_S: f64 = 1.0;
/// Positions are kept for the trajectory every this many steps.
pub const TRACE_EVERY: u64 = 5;

/// One event of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub t_s: f64,
    pub kind: &'static str,
    /// What it concerns (robot, fp, ...).
    pub detail: Map<String, Value>,
}

fn event(t_s: f64, kind: &'static str, detail: Value) -> Event {
    let detail = match detail {
        Value::Object(m) => m,
        _ => Map::new(),
    };
    Event { t_s, kind, detail }
}

/// The formation at one moment.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub t_s: f64,
    /// Every robot's position, m.
    pub positions: Vec<DVec2>,
    /// (follower, LL) links, by robot.
    pub links: Vec<(usize, usize)>,
}

/// Running measurements of one run.
#[derive(Clone, Debug)]
pub struct Metrics {
    dt_s: f64,
    radius_m: f64,
    destination: DVec2,
    start_shape: ShapeKind,
    obstacles: Obstacles,
    pub steps: u64,
    pub sim_time_s: f64,
    pub collisions: u64,
    /// Realtime: agents' commands that missed their step's deadline, and steps world-sim
    /// itself sent late (world-sim's counts).
    pub missed_commands: u64,
    pub late_steps: u64,
    /// Realtime: `missed_commands` when every robot first had its FP (the election's).
    pub missed_commands_at_assignment: Option<u64>,
    /// Realtime: simulated time behind the wall clock at the end, s (world-sim's figure).
    pub behind_wall_clock_s: f64,
    pub events: Vec<Event>,
    dev_sum: f64,
    dev_count: u64,
    pub max_fp_deviation_m: Option<f64>,
    pub min_robot_distance_m: Option<f64>,
    pub min_obstacle_clearance_m: Option<f64>,
    pub first_assigned_s: Option<f64>,
    pub arrived_s: Option<f64>,
    settled_since_s: Option<f64>,
    pub settled: bool,
    last_obstacle_seen_s: Option<f64>,
    pub regeneration_time_s: Option<f64>,
    pub broken: bool,
    lost: Vec<bool>,
    /// Robots lost (no LL in sight) at the last step.
    pub lost_now: usize,
    /// Active robots without a FP at the last step.
    pub unassigned_now: usize,
    /// Robots world-sim has stopped (their agents went silent).
    stopped: Vec<bool>,
    last_assignment: Vec<(u16, u16, u8)>,
    /// When each robot was last wall following and escaping, s (for one event per episode).
    in_mode_s: Vec<[Option<f64>; 2]>,
    shape_now: Option<u8>,
    rebuilds_seen: u8,
    /// Failures not yet recovered from: (index of the robot_failed event, time of the
    /// failure, rebuilds seen by then).
    recovering: Vec<(usize, f64, u8)>,
    shrinking: bool,
    pub fl: Option<usize>,
    /// Every robot's positions every few steps, m, from step `trace_from_step` of each on (a
    /// robot added during the run starts late).
    pub traces: Vec<Vec<DVec2>>,
    pub trace_from_step: Vec<u64>,
    /// The formation at regular moments.
    pub snapshots: Vec<Snapshot>,
    snapshot_every_steps: u64,
    /// Mean FP deviation over the followers at the last step, m (for the progress line).
    pub mean_now_m: f64,
    /// (t_s, mean, max FP deviation over the followers, m) every few steps.
    pub series: Vec<(f64, f64, f64)>,
}

impl Metrics {
    pub fn new(s: &Scenario) -> Self {
        let snapshot_every_steps = ((10.0 / s.dt_s).round() as u64).max(1);
        Self {
            dt_s: s.dt_s,
            radius_m: s.robot.radius_m(),
            destination: s.destination(),
            start_shape: s.formation.shape,
            obstacles: s.obstacles(),
            steps: 0,
            sim_time_s: 0.0,
            collisions: 0,
            missed_commands: 0,
            late_steps: 0,
            missed_commands_at_assignment: None,
            behind_wall_clock_s: 0.0,
            events: vec![],
            dev_sum: 0.0,
            dev_count: 0,
            max_fp_deviation_m: None,
            min_robot_distance_m: None,
            min_obstacle_clearance_m: None,
            first_assigned_s: None,
            arrived_s: None,
            settled_since_s: None,
            settled: false,
            last_obstacle_seen_s: None,
            regeneration_time_s: None,
            broken: false,
            lost: vec![],
            lost_now: 0,
            unassigned_now: 0,
            stopped: vec![],
            last_assignment: vec![],
            in_mode_s: vec![],
            shape_now: None,
            rebuilds_seen: 0,
            recovering: vec![],
            shrinking: false,
            fl: None,
            traces: vec![],
            trace_from_step: vec![],
            snapshots: vec![],
            snapshot_every_steps,
            mean_now_m: 0.0,
            series: vec![],
        }
    }

    /// Robot `robot` failed at `t_s` (its agent was killed, or stopped answering): the event,
    /// once. Its `recovery_s` is filled in once the formation has rebuilt and every follower is
    /// back within [`IN_PLACE_M`] of its FP: the time from the failure, s (null until then).
    pub fn record_failure(&mut self, robot: usize, t_s: f64, cause: &str) {
        if self.stopped.len() <= robot {
            self.stopped.resize(robot + 1, false);
        }
        if !self.stopped[robot] {
            self.stopped[robot] = true;
            self.recovering
                .push((self.events.len(), t_s, self.rebuilds_seen));
            self.events.push(event(
                t_s,
                "robot_failed",
                json!({"robot": robot, "cause": cause, "recovery_s": null}),
            ));
        }
    }

    /// Robot `robot` was added at `t_s` at `pose`: the event.
    pub fn record_added(&mut self, robot: usize, t_s: f64, pose: Pose) {
        self.events.push(event(
            t_s,
            "robot_added",
            json!({"robot": robot, "pose": [pose.x, pose.y, pose.yaw]}),
        ));
    }

    /// Fills in the recovery time of the failures that the formation has rebuilt after and
    /// is back in place from.
    fn note_recoveries(&mut self, t_s: f64, in_place: bool) {
        if !in_place {
            return;
        }
        let rebuilds = self.rebuilds_seen;
        let events = &mut self.events;
        self.recovering.retain(|&(k, failed_s, seen)| {
            let done = rebuilds > seen;
            if done {
                events[k].detail.insert(
                    "recovery_s".into(),
                    json!(((t_s - failed_s) * 1e6).round() / 1e6),
                );
            }
            !done
        });
    }

    /// Mean FP deviation over followers and steps since the first assignment, m.
    pub fn mean_fp_deviation_m(&self) -> Option<f64> {
        (self.dev_count > 0).then(|| self.dev_sum / self.dev_count as f64)
    }

    /// Whether the run is over: the FL arrived and the formation settled (or had long enough).
    pub fn finished(&self) -> bool {
        self.settled
            || self
                .arrived_s
                .is_some_and(|a| self.sim_time_s - a >= SETTLE_LIMIT_S)
    }

    /// The FL reached the destination and no follower is lost.
    pub fn completed(&self) -> bool {
        self.arrived_s.is_some() && self.lost_now == 0 && self.unassigned_now == 0
    }

    /// Why the run is over, if it is: "settled", or "settle_timeout" when the FL arrived but
    /// the formation did not settle within the limit.
    pub fn end_reason(&self) -> Option<&'static str> {
        if self.settled {
            Some("settled")
        } else if self.finished() {
            Some("settle_timeout")
        } else {
            None
        }
    }

    /// Takes step `step`: the true state at the step (with world-sim's count of contacts so
    /// far) and each agent's status for it.
    pub fn observe(
        &mut self,
        step: u64,
        t_s: f64,
        robots: &[RobotTruth],
        contacts_total: u64,
        statuses: &[Option<Status>],
    ) {
        self.steps = step + 1;
        self.collisions = contacts_total;
        self.sim_time_s = t_s;
        let n = robots.len();
        if self.traces.len() < n {
            self.traces.resize(n, vec![]);
            self.trace_from_step.resize(n, 0);
            self.lost.resize(n, false);
            self.stopped.resize(n.max(self.stopped.len()), false);
            self.in_mode_s.resize(n, [None; 2]);
        }
        let pos: Vec<DVec2> = robots.iter().map(|r| DVec2::new(r.x_m, r.y_m)).collect();
        let present = |i: usize| robots[i].slot != SLOT_EMPTY;

        // Contacts, distances, clearances.
        for (i, r) in robots.iter().enumerate().filter(|(i, _)| present(*i)) {
            if r.new_contact & CONTACT_OBSTACLE != 0 {
                self.events.push(event(
                    t_s,
                    "collision",
                    json!({"robot": i, "with": "obstacle"}),
                ));
            }
            if r.new_contact & CONTACT_ROBOT != 0 {
                // Both robots of a pair say so; the event names the pair once.
                let touching = |j: usize| {
                    j != i && present(j) && pos[i].distance(pos[j]) <= 2.0 * self.radius_m + 1e-5
                };
                let other =
                    (0..n).find(|&j| touching(j) && robots[j].new_contact & CONTACT_ROBOT != 0);
                if other.is_none_or(|j| j > i) {
                    self.events.push(event(
                        t_s,
                        "collision",
                        json!({"robot": i, "with": "robot", "other": other}),
                    ));
                }
            }
            for j in 0..i {
                if present(j) {
                    let d = pos[i].distance(pos[j]);
                    self.min_robot_distance_m =
                        Some(self.min_robot_distance_m.map_or(d, |m| m.min(d)));
                }
            }
            let centre = self.obstacles.distance(pos[i]);
            if centre.is_finite() {
                // Contacts are resolved to exactly the radius; keep round-off out of the report.
                let c = centre - self.radius_m;
                let c = if c > -1e-9 { c.max(0.0) } else { c };
                self.min_obstacle_clearance_m =
                    Some(self.min_obstacle_clearance_m.map_or(c, |m| m.min(c)));
            }
            if step.is_multiple_of(TRACE_EVERY) {
                if self.traces[i].is_empty() {
                    self.trace_from_step[i] = step;
                }
                self.traces[i].push(pos[i]);
            }
        }

        // The assignment as the agents report it.
        let status_of = |i: usize| {
            statuses
                .get(i)
                .copied()
                .flatten()
                .filter(|_| robots[i].slot == SLOT_ACTIVE)
        };
        let active: Vec<usize> = (0..n).filter(|&i| robots[i].slot == SLOT_ACTIVE).collect();
        let all_assigned = !active.is_empty()
            && active
                .iter()
                .all(|&i| status_of(i).is_some_and(|s| s.fp != NONE));
        let fl = active
            .iter()
            .copied()
            .find(|&i| status_of(i).is_some_and(|s| s.fp == 0));
        self.fl = fl.or(self.fl);
        if all_assigned {
            let now: Vec<(u16, u16, u8)> = active
                .iter()
                .filter_map(|&i| status_of(i).map(|s| (i as u16, s.fp, s.shape)))
                .collect();
            if now != self.last_assignment {
                let fps: Map<String, Value> = now
                    .iter()
                    .map(|(r, fp, _)| (r.to_string(), json!(fp)))
                    .collect();
                self.events
                    .push(event(t_s, "assigned", json!({"fp_of_robot": fps})));
                self.last_assignment = now;
            }
            self.first_assigned_s.get_or_insert(t_s);
            self.missed_commands_at_assignment
                .get_or_insert(self.missed_commands);
        }

        self.mechanism_events(t_s, &active, &status_of);

        // FP deviation: each follower's true distance from the FP its constraints and its LLs'
        // true poses define, the formation heading being the FL's true heading.
        let heading = fl.map(|f| robots[f].yaw_rad);
        let mut all_in_place = true;
        let mut start_shape_full = true;
        let mut step_sum = 0.0;
        let mut step_max: f64 = 0.0;
        let mut step_n = 0;
        for &i in &active {
            let Some(s) = status_of(i) else { continue };
            if s.lost != 0 && !self.lost[i] {
                self.broken = true;
                self.events
                    .push(event(t_s, "broken", json!({"robot": i, "fp": s.fp})));
            }
            self.lost[i] = s.lost != 0;
            if s.fp == NONE || s.fp == 0 {
                continue;
            }
            let (Some(heading), true) = (heading, self.first_assigned_s.is_some()) else {
                continue;
            };
            let k = (s.ll_count as usize).min(2);
            let lls: Vec<DVec2> = s.lls[..k]
                .iter()
                .filter(|&&l| (l as usize) < n)
                .map(|&l| pos[l as usize])
                .collect();
            let offsets: Vec<DVec2> = s.offsets_m[..k]
                .iter()
                .map(|o| DVec2::new(o[0], o[1]))
                .collect();
            let Some(fp) = fp_from_lls(&lls, &offsets, heading, 1.0) else {
                continue;
            };
            let dev = pos[i].distance(fp);
            self.dev_sum += dev;
            self.dev_count += 1;
            step_sum += dev;
            step_max = step_max.max(dev);
            step_n += 1;
            self.max_fp_deviation_m = Some(self.max_fp_deviation_m.map_or(dev, |m| m.max(dev)));
            all_in_place &= dev <= IN_PLACE_M;
            let full_start_shape = s.shape == self.start_shape.code() && s.scale >= 0.999;
            start_shape_full &= full_start_shape;
        }
        self.lost_now = active.iter().filter(|&&i| self.lost[i]).count();
        self.unassigned_now = active
            .iter()
            .filter(|&&i| status_of(i).is_none_or(|s| s.fp == NONE))
            .count();
        for (i, r) in robots.iter().enumerate() {
            if r.slot == SLOT_STOPPED && !self.stopped[i] {
                self.record_failure(i, t_s, "its agent stopped answering");
            }
        }
        self.mean_now_m = if step_n > 0 {
            step_sum / step_n as f64
        } else {
            0.0
        };
        if step.is_multiple_of(TRACE_EVERY) && step_n > 0 {
            self.series.push((t_s, self.mean_now_m, step_max));
        }
        // In place: every follower within 0.05 m of its FP; regenerated: that, in the starting
        // shape at full scale.
        let in_place = all_assigned && all_in_place;
        let regenerated = in_place && start_shape_full;
        self.note_recoveries(t_s, in_place);

        if let Some(seen) = self.last_obstacle_seen_s {
            if regenerated && t_s > seen && self.regeneration_time_s.is_none() {
                self.regeneration_time_s = Some(t_s - seen);
            }
            if seen == t_s {
                self.regeneration_time_s = None;
            }
        }

        if let Some(f) = fl {
            if self.arrived_s.is_none() && pos[f].distance(self.destination) <= ARRIVED_M {
                self.arrived_s = Some(t_s);
            }
        }
        // Clear of obstacles the formation has settled once it has its starting shape back;
        // among obstacles (it cannot), once every follower is in place.
        let clear = self.last_obstacle_seen_s != Some(t_s);
        let settled_now = if clear { regenerated } else { in_place };
        if self.arrived_s.is_some() && settled_now {
            let since = *self.settled_since_s.get_or_insert(t_s);
            if t_s - since >= SETTLE_S - 1e-9 {
                self.settled = true;
            }
        } else {
            self.settled_since_s = None;
        }

        if step.is_multiple_of(self.snapshot_every_steps) && all_assigned {
            let links = active
                .iter()
                .filter_map(|&i| status_of(i).map(|s| (i, s)))
                .flat_map(|(i, s)| {
                    s.lls[..(s.ll_count as usize).min(2)]
                        .iter()
                        .map(move |&l| (i, l as usize))
                        .collect::<Vec<_>>()
                })
                .collect();
            self.snapshots.push(Snapshot {
                t_s,
                positions: pos.clone(),
                links,
            });
        }
    }

    /// Events of the paper's mechanisms, from the agents' status: morphs, scaling, wall
    /// following and escapes; and the last moment any robot saw an obstacle.
    fn mechanism_events(
        &mut self,
        t_s: f64,
        active: &[usize],
        status_of: &dyn Fn(usize) -> Option<Status>,
    ) {
        for &i in active {
            let Some(s) = status_of(i) else { continue };
            if s.sees_obstacle != 0 {
                self.last_obstacle_seen_s = Some(t_s);
            }
            // One event per episode: a robot that drops out of a mode for a moment and back
            // in is the same episode.
            for (k, (mode, kind)) in [
                (MODE_WALL_FOLLOWING, "wall_follow"),
                (MODE_ESCAPING, "escape"),
            ]
            .into_iter()
            .enumerate()
            {
                if s.mode != mode {
                    continue;
                }
                if self.in_mode_s[i][k].is_none_or(|last| t_s - last > EPISODE_GAP_S) {
                    self.events
                        .push(event(t_s, kind, json!({"robot": i, "fp": s.fp})));
                }
                self.in_mode_s[i][k] = Some(t_s);
            }
        }
        // Rebuilds: every agent counts them; the first to report a new one makes the event.
        if let Some(s) = active
            .iter()
            .filter_map(|&i| status_of(i))
            .max_by_key(|s| s.rebuilds)
        {
            if s.rebuilds > self.rebuilds_seen {
                self.rebuilds_seen = s.rebuilds;
                let cause = if s.rebuild_joined != 0 {
                    "joined"
                } else {
                    "failed"
                };
                self.events.push(event(
                    t_s,
                    "rebuild",
                    json!({"from_fp": s.rebuild_from_fp, "robot": s.rebuild_robot, "cause": cause}),
                ));
            }
        }
        // Shape and scale are the formation's: every agent holds the same; read the FL's.
        let Some(fl) = active
            .iter()
            .filter_map(|&i| status_of(i))
            .find(|s| s.fp == 0)
        else {
            return;
        };
        if let Some(was) = self.shape_now.filter(|&sh| sh != fl.shape) {
            let name = |c: u8| ShapeKind::from_code(c).map_or("?", ShapeKind::name);
            self.events.push(event(
                t_s,
                "morphed",
                json!({"from": name(was), "to": name(fl.shape)}),
            ));
        }
        self.shape_now = Some(fl.shape);
        if fl.scale < 1.0 && !self.shrinking {
            self.shrinking = true;
            self.events.push(event(
                t_s,
                "scaled",
                json!({"to": "shrinking", "scale": fl.scale}),
            ));
        } else if fl.scale >= 1.0 && self.shrinking {
            self.shrinking = false;
            self.events.push(event(
                t_s,
                "scaled",
                json!({"to": "full", "scale": fl.scale}),
            ));
        }
    }

    /// The longest time from a failure to the formation back in place, s; `None` without
    /// failures, or while one has not been recovered from.
    pub fn recovery_time_s(&self) -> Option<f64> {
        if !self.recovering.is_empty() {
            return None;
        }
        self.events
            .iter()
            .filter_map(|e| e.detail.get("recovery_s").and_then(Value::as_f64))
            .reduce(f64::max)
    }

    /// Simulated step length, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
}
