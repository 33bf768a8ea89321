//! One control step of one robot: sense, take part in the assignment, control, report.
//!
//! Pure: the step's inputs (scan, markers, the bids and flags heard from the previous step)
//! and its stamp come in as arguments; the command, the bids, the flags and the status go
//! out. The iceoryx2 adapter owns the ports and calls [`Agent::step`].

use crate::angular::angular_velocity;
use crate::assignment::{Assignment, Bid, Phase};
use crate::config::AgentConfig;
use crate::cost::{bid_cost, body_to_formation, fp_error, FpError};
use crate::leader::{leader_cmd, path, LeaderState};
use crate::perception::{sightings, ScanView, Sighting};
use crate::velocity::velocity;
use glam::DVec2;
use shared_types::geometry::{wrap_angle, Pose};
use shared_types::msg::agent_to_agent::{BidEntry, Bids, Flags, FLAG_LEADER};
use shared_types::msg::agent_to_launcher::{Status, MODE_NORMAL, MODE_UNASSIGNED};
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
    /// Bids heard from every agent (this one's included) over the last few steps; the step
    /// picks those of the round it resolves by their stamp.
    pub bids: &'a [Bids],
    /// Flags heard over the last few steps; the newest of each robot counts.
    pub flags: &'a [Flags],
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
    epoch: u32,
    assignment: Assignment,
    leader: LeaderState,
    /// Own pose: the last marker, carried forward by the commands while markers are missing.
    own: Option<Pose>,
    last_cmd: (f64, f64),
    motion: Option<FormationMotion>,
    /// Step at which the bids of the open assignment round were sent.
    round_step: Option<u64>,
}

impl Agent {
    pub fn new(cfg: AgentConfig) -> Self {
        let path = path(&cfg.waypoints, cfg.destination);
        let assignment = Assignment::new(cfg.shape, cfg.params.spacing_m);
        Self {
            cfg,
            path,
            epoch: 0,
            assignment,
            leader: LeaderState::default(),
            own: None,
            last_cmd: (0.0, 0.0),
            motion: None,
            round_step: None,
        }
    }

    pub fn assignment(&self) -> &Assignment {
        &self.assignment
    }

    pub fn step(&mut self, inp: &Inputs) -> Outputs {
        let me = self.cfg.robot;
        self.update_own_pose(inp.markers.get(me).copied().flatten());
        self.hear_flags(inp.flags);
        // A round is resolved `round_lag_steps` after its bids went out, from the bids stamped
        // with that step: every agent resolves the same rounds over the same bids.
        if let Some(sent) = self
            .round_step
            .filter(|&s| inp.step >= s + self.cfg.round_lag_steps)
        {
            self.assignment
                .resolve(&decode_bids(inp.bids, self.epoch, sent));
            self.round_step = None;
        }
        let seen = match self.own {
            Some(own) => sightings(
                me,
                own,
                inp.markers,
                &inp.scan,
                self.cfg.r_scan_m,
                self.cfg.radius_m,
            ),
            None => vec![],
        };
        let mut bids = None;
        // Rounds start on a grid of steps every agent knows, so agents that started a step
        // apart still bid in the same rounds.
        let on_grid = inp.step.is_multiple_of(self.cfg.round_lag_steps.max(1));
        if self.round_step.is_none() && on_grid && self.assignment.phase != Phase::Done {
            self.round_step = Some(inp.step);
            bids = self.make_bids(inp.step, &seen);
        }

        let mut status = Status {
            step: inp.step,
            robot: me as u16,
            epoch: self.epoch,
            shape: self.assignment.kind.code(),
            ..Status::default()
        };
        let (v, w) = self.control(&seen, &mut status);
        let (v, w) = self.cfg.limit(v, w);
        self.last_cmd = (v, w);
        status.v_mps = v;
        status.omega_radps = w;

        let mut flags = Flags {
            step: inp.step,
            robot: me as u16,
            epoch: self.epoch,
            ..Flags::default()
        };
        if self.is_leader() {
            if let Some(own) = self.own {
                flags.bits |= FLAG_LEADER;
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
        }
    }

    fn is_leader(&self) -> bool {
        self.assignment.leader() == Some(self.cfg.robot)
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

    fn hear_flags(&mut self, flags: &[Flags]) {
        let Some(fl) = self.assignment.leader() else {
            return;
        };
        if fl == self.cfg.robot {
            return;
        }
        let from_fl = flags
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

    fn make_bids(&self, step: u64, seen: &[Sighting]) -> Option<Bids> {
        let own = self.own?;
        let me = self.cfg.robot;
        let mut out = Bids {
            step,
            epoch: self.epoch,
            robot: me as u16,
            ..Bids::default()
        };
        let kind = self.assignment.kind;
        match self.assignment.phase {
            Phase::ElectLeader => {
                let d = own.p().distance(self.cfg.destination);
                out.push(BidEntry {
                    fp: 0,
                    shape: kind.code(),
                    _pad: 0,
                    cost_m: d as f32,
                });
            }
            Phase::Assigning if self.assignment.fp_of(me).is_none() => {
                for fp in self.assignment.open_fps() {
                    if let Some(cost) = bid_cost(&self.errors_to(fp, own, seen, 1.0)) {
                        out.push(BidEntry {
                            fp: fp as u16,
                            shape: kind.code(),
                            _pad: 0,
                            cost_m: cost as f32,
                        });
                    }
                }
            }
            _ => {}
        }
        (out.count > 0).then_some(out)
    }

    /// The error to `fp` from each of its LLs in sight, formation frame.
    fn errors_to(&self, fp: usize, own: Pose, seen: &[Sighting], scale: f64) -> Vec<FpError> {
        let beta = self.beta(own);
        self.assignment
            .lls_of(fp)
            .into_iter()
            .filter_map(|(ll, offset)| {
                let s = seen.iter().find(|s| s.robot == ll)?;
                Some(fp_error(body_to_formation(s.rel_m, beta), offset * scale))
            })
            .collect()
    }

    fn control(&mut self, seen: &[Sighting], status: &mut Status) -> (f64, f64) {
        let Some(own) = self.own else {
            return (0.0, 0.0);
        };
        let me = self.cfg.robot;
        let Some(fp) = self.assignment.fp_of(me) else {
            status.mode = MODE_UNASSIGNED;
            return (0.0, 0.0);
        };
        status.fp = fp as u16;
        status.mode = MODE_NORMAL;
        if fp == 0 {
            // The FL sets off once every FP has its robot.
            if self.assignment.phase != Phase::Done {
                return (0.0, 0.0);
            }
            return leader_cmd(
                &mut self.leader,
                own,
                &self.path,
                self.cfg.speed_mps,
                self.cfg.params.k_omega,
            );
        }
        let scale = 1.0;
        let lls = self.assignment.lls_of(fp);
        status.ll_count = lls.len() as u8;
        for (k, (r, o)) in lls.iter().enumerate().take(2) {
            status.lls[k] = *r as u16;
            status.offsets_m[k] = [o.x * scale, o.y * scale];
        }
        status.scale = scale;
        let errors = self.errors_to(fp, own, seen, scale);
        if errors.is_empty() {
            status.lost = 1;
            return (0.0, 0.0);
        }
        let to_fp = errors.iter().map(|e| e.to_fp_m).sum::<DVec2>() / errors.len() as f64;
        let err = FpError { to_fp_m: to_fp };
        status.d_error_m = err.d_error_m();
        let p = &self.cfg.params;
        let beta = self.beta(own);
        // The FP in the body frame: rotate back from the formation frame.
        let to_fp_body = DVec2::from_angle(beta).rotate(to_fp);
        let alpha = to_fp_body.y.atan2(to_fp_body.x);
        let v_ff = self.motion.map_or(0.0, |m| m.speed_mps);
        let v = velocity(err.e_forward_m(), alpha, beta, v_ff, p.k_v_mps, p.k_v_e0_m);
        let w = angular_velocity(alpha, beta, err.d_error_m(), p.r_dzone_m, p.k_omega);
        (v, w)
    }
}

/// The bids of epoch `epoch` sent at step `step`, as plain values; malformed entries dropped.
fn decode_bids(msgs: &[Bids], epoch: u32, step: u64) -> Vec<Bid> {
    let mut out = Vec::new();
    for m in msgs.iter().filter(|m| m.epoch == epoch && m.step == step) {
        for e in m.entries() {
            let Some(shape) = ShapeKind::from_code(e.shape) else {
                continue;
            };
            let cost = e.cost_m as f64;
            if cost.is_finite() && cost >= 0.0 {
                out.push(Bid {
                    robot: m.robot as usize,
                    shape,
                    fp: e.fp as usize,
                    cost_m: cost,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests;
