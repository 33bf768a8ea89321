//! What an agent knows before the run starts: its own robot, the parameters, the mission.

use glam::DVec2;
use shared_types::params::Params;
use shared_types::scenario::{Mode, Scenario};
use shared_types::services::Run;
use shared_types::shape::ShapeKind;

/// Robots that close rounds at the same step in realtime: all of them up to
/// [`ROUND_TURNS_BEYOND`], beyond it at most this many (see [`AgentConfig::round_turns`]).
pub const ROUND_GROUP: usize = 64;
/// Up to this many robots every agent closes rounds at every step in realtime: 128 agents
/// at 50 Hz missed no deadline with or without turns (an 8 s run each), and 2 turns made
/// their election take 1.34 s instead of 0.66 s.
pub const ROUND_TURNS_BEYOND: usize = 128;

/// The agent's fixed configuration, taken from the scenario.
#[derive(Clone, Debug)]
pub struct AgentConfig {
    /// This robot's index (its marker id).
    pub robot: usize,
    /// Robots in the run at the start: the leader election waits for all of them.
    pub robots: usize,
    pub params: Params,
    /// Control period, s.
    pub dt_s: f64,
    /// Robot body radius, m.
    pub radius_m: f64,
    /// Wheel base, m, and fastest wheel speed, m/s: the limits of a command.
    pub wheel_base_m: f64,
    pub max_wheel_speed_mps: f64,
    /// R_scan: how far the robot senses others and obstacles, m.
    pub r_scan_m: f64,
    /// The formation's destination and the FL's waypoints, m.
    pub destination: DVec2,
    pub waypoints: Vec<DVec2>,
    /// The starting shape, the shapes morphing may choose from, and the cruise speed, m/s.
    pub shape: ShapeKind,
    pub shapes: Vec<ShapeKind>,
    pub speed_mps: f64,
    /// Steps an assignment round waits at most for every answer: 1 in lockstep (every answer
    /// of a step is delivered before the next); in realtime as long as a live member may stay
    /// silent ([`AgentConfig::silence_limit_steps`]: one that lags that far is taken for
    /// failed anyway), so that an agent the machine keeps waiting does not miss the round.
    pub round_timeout_steps: u64,
    /// In realtime beyond [`ROUND_TURNS_BEYOND`] robots, agents take turns to close rounds:
    /// agent i only at the steps `k` with `k % round_turns == round_turn` (i % round_turns),
    /// so that at each step only one turn's agents (at most [`ROUND_GROUP`]) take in a round's
    /// answers. 1 (every step) in lockstep and up to 128 robots; 4 at 256 robots. A round
    /// then takes `round_turns` steps: a 256-robot election 3.9 s instead of 1.0 s at 50 Hz.
    /// Why: at 256 robots an election step cost the agents 2.0-2.6 times a step after it
    /// (1.2-1.4 CPUs against 0.5-0.6, at 25 Hz), more than two CPUs have at 50 Hz; taking in
    /// a round's 40 answers from 256 publishers was most of it (1.5 us an answer, 0.15 us a
    /// look at a publisher).
    pub round_turns: u64,
    /// This agent's turn, `0..round_turns`.
    pub round_turn: u64,
    /// Angle between laser beams, rad: the step of the escape search.
    pub beam_resolution_rad: f64,
    /// A member whose flags have not been heard for this many steps has failed: 25 (0.5 s at
    /// 50 Hz) in lockstep, and 2 more than a robot's flags period where that is longer (34 at
    /// 256 robots, whose flags come every 32 steps); 40 (0.8 s) in realtime if its agent is
    /// known to have ended (see `silence_limit_steps`). Either way within the 1 s a rebuild
    /// must start by after a robot's agent is killed (at 256 agents in realtime, 5 s: see
    /// `silence_limit_steps`).
    pub heartbeat_loss_steps: u64,
    /// In realtime, a member silent for `heartbeat_loss_steps` has failed only once its agent
    /// is known to have ended (its flags publisher left, `Inputs::departed`), or once it has
    /// been silent this long: `step_deadline_s` (5 s), when world-sim stops its robot. With
    /// hundreds of agent processes on a few cores a live agent falls a second or more behind
    /// (at 256 agents and 50 Hz they took each other for failed, by the dozen, and the
    /// formation was never assigned). In lockstep, where a live agent is never silent, the
    /// same as `heartbeat_loss_steps`. (iceoryx2's clean-up of a dead node, which makes its
    /// ports leave, took 13.6 s at 256 agents: there a killed one is found at this limit.)
    pub silence_limit_steps: u64,
}

impl AgentConfig {
    pub fn from_scenario(s: &Scenario, robot: usize) -> Self {
        // A robot's flags come every `flag_turns` steps (32 at 256 robots) and are heard a step
        // later: a shorter heartbeat would take every robot for failed in turn.
        let flag_turns = Run::new("", s.capacity()).flag_turns() as u64;
        let heartbeat_loss_steps = match s.mode {
            Mode::Lockstep => 25,
            Mode::Realtime => 40,
        }
        .max(flag_turns + 2);
        let silence_limit_steps = match s.mode {
            Mode::Lockstep => heartbeat_loss_steps,
            Mode::Realtime => {
                ((s.step_deadline_s / s.dt_s).ceil() as u64).max(heartbeat_loss_steps)
            }
        };
        let round_turns = match s.mode {
            Mode::Realtime if s.capacity() > ROUND_TURNS_BEYOND => {
                s.capacity().div_ceil(ROUND_GROUP) as u64
            }
            _ => 1,
        };
        Self {
            robot,
            robots: s.robot_count(),
            params: s.params.clone(),
            dt_s: s.dt_s,
            radius_m: s.robot.radius_m(),
            wheel_base_m: s.robot.wheel_base_m,
            max_wheel_speed_mps: s.robot.max_wheel_speed_mps,
            r_scan_m: s.laser.range_max_m,
            destination: s.destination(),
            waypoints: s.waypoints(),
            shape: s.formation.shape,
            shapes: s.formation.shapes.clone(),
            beam_resolution_rad: core::f64::consts::TAU / s.laser.beams as f64,
            speed_mps: s.formation.speed_mps,
            round_timeout_steps: match s.mode {
                Mode::Lockstep => 1,
                Mode::Realtime => silence_limit_steps,
            },
            round_turns,
            round_turn: robot as u64 % round_turns,
            heartbeat_loss_steps,
            silence_limit_steps,
        }
    }

    /// Fastest turn in place, rad/s.
    pub fn max_omega_radps(&self) -> f64 {
        2.0 * self.max_wheel_speed_mps / self.wheel_base_m
    }

    /// Whether a round waits for every expected answer (realtime), rather than closing at the
    /// next step whoever answered (lockstep): only then is an answer without a bid of use.
    pub fn rounds_wait_for_answers(&self) -> bool {
        self.round_timeout_steps > 1
    }

    /// Clamps a command into the wheel limits (keeping the curve) and to finite values.
    pub fn limit(&self, v_mps: f64, omega_radps: f64) -> (f64, f64) {
        if !v_mps.is_finite() || !omega_radps.is_finite() {
            return (0.0, 0.0);
        }
        let half = omega_radps * self.wheel_base_m / 2.0;
        let fastest = (v_mps - half).abs().max((v_mps + half).abs());
        let k = if fastest > self.max_wheel_speed_mps {
            self.max_wheel_speed_mps / fastest
        } else {
            1.0
        };
        (v_mps * k, omega_radps * k)
    }
}
