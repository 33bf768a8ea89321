//! One control step of one robot: sense, take part in the formation, control, avoid, report.
//!
//! Pure: the step's inputs (scan, markers, the bids and flags heard) and its stamp come in as
//! arguments; the command, the bids, the flags and the status go out. The iceoryx2 adapter
//! owns the ports and calls [`Agent::step`].
//!
//! The command is built in layers, as in the paper: the FL's pursuit of its waypoints or a
//! follower's VC and AVC (eqs. 4-7); the slow-down and the turn away from objects (eqs. 8-13),
//! which overrides the AVC; wall following, which overrides the slow-down; escape, which
//! overrides everything while it lasts.

use crate::angular::angular_velocity;
use crate::assignment::{Assignment, Bid, Phase};
use crate::avoidance::{from_forward, slow_down, turn_away};
use crate::config::AgentConfig;
use crate::cost::{bid_cost, body_to_formation, fp_error, FpError};
use crate::escape::{escape_cmd, Escape};
use crate::formation::{Change, Formation, Heard, Request};
use crate::join::{formation_from_flags, join_fp};
use crate::leader::{leader_cmd, path, LeaderState};
use crate::perception::{is_free, objects, sightings, Object, ScanView, Sighting};
use crate::rejoin::{keep_up_factor, Rebuilt, Rejoin};
use crate::round::{Answers, RoundId};
use crate::scaling::min_scale;
use crate::velocity::velocity;
use crate::wall_follow::{should_follow, wall_speed};
use glam::DVec2;
use shared_types::geometry::{wrap_angle, Pose};
use shared_types::msg::agent_to_agent::{
    BidEntry, Bids, Flags, FLAG_EVALUATING, FLAG_HOLDING, FLAG_JOIN, FLAG_LEADER,
    FLAG_OBSTACLE_IN_AVOID, FLAG_OBSTACLE_IN_SCAN, FLAG_REBUILD,
};
use shared_types::msg::agent_to_launcher::{
    Status, MODE_AVOIDING, MODE_ESCAPING, MODE_NORMAL, MODE_UNASSIGNED, MODE_WALL_FOLLOWING, NONE,
};
use shared_types::params::Params;
use shared_types::shape::ShapeKind;

/// What the robot has at step `step`.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    pub step: u64,
    /// Simulated time of the step, s.
    pub t_s: f64,
    pub scan: ScanView<'a>,
    /// The tracker's detections for this step, one per robot (`None`: not detected).
    pub markers: &'a [Option<Pose>],
    /// Answers heard from every agent (this one's included) to the open round and later ones,
    /// and passes that may stand for the open round; the step picks those of the round it
    /// resolves by their epoch and round.
    pub bids: &'a [Bids],
    /// Flags heard over the last few steps; the newest of each robot counts.
    pub flags: &'a [Flags],
    /// Robots whose agents are known to have ended, ascending: their flags publisher has
    /// left its service (iceoryx2 found the process dead). Read only for members silent past
    /// the heartbeat ([`Agent::suspects`]); in lockstep not at all.
    pub departed: &'a [usize],
}

/// What the robot sends after step `step`.
#[derive(Clone, Debug)]
pub struct Outputs {
    /// Velocity command, m/s and rad/s, within the wheel limits and finite.
    pub v_mps: f64,
    pub omega_radps: f64,
    pub bids: Option<Bids>,
    pub flags: Flags,
    pub status: Status,
    /// What happened to the formation in this step.
    pub changes: Vec<Change>,
}

/// The formation's motion as the FL broadcasts it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FormationMotion {
    heading_rad: f64,
    speed_mps: f64,
}

/// One robot's controller state.
#[derive(Clone, Debug)]
pub struct Agent {
    cfg: AgentConfig,
    path: Vec<DVec2>,
    formation: Formation,
    leader: LeaderState,
    /// Own pose: the last marker, carried forward by the commands while markers are missing.
    own: Option<Pose>,
    last_cmd: (f64, f64),
    motion: Option<FormationMotion>,
    escape: Escape,
    /// Where the FP was when an LL was last in sight, carried along with the formation's
    /// motion while none is (world frame, m).
    last_fp: Option<DVec2>,
    /// Each robot's marker, a missing one held for a few steps; those of robots beyond this
    /// step's frame kept for a later one ([`Agent::markers`] is this step's).
    held: Vec<Option<Pose>>,
    /// The step each robot's marker was last seen at.
    seen_at: Vec<u64>,
    /// Robots in this step's frame.
    marker_count: usize,
    /// The newest step at which each robot's flags were heard, and the distance from its FP
    /// they gave, m.
    heard_at: Vec<u64>,
    heard_d_m: Vec<f64>,
    heard_lag_m: Vec<f64>,
    /// How far this robot's FP lies ahead of it, m (see `Flags::lag_m`).
    lag_m: f64,
    rejoin: Rejoin,
    /// The fraction of the formation's speed the FL drives at in this step. A follower does
    /// not drive by it, and outside a rejoin takes it without looking at the others' lags.
    speed_factor: f64,
    /// A robot added to the running formation, until it is a member.
    joining: bool,
    /// Steps in a row this robot has had no FP.
    steps_without_fp: u64,
    /// The passes this robot sent that may still stand for a round: while one holds it
    /// must not bid, since agents that have it count it as answered without a bid. Kept here
    /// rather than taken from the messages, which may come back late.
    passes: Vec<Bids>,
}

/// Rounds a pass of robot `robot` stands for at most: it ends earlier once a robot its sender
/// saw has an FP. A robot that moves (after a rebuild) may come in sight of an LL before
/// that; it waits these rounds to bid. 12 to 19 by robot, so that passes sent in one round
/// (at 256 robots some 250 with the bids for the FL) are not all renewed in one round.
fn pass_rounds(robot: usize) -> u16 {
    12 + (robot % 8) as u16
}

/// A member left without a FP by a rebuild waits this long (3 s) for one before it goes on
/// where its FP was: the FP it will get is usually near, but one hidden behind the failed
/// robot never comes in sight if it stands still.
const CARRY_WITHOUT_FP_AFTER_STEPS: u64 = 150;

/// A marker missing for up to this many steps is taken to be where it was last seen.
const MARKER_HOLD_STEPS: u64 = 5;

impl Agent {
    pub fn new(cfg: AgentConfig) -> Self {
        let path = path(&cfg.waypoints, cfg.destination);
        let min = min_scale(&cfg.params, 2.0 * cfg.radius_m);
        let formation = Formation::new(
            cfg.shape,
            cfg.shapes.clone(),
            cfg.params.spacing_m,
            min,
            cfg.round_timeout_steps,
        )
        .expecting(cfg.robots)
        .taking_turns(cfg.round_turns, cfg.round_turn);
        let joining = cfg.robot >= cfg.robots;
        Self {
            cfg,
            path,
            formation,
            leader: LeaderState::default(),
            own: None,
            last_cmd: (0.0, 0.0),
            motion: None,
            escape: Escape::default(),
            last_fp: None,
            held: vec![],
            seen_at: vec![],
            marker_count: 0,
            heard_at: vec![],
            heard_d_m: vec![],
            heard_lag_m: vec![],
            lag_m: 0.0,
            rejoin: Rejoin::default(),
            speed_factor: 1.0,
            joining,
            steps_without_fp: 0,
            passes: vec![],
        }
    }

    /// The assignment in use.
    pub fn assignment(&self) -> &Assignment {
        &self.formation.current
    }

    pub fn formation(&self) -> &Formation {
        &self.formation
    }

    pub fn step(&mut self, inp: &Inputs) -> Outputs {
        let me = self.cfg.robot;
        self.update_own_pose(inp.markers.get(me).copied().flatten());
        if self.joining && !self.formation.set_off {
            if let Some(h) = formation_from_flags(inp.flags, me) {
                self.formation
                    .adopt(h.kind, h.robot_of_fp, h.epoch, h.scale);
            }
        }
        self.steps_without_fp = match self.formation.current.fp_of(me) {
            Some(_) => 0,
            None => self.steps_without_fp + 1,
        };
        // Told once for both looks: the adapter's inbox gives one flags a robot, in order.
        let ordered = one_a_robot(inp.flags);
        self.hear_leader(inp.flags, ordered);
        let heard = hear(
            inp.flags,
            ordered,
            self.formation.epoch,
            self.formation.current.leader(),
        );
        for f in inp.flags {
            let r = f.robot as usize;
            if r >= self.heard_at.len() {
                self.heard_at.resize(r + 1, 0);
                self.heard_d_m.resize(r + 1, -1.0);
                self.heard_lag_m.resize(r + 1, 0.0);
            }
            if f.step >= self.heard_at[r] {
                self.heard_at[r] = f.step;
                self.heard_d_m[r] = f.d_error_m as f64;
                self.heard_lag_m[r] = f.lag_m as f64;
            }
        }
        let decode = |id: RoundId| decode_answers(inp.bids, id);
        // A newcomer holds no formation of its own until it has learnt the others'.
        let changes = if self.joining && !self.formation.set_off {
            vec![]
        } else {
            self.formation.step(
                inp.step,
                inp.t_s,
                self.cfg.dt_s,
                heard,
                &decode,
                &self.cfg.params,
            )
        };
        self.joining &= !self.formation.members.contains(&me);
        let rebuilt = changes.iter().find_map(|c| match c {
            Change::Rebuilt { from_fp: 0, .. } => Some(Rebuilt::Leader),
            Change::Rebuilt { .. } => Some(Rebuilt::Follower),
            _ => None,
        });
        if changes.iter().any(|c| matches!(c, Change::Morphed { .. })) {
            self.rejoin.restart_progress();
        }
        // Only the FL drives at the speed factor, and the rejoin looks at the followers only
        // while under way: at 256 robots the look through every follower's flags was a
        // tenth of each agent's step.
        let needed = self.is_leader() || rebuilt.is_some() || self.rejoin.since_s.is_some();
        let farthest = needed.then(|| self.farthest_follower_m()).flatten();
        self.speed_factor = self.rejoin.update(
            inp.t_s,
            rebuilt,
            self.formation.current.phase == Phase::Done && farthest.is_some(),
            farthest.map_or(0.0, |f| f.0),
            farthest.map_or(0.0, |f| f.1),
            &self.cfg.params,
        );

        // Outside a rejoin too, the FL does not leave a follower held up far behind.
        if self.rejoin.since_s.is_none() {
            let lag_max_m = farthest.map_or(0.0, |f| f.1);
            self.speed_factor = self
                .speed_factor
                .min(keep_up_factor(lag_max_m, &self.cfg.params));
        }

        self.remember_markers(inp.step, inp.markers);
        let seen = match self.own {
            Some(own) => sightings(
                me,
                own,
                self.markers(),
                &inp.scan,
                self.cfg.r_scan_m,
                self.cfg.radius_m,
            ),
            None => vec![],
        };
        let objs = objects(&inp.scan, &seen, self.cfg.radius_m, self.cfg.r_scan_m);
        let bids = if self.formation.round_opened_at(inp.step) {
            self.make_bids(&inp.scan, &seen)
        } else {
            None
        };
        let now = self.formation.round_id();
        self.passes.retain(|p| now.may_be_answered_by(p));
        self.passes
            .extend(bids.iter().filter(|b| b.pass_rounds > 1).copied());

        let mut status = Status {
            step: inp.step,
            robot: me as u16,
            epoch: self.formation.epoch,
            shape: self.formation.current.kind.code(),
            scale: self.formation.scale,
            ..Status::default()
        };
        let (v, w) = self.control(inp.t_s, &inp.scan, &seen, &objs, &mut status);
        let (v, w) = self.cfg.limit(v, w);
        self.last_cmd = (v, w);
        status.v_mps = v;
        status.omega_radps = w;

        // Before its first camera frame a robot cannot tell the others from obstacles (in
        // realtime the first scans can come before it): it flags none.
        let obstacles = objs.iter().filter(|o| !o.is_robot && self.own.is_some());
        let mut flags = Flags {
            step: inp.step,
            robot: me as u16,
            epoch: self.formation.epoch,
            ..Flags::default()
        };
        for o in obstacles {
            flags.bits |= FLAG_OBSTACLE_IN_SCAN;
            if o.distance_m <= self.cfg.params.r_avoid_m {
                flags.bits |= FLAG_OBSTACLE_IN_AVOID;
            }
        }
        status.sees_obstacle = (flags.bits & FLAG_OBSTACLE_IN_SCAN != 0) as u8;
        flags.d_error_m = if status.fp == NONE {
            -1.0
        } else {
            status.d_error_m as f32
        };
        flags.lag_m = if status.fp == NONE || status.fp == 0 {
            0.0
        } else {
            self.lag_m as f32
        };
        status.rebuilds = self.formation.rebuilds.min(255) as u8;
        if let Some(r) = self.formation.last_rebuild {
            status.rebuild_from_fp = r.from_fp as u16;
            status.rebuild_robot = r.robot as u16;
            status.rebuild_joined = r.joins as u8;
        }
        flags.fp = status.fp;
        flags.shape = status.shape;
        flags.scale = self.formation.scale as f32;
        if self.formation.evaluating() {
            flags.bits |= FLAG_EVALUATING;
        }
        if let Some(r) = self.failed_member(inp.step, inp.departed) {
            flags.bits |= FLAG_REBUILD;
            flags.rebuild_from_fp = r.from_fp as u32;
            flags.rebuild_robot = r.robot as u16;
        } else if let Some(fp) = self.join_request() {
            flags.bits |= FLAG_JOIN;
            flags.rebuild_from_fp = fp as u32;
            flags.rebuild_robot = me as u16;
        }
        if self.is_leader() {
            if let Some(own) = self.own {
                flags.bits |= FLAG_LEADER;
                if self.rejoin.holding() {
                    flags.bits |= FLAG_HOLDING;
                }
                flags.heading_rad = own.yaw;
                flags.speed_mps = v;
            }
        }
        Outputs {
            v_mps: v,
            omega_radps: w,
            bids,
            flags,
            status,
            changes,
        }
    }

    /// The largest distance from its FP and the largest lag behind it that the followers of
    /// the assignment in use last reported, m; `None` while one of them has not yet reported
    /// having an FP.
    fn farthest_follower_m(&self) -> Option<(f64, f64)> {
        let a = &self.formation.current;
        a.robot_of_fp
            .iter()
            .skip(1)
            .flatten()
            .map(|&r| {
                let d = self.heard_d_m.get(r).copied().unwrap_or(-1.0);
                (d, self.heard_lag_m.get(r).copied().unwrap_or(0.0))
            })
            .try_fold((0.0, 0.0), |(dm, lm): (f64, f64), (d, l)| {
                (d >= 0.0).then(|| (dm.max(d), lm.max(l)))
            })
    }

    fn is_leader(&self) -> bool {
        self.formation.current.leader() == Some(self.cfg.robot)
    }

    /// A formation member that has gone silent (no flags, its heartbeat, for
    /// `heartbeat_loss_steps`): the rebuild to ask for, from its FP, or, if it has none (it
    /// failed during a rebuild), from the first FP still open. Every agent hears every
    /// heartbeat, so a failed robot with no followers (at the last FP) is noticed too; of
    /// several, the one at the first FP goes first.
    /// In realtime a silent member has failed only if its agent is known to have ended
    /// (`departed`) or it has been silent for `silence_limit_steps`: a live agent the machine
    /// holds back is not dropped from the formation.
    fn failed_member(&self, step: u64, departed: &[usize]) -> Option<Request> {
        let f = &self.formation;
        let a = &f.current;
        let failed = |r: usize| {
            self.silent_for(r, step, self.cfg.silence_limit_steps)
                || (self.silent_for(r, step, self.cfg.heartbeat_loss_steps)
                    && departed.binary_search(&r).is_ok())
        };
        let first_open = a.robot_of_fp.iter().position(Option::is_none).unwrap_or(0);
        self.members()
            .filter(|&r| failed(r))
            .map(|r| Request {
                from_fp: a.fp_of(r).unwrap_or(first_open),
                robot: r,
                joins: false,
                epoch: f.epoch,
            })
            .min()
    }

    /// Members silent past the heartbeat but not yet for `silence_limit_steps` at `step`,
    /// ascending: those whose agent the adapter is to look for ([`Inputs::departed`]). None in
    /// lockstep.
    pub fn suspects(&self, step: u64) -> Vec<usize> {
        if self.cfg.silence_limit_steps <= self.cfg.heartbeat_loss_steps {
            return vec![];
        }
        let mut s: Vec<usize> = self
            .members()
            .filter(|&r| {
                self.silent_for(r, step, self.cfg.heartbeat_loss_steps)
                    && !self.silent_for(r, step, self.cfg.silence_limit_steps)
            })
            .collect();
        s.sort_unstable();
        s
    }

    /// Whether robot `r` (not this one) has not been heard for more than `steps` at `step`.
    fn silent_for(&self, r: usize, step: u64, steps: u64) -> bool {
        r != self.cfg.robot && self.heard_at.get(r).copied().unwrap_or(0) + steps < step
    }

    /// The formation's members: those of the last rebuild, else those of the assignment
    /// (looked at every step: not collected into a list of their own).
    fn members(&self) -> impl Iterator<Item = usize> + '_ {
        let f = &self.formation;
        let assigned = f.members.is_empty().then_some(&f.current.robot_of_fp);
        let assigned = assigned.into_iter().flatten().flatten().copied();
        f.members.iter().copied().chain(assigned)
    }

    /// A newcomer that holds the formation asks to join it from its nearest neighbour's FP.
    fn join_request(&self) -> Option<usize> {
        if !self.joining || !self.formation.set_off {
            return None;
        }
        let own = self.own?;
        let fps: Vec<usize> = self
            .formation
            .current
            .robot_of_fp
            .iter()
            .flatten()
            .copied()
            .collect();
        join_fp(own.p(), self.markers(), &fps)
    }

    /// The markers of this step, with a robot whose marker the camera missed for a step or two
    /// kept where it was last seen (a dropped frame is not a lost leader), and failed robots'
    /// markers left out. Kept in place, in one pass: at 256 robots this step's copy of the
    /// frame beside each robot's last marker was a tenth of an agent's step.
    fn remember_markers(&mut self, step: u64, markers: &[Option<Pose>]) {
        let n = markers.len();
        if self.held.len() < n {
            self.held.resize(n, None);
            self.seen_at.resize(n, 0);
        }
        self.marker_count = n;
        for ((m, held), seen_at) in markers.iter().zip(&mut self.held).zip(&mut self.seen_at) {
            match m {
                Some(p) => (*held, *seen_at) = (Some(*p), step),
                None if step.saturating_sub(*seen_at) > MARKER_HOLD_STEPS => *held = None,
                None => {}
            }
        }
        // A failed robot is no longer a formation member but a thing in the way: without
        // its marker its scan return is an obstacle, which robots turn away from (they
        // only slow down for robots, and would wait behind it for ever). Robots do not come
        // back from failed, so their last markers are not needed again.
        for &j in &self.formation.failed {
            if let Some(h) = self.held.get_mut(j) {
                *h = None;
            }
        }
    }

    /// This step's markers (see [`Agent::remember_markers`]).
    fn markers(&self) -> &[Option<Pose>] {
        &self.held[..self.marker_count]
    }

    fn update_own_pose(&mut self, marker: Option<Pose>) {
        self.own = match (marker, self.own) {
            (Some(m), _) => Some(m),
            (None, Some(p)) => {
                // Dead reckoning on the last command until the camera sees the marker again.
                let (v, w) = self.last_cmd;
                let dt = self.cfg.dt_s;
                let yaw = p.yaw + w * dt / 2.0;
                Some(Pose::new(
                    p.x + v * dt * yaw.cos(),
                    p.y + v * dt * yaw.sin(),
                    wrap_angle(p.yaw + w * dt),
                ))
            }
            (None, None) => None,
        };
    }

    /// The FL's heading and speed from its newest flags; `ordered`: the flags are one a robot,
    /// in robot order ([`one_a_robot`]).
    fn hear_leader(&mut self, flags: &[Flags], ordered: bool) {
        let Some(fl) = self
            .formation
            .current
            .leader()
            .filter(|&fl| fl != self.cfg.robot)
        else {
            return;
        };
        // One flags a robot in robot order (the adapter's inbox): the FL's is found, not
        // looked for through every robot's.
        let of_fl = match ordered {
            true => match flags.binary_search_by_key(&fl, |f| f.robot as usize) {
                Ok(i) => &flags[i..=i],
                Err(_) => &[],
            },
            false => flags,
        };
        let from_fl = of_fl
            .iter()
            .filter(|f| f.robot as usize == fl && f.bits & FLAG_LEADER != 0);
        if let Some(f) = from_fl.max_by_key(|f| f.step) {
            if f.heading_rad.is_finite() && f.speed_mps.is_finite() {
                self.motion = Some(FormationMotion {
                    heading_rad: wrap_angle(f.heading_rad),
                    speed_mps: f.speed_mps.clamp(-1.0, 1.0),
                });
            }
        }
    }

    /// The formation's heading relative to this robot's (beta), rad.
    fn beta(&self, own: Pose) -> f64 {
        match (self.is_leader(), self.motion) {
            (false, Some(m)) => wrap_angle(m.heading_rad - own.yaw),
            // Before the FL has spoken the robots face the way they started.
            _ => 0.0,
        }
    }

    /// This robot's answer to the open round, if it is to answer: its bids for every
    /// assignment that takes bids, none if it cannot bid (no pose of its own yet, no LL in
    /// sight). An answer without a bid lets a round that waits for every answer close early
    /// (realtime); a round that closes at the next step whoever answered (lockstep) is told
    /// nothing by it, and at 256 robots 87% of an election's answers were such, each taken in
    /// by every agent. So in realtime an answer without a bid is a pass when it can be (see
    /// [`Bids`]), and while a pass of this robot's holds it sends nothing.
    fn make_bids(&self, scan: &ScanView, seen: &[Sighting]) -> Option<Bids> {
        let me = self.cfg.robot;
        let id = self.formation.open_round()?;
        if self.formation.answering().binary_search(&me).is_err() {
            return None;
        }
        let passes = self.formation.takes_passes();
        let has_fp = if passes {
            self.formation.has_fp()
        } else {
            vec![]
        };
        if passes && decode_answers(&self.passes, id).passed(me, &has_fp) {
            return None;
        }
        let mut out = Bids {
            epoch: id.epoch,
            round: id.round,
            robot: me as u16,
            ..Bids::default()
        };
        let Some(own) = self.own else {
            return self.cfg.rounds_wait_for_answers().then_some(out);
        };
        for a in self.formation.bidding() {
            let code = a.kind.code();
            match a.phase {
                Phase::ElectLeader => {
                    let d = own.p().distance(self.cfg.destination);
                    out.push(BidEntry {
                        fp: 0,
                        shape: code,
                        _pad: 0,
                        cost_m: d as f32,
                    });
                }
                Phase::Assigning if a.global && a.fp_of(me).is_none() => {
                    // After the FL failed: a bid for every follower FP, the distance to its
                    // ideal place from the new FL as the camera shows it.
                    let Some(fl) = a
                        .leader()
                        .and_then(|r| self.markers().get(r).copied().flatten())
                    else {
                        continue;
                    };
                    let heading = self.motion.map_or(fl.yaw, |m| m.heading_rad);
                    for fp in a.open_fps() {
                        let ideal = a.shape.ideal_m[fp] * self.formation.scale;
                        let at = fl.p() + DVec2::from_angle(heading).rotate(ideal);
                        let d = own.p().distance(at);
                        if d.is_finite() {
                            out.push(BidEntry {
                                fp: fp as u16,
                                shape: code,
                                _pad: 0,
                                cost_m: d as f32,
                            });
                        }
                    }
                }
                Phase::Assigning if a.fp_of(me).is_none() => {
                    for fp in a.open_fps() {
                        let errors = self.errors_to(a, fp, own, seen);
                        if !self.fp_is_free(&errors, own, scan, seen) {
                            continue;
                        }
                        if let Some(cost) = bid_cost(&errors) {
                            out.push(BidEntry {
                                fp: fp as u16,
                                shape: code,
                                _pad: 0,
                                cost_m: cost as f32,
                            });
                        }
                    }
                }
                _ => {}
            }
        }
        // In realtime the bid for the FL is also a pass for the rounds after the election:
        // until a robot it sees has an FP this robot will have nothing to bid. Sent in the
        // next round instead, the 255 passes of a 256-robot election, each taken in by every
        // agent, made its most expensive steps. (Not after the FL failed in a small formation,
        // where the rounds after the election are global and take no passes.)
        let elects_fl = self
            .formation
            .bidding()
            .iter()
            .all(|a| a.phase == Phase::ElectLeader && !a.global);
        if elects_fl && out.count > 0 && self.cfg.rounds_wait_for_answers() {
            out.set_pass(pass_rounds(me), seen.iter().map(|s| s.robot as u16));
        }
        if out.count > 0 || !self.cfg.rounds_wait_for_answers() {
            return (out.count > 0).then_some(out);
        }
        // Nothing to bid, and none of the robots in sight has an FP: nothing to bid until one
        // has.
        let sees_no_fp = seen
            .iter()
            .all(|s| !has_fp.get(s.robot).copied().unwrap_or(false));
        if passes && sees_no_fp {
            out.set_pass(pass_rounds(me), seen.iter().map(|s| s.robot as u16));
        }
        Some(out)
    }

    /// Whether the FP these errors point at is free as far as this robot's scan shows: no
    /// obstacle within R_avoid of a robot standing there, nor between (a robot does not bid for
    /// a FP where it would have to avoid, or that lies behind an obstacle). An extension
    /// of the paper: it is what makes a triangle that no longer fits between two walls give way
    /// to a line, and come back once it fits again.
    fn fp_is_free(
        &self,
        errors: &[FpError],
        own: Pose,
        scan: &ScanView,
        seen: &[Sighting],
    ) -> bool {
        if errors.is_empty() {
            return true;
        }
        let to_fp = errors.iter().map(|e| e.to_fp_m).sum::<DVec2>() / errors.len() as f64;
        let body = DVec2::from_angle(self.beta(own)).rotate(to_fp);
        let r = self.cfg.radius_m;
        is_free(body, scan, seen, r, r + self.cfg.params.r_avoid_m)
    }

    /// The error to `fp` of assignment `a` from each of its LLs in sight, formation frame, at
    /// the formation's current scale.
    fn errors_to(&self, a: &Assignment, fp: usize, own: Pose, seen: &[Sighting]) -> Vec<FpError> {
        self.errors_by_ll(a, fp, own, seen)
            .into_iter()
            .map(|(_, e)| e)
            .collect()
    }

    /// The error to `fp` from each of its LLs in sight, with the LL.
    fn errors_by_ll(
        &self,
        a: &Assignment,
        fp: usize,
        own: Pose,
        seen: &[Sighting],
    ) -> Vec<(usize, FpError)> {
        let beta = self.beta(own);
        let scale = self.formation.scale;
        a.lls_of(fp)
            .into_iter()
            .filter_map(|(ll, offset)| {
                let s = seen.iter().find(|s| s.robot == ll)?;
                Some((
                    ll,
                    fp_error(body_to_formation(s.rel_m, beta), offset * scale),
                ))
            })
            .collect()
    }

    /// As [`Agent::errors_to`], from the LLs that are in place (within R_dzone of their own FPs
    /// by their flags) if any is in sight, else from all in sight. An LL still on its way to
    /// its FP, after a rebuild or a morph, would drag its followers along its way there; the FP
    /// it will hold is better told by an LL in place. (The paper averages over all LLs.)
    fn errors_from_placed(
        &self,
        a: &Assignment,
        fp: usize,
        own: Pose,
        seen: &[Sighting],
    ) -> Vec<FpError> {
        let all = self.errors_by_ll(a, fp, own, seen);
        let dzone = self.cfg.params.r_dzone_m;
        let in_place = |ll: usize| {
            let d = self.heard_d_m.get(ll).copied().unwrap_or(-1.0);
            (0.0..=dzone).contains(&d)
        };
        let placed: Vec<FpError> = all
            .iter()
            .filter(|(ll, _)| in_place(*ll))
            .map(|(_, e)| *e)
            .collect();
        if placed.is_empty() {
            all.into_iter().map(|(_, e)| e).collect()
        } else {
            placed
        }
    }

    /// The command of this step, before the wheel limits.
    fn control(
        &mut self,
        t_s: f64,
        scan: &ScanView,
        seen: &[Sighting],
        objs: &[Object],
        status: &mut Status,
    ) -> (f64, f64) {
        let Some(own) = self.own else {
            return (0.0, 0.0);
        };
        let Some((v, w, away)) = self.formation_cmd(own, seen, status) else {
            status.mode = MODE_UNASSIGNED;
            return (0.0, 0.0);
        };
        let p = &self.cfg.params;
        let v_final = slow_down(v, objs, p);
        let mut cmd = match turn_away(objs, p) {
            Some(w_avoid) => {
                status.mode = MODE_AVOIDING;
                (v_final, w_avoid + avc_pass_through(w, v, objs, p))
            }
            None => (v_final, w),
        };
        if should_follow(objs, v, p) {
            status.mode = MODE_WALL_FOLLOWING;
            cmd.0 = wall_speed(v, p);
        }
        let resolution = self.cfg.beam_resolution_rad;
        let path_open = |b: f64| path_clear(scan, b, self.cfg.radius_m);
        if let Some(run) = self.escape.update(
            t_s,
            own.yaw,
            cmd.0,
            // Only an escape under way can end for straying.
            (away, self.escape.active.is_some() && self.straying(seen)),
            objs,
            &path_open,
            resolution,
            p,
        ) {
            status.mode = MODE_ESCAPING;
            let (ve, we) = escape_cmd(&run, own.yaw, p.k_omega);
            // Escaping still slows for what is ahead and turns away from what is near: the
            // escape heading only has every obstacle beyond theta_side, and a robot leaving a
            // wall at 61 deg from it would otherwise slide along it into the next corner.
            // While it turns in place towards the heading, the turn away would only hold it.
            let w_avoid = if ve > 0.0 {
                turn_away(objs, p).unwrap_or(0.0)
            } else {
                0.0
            };
            cmd = (slow_down(ve, objs, p), we + w_avoid);
        }
        cmd
    }

    /// Whether this follower is about to lose sight of its LLs: the nearest in sight is
    /// beyond [`ESCAPE_LEASH`] of R_scan.
    fn straying(&self, seen: &[Sighting]) -> bool {
        let a = &self.formation.current;
        let Some(fp) = a.fp_of(self.cfg.robot).filter(|&fp| fp != 0) else {
            return false;
        };
        let nearest = a
            .lls_of(fp)
            .iter()
            .filter_map(|(r, _)| seen.iter().find(|s| s.robot == *r))
            .map(Sighting::range_m)
            .fold(f64::INFINITY, f64::min);
        nearest.is_finite() && nearest > ESCAPE_LEASH * self.cfg.r_scan_m
    }

    /// The formation's command for this robot: the FL's pursuit or a follower's VC and AVC,
    /// with whether it is away from its FP (or, for the FL, from its destination). `None` while
    /// the robot has no FP, unless it is a member that has waited for one in a rebuild for
    /// [`CARRY_WITHOUT_FP_AFTER_STEPS`]: it goes on where its FP was, with the formation, so
    /// that it goes round what is in the way (a failed robot in a line hides the LL) and
    /// comes in sight of the FPs it can bid for.
    fn formation_cmd(
        &mut self,
        own: Pose,
        seen: &[Sighting],
        status: &mut Status,
    ) -> Option<(f64, f64, bool)> {
        let me = self.cfg.robot;
        let a = &self.formation.current;
        let Some(fp) = a.fp_of(me) else {
            let f = &self.formation;
            let waited = self.steps_without_fp >= CARRY_WITHOUT_FP_AFTER_STEPS;
            // Before the formation sets off, a robot too far from the LLs of every open FP to
            // bid would hold everyone for ever: after the wait, it closes in too.
            let stuck = !f.set_off && waited && f.current.phase == Phase::Assigning;
            if !(stuck
                || f.set_off && f.members.contains(&me) && (waited || self.last_fp.is_none()))
            {
                return None;
            }
            status.mode = MODE_UNASSIGNED;
            let beta = self.beta(own);
            let to_fp = match self.last_fp {
                Some(_) => self.carried_fp(own, beta)?,
                // A newcomer that never had a FP: towards its nearest member until it sees
                // the LLs of an open FP.
                None => body_to_formation(self.towards_nearest(own, stuck)?, beta),
            };
            return Some(self.vc_avc(to_fp, beta));
        };
        status.fp = fp as u16;
        status.mode = MODE_NORMAL;
        if fp == 0 {
            // The FL sets off once every FP has its robot, and does not stop for a rebuild:
            // the robots still without an FP catch up, and an FP next to the failed robot,
            // which no robot bids for while it is in the way, moves clear of it.
            if a.phase != Phase::Done && !self.formation.set_off {
                return Some((0.0, 0.0, false));
            }
            let (v, w) = leader_cmd(
                &mut self.leader,
                own,
                &self.path,
                self.cfg.speed_mps * self.speed_factor,
                self.cfg.params.k_omega,
            );
            // Waiting for the formation to rejoin is not being trapped.
            return Some((v, w, !self.leader.arrived && self.speed_factor > 0.0));
        }
        let scale = self.formation.scale;
        let lls = a.lls_of(fp);
        status.ll_count = lls.len() as u8;
        for (k, (r, o)) in lls.iter().enumerate().take(2) {
            status.lls[k] = *r as u16;
            status.offsets_m[k] = [o.x * scale, o.y * scale];
        }
        let errors = self.errors_from_placed(a, fp, own, seen);
        let beta = self.beta(own);
        let to_fp = if errors.is_empty() {
            // No LL in sight: the formation is broken here. Keep going where the FP would be,
            // so that the robot has a chance to see its LLs again.
            status.lost = 1;
            self.carried_fp(own, beta)?
        } else {
            let to_fp = errors.iter().map(|e| e.to_fp_m).sum::<DVec2>() / errors.len() as f64;
            let body = DVec2::from_angle(beta).rotate(to_fp);
            self.last_fp = Some(own.p() + DVec2::from_angle(own.yaw).rotate(body));
            to_fp
        };
        let err = FpError { to_fp_m: to_fp };
        status.d_error_m = err.d_error_m();
        self.lag_m = err.e_forward_m().max(0.0);
        Some(self.vc_avc(to_fp, beta))
    }

    /// A point one spacing short of the nearest other member (with `to_lls`, the nearest robot
    /// that is an LL of an open FP), as the camera sees them, in this robot's body frame, m.
    fn towards_nearest(&self, own: Pose, to_lls: bool) -> Option<DVec2> {
        let me = self.cfg.robot;
        let a = &self.formation.current;
        let lls: Vec<usize>;
        let candidates = if to_lls {
            lls = a
                .open_fps()
                .into_iter()
                .flat_map(|fp| a.lls_of(fp).into_iter().map(|(r, _)| r))
                .collect();
            &lls
        } else {
            &self.formation.members
        };
        let rel = candidates
            .iter()
            .filter(|&&r| r != me)
            .filter_map(|&r| self.markers().get(r).copied().flatten())
            .map(|m| own.to_body(m.p() - own.p()))
            .min_by(|a, b| a.length().total_cmp(&b.length()))?;
        let d = rel.length();
        let keep = self.cfg.params.spacing_m * self.formation.scale;
        Some(rel * ((d - keep).max(0.0) / d.max(1e-9)))
    }

    /// Where the FP was when an LL was last in sight, carried along with the formation's
    /// motion: formation frame, from this robot, m.
    fn carried_fp(&mut self, own: Pose, beta: f64) -> Option<DVec2> {
        let last = self.last_fp?;
        let m = self.motion.unwrap_or(FormationMotion {
            heading_rad: own.yaw,
            speed_mps: 0.0,
        });
        let moved = last + DVec2::from_angle(m.heading_rad) * m.speed_mps * self.cfg.dt_s;
        self.last_fp = Some(moved);
        Some(body_to_formation(own.to_body(moved - own.p()), beta))
    }

    /// The VC and AVC (eqs. 4-7) towards a FP at `to_fp` (formation frame, m), with whether
    /// the robot is away from it.
    fn vc_avc(&self, to_fp: DVec2, beta: f64) -> (f64, f64, bool) {
        let err = FpError { to_fp_m: to_fp };
        let p = &self.cfg.params;
        // The FP in the body frame: rotate back from the formation frame.
        let to_fp_body = DVec2::from_angle(beta).rotate(to_fp);
        let alpha = to_fp_body.y.atan2(to_fp_body.x);
        let v_ff = self.motion.map_or(0.0, |m| m.speed_mps);
        let v = velocity(err.e_forward_m(), alpha, beta, v_ff, p.k_v_mps, p.k_v_e0_m);
        let w = angular_velocity(alpha, beta, err.d_error_m(), p.r_dzone_m, p.k_omega);
        (v, w, err.d_error_m() > p.r_dzone_m)
    }
}

/// The part of the AVC output that survives while avoiding: the paper ignores the AVC then, so
/// that it does not steer the robot into what it avoids; a turn *away* from every obstacle
/// within R_avoid cannot do that, and without it a robot beside a wall whose FP lies on the
/// other side, abeam, could never turn towards it (the turn away from a wall at its side is
/// nil). So the AVC output is kept when it turns away from them all, dropped otherwise.
fn avc_pass_through(w_avc: f64, v: f64, objs: &[Object], p: &Params) -> f64 {
    // Which way the front (or, backing up, the back) swings.
    let swing = if v >= 0.0 { w_avc } else { -w_avc };
    let towards_any = objs
        .iter()
        .filter(|o| !o.is_robot && o.distance_m <= p.r_avoid_m)
        .any(|o| from_forward(o.bearing_rad, v) * swing > 0.0);
    if towards_any {
        0.0
    } else {
        w_avc
    }
}

/// An escape ends once the nearest LL in sight is this far, as a fraction of R_scan (a
/// follower that sees none within R_scan counts as broken).
const ESCAPE_LEASH: f64 = 0.8;

/// How far an escape path must be clear, m.
const ESCAPE_PATH_M: f64 = 0.3;

/// Whether the scan shows the way along body-frame bearing `b` clear for ESCAPE_PATH_M: every
/// beam within the robot's width of it (at that distance) reaches beyond.
fn path_clear(scan: &ScanView, b: f64, radius_m: f64) -> bool {
    // An unusable scan (no beams, no valid increment) says nothing against any path.
    let Some(c) = scan.beam_at(b) else {
        return true;
    };
    let n = scan.ranges_m.len() as i64;
    let half = (radius_m / ESCAPE_PATH_M).atan();
    let k = ((half / scan.angle_increment_rad).ceil() as i64).min(n / 2);
    (-k..=k).all(|d| {
        let r = scan.ranges_m[(c as i64 + d).rem_euclid(n) as usize] as f64;
        !(r.is_finite() && r < radius_m + ESCAPE_PATH_M)
    })
}

/// What the newest flags of every robot say: obstacles, rebuild requests of this epoch, and
/// whether the FL `fl` holds the formation. `ordered`: the flags are one a robot, in robot
/// order ([`one_a_robot`]).
fn hear(flags: &[Flags], ordered: bool, epoch: u32, fl: Option<usize>) -> Heard {
    // Each robot's newest: the adapter's inbox gives one a robot in robot order, read as it is
    // (at 256 robots a list of their own each step was an allocation and 256 copies);
    // anything else is sorted, not searched.
    if ordered {
        return hear_newest(flags, epoch, fl);
    }
    let mut newest = flags.to_vec();
    newest.sort_by_key(|f| (f.robot, core::cmp::Reverse(f.step)));
    newest.dedup_by_key(|f| f.robot);
    hear_newest(&newest, epoch, fl)
}

/// Whether `flags` are one a robot, in robot order.
fn one_a_robot(flags: &[Flags]) -> bool {
    flags.windows(2).all(|w| w[0].robot < w[1].robot)
}

/// [`hear`] over flags of one robot each, in one pass.
fn hear_newest(newest: &[Flags], epoch: u32, fl: Option<usize>) -> Heard {
    let mut h = Heard::default();
    for f in newest {
        h.obstacle_in_scan |= f.bits & FLAG_OBSTACLE_IN_SCAN != 0;
        h.obstacle_in_avoid |= f.bits & FLAG_OBSTACLE_IN_AVOID != 0;
        // The FL of the assignment in use only: a failed FL's last flag may still be about.
        h.held |= Some(f.robot as usize) == fl
            && f.bits & (FLAG_LEADER | FLAG_HOLDING) == FLAG_LEADER | FLAG_HOLDING;
        if f.bits & (FLAG_REBUILD | FLAG_JOIN) != 0 && f.epoch == epoch {
            let r = Request {
                from_fp: f.rebuild_from_fp as usize,
                robot: f.rebuild_robot as usize,
                joins: f.bits & FLAG_REBUILD == 0,
                epoch: f.epoch,
            };
            h.rebuild = Some(h.rebuild.map_or(r, |o: Request| o.min(r)));
        }
    }
    h
}

/// The answers to round `id`: who answered, and their bids as plain values (malformed
/// entries dropped), by robot whatever order the messages came in; and the passes of earlier
/// rounds that stand for it.
fn decode_answers(msgs: &[Bids], id: RoundId) -> Answers {
    let mut out = Answers::default();
    let answers = msgs
        .iter()
        .filter(|m| m.epoch == id.epoch && m.round == id.round);
    let answers: Vec<&Bids> = answers.collect();
    out.from.reserve(answers.len());
    out.bids
        .reserve(answers.iter().map(|m| m.entries().len()).sum());
    let passes = msgs
        .iter()
        .filter(|m| m.epoch == id.epoch && m.round < id.round && id.round <= m.last_round());
    out.add_passes(passes.map(|m| (m.robot as usize, m.neighbours())));
    for m in answers {
        out.from.push(m.robot as usize);
        for e in m.entries() {
            let Some(shape) = ShapeKind::from_code(e.shape) else {
                continue;
            };
            let cost = e.cost_m as f64;
            if cost.is_finite() && cost >= 0.0 {
                out.bids.push(Bid {
                    robot: m.robot as usize,
                    shape,
                    fp: e.fp as usize,
                    cost_m: cost,
                });
            }
        }
    }
    out.bids.sort_by_key(|b| b.robot);
    out.from.sort_unstable();
    out.from.dedup();
    out
}

#[cfg(test)]
mod tests;
