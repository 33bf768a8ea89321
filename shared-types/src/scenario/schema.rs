//! The scenario schema of `DESIGN.md`. Every length in m, angle in rad, time in s.

use crate::geometry::{polyline, Circle, Obstacles, Pose};
use crate::params::Params;
use crate::shape::ShapeKind;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// How world-sim advances time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Step k+1 once every live agent has answered step k (or its deadline passed).
    #[default]
    Lockstep,
    /// Step on the wall clock at dt.
    Realtime,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// Master seed: every noise source takes its own stream from it.
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default)]
    pub mode: Mode,
    /// Control period, s (0.02).
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    /// Limit of simulated time, s (150).
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Wall time a lockstep step waits for an agent that does not answer before its robot is
    /// stopped, s (5.0). Not in the contract. In realtime, an agent silent this long is stopped.
    #[serde(default = "default_deadline")]
    pub step_deadline_s: f64,
    #[serde(default)]
    pub robot: RobotSpec,
    #[serde(default)]
    pub laser: LaserSpec,
    #[serde(default)]
    pub tracker: TrackerSpec,
    #[serde(default)]
    pub formation: FormationSpec,
    #[serde(default)]
    pub params: Params,
    pub leader: LeaderSpec,
    #[serde(default)]
    pub robots: Vec<RobotStart>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    #[serde(default)]
    pub events: Vec<EventSpec>,
}

fn default_seed() -> u64 {
    1
}
fn default_dt() -> f64 {
    0.02
}
fn default_duration() -> f64 {
    150.0
}
fn default_deadline() -> f64 {
    5.0
}

/// Every robot (an eBug).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSpec {
    /// Body diameter, m (0.12).
    pub diameter_m: f64,
    /// Distance between the wheels, m (0.10).
    pub wheel_base_m: f64,
    /// Fastest wheel speed, m/s (0.25).
    pub max_wheel_speed_mps: f64,
}

impl Default for RobotSpec {
    fn default() -> Self {
        Self {
            diameter_m: 0.12,
            wheel_base_m: 0.10,
            max_wheel_speed_mps: 0.25,
        }
    }
}

impl RobotSpec {
    pub fn radius_m(&self) -> f64 {
        self.diameter_m / 2.0
    }
    /// Fastest turn in place, rad/s.
    pub fn max_omega_radps(&self) -> f64 {
        2.0 * self.max_wheel_speed_mps / self.wheel_base_m
    }
}

/// The (emulated) 360 deg laser range finder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LaserSpec {
    /// Beams per scan, evenly spread over 360 deg (360).
    pub beams: usize,
    /// Longest range, also R_scan, m (1.0).
    pub range_max_m: f64,
    /// Standard deviation of the range noise, m (0.002).
    pub range_noise_sd_m: f64,
}

impl Default for LaserSpec {
    fn default() -> Self {
        Self {
            beams: 360,
            range_max_m: 1.0,
            range_noise_sd_m: 0.002,
        }
    }
}

/// The overhead camera reading the robots' markers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerSpec {
    /// Camera frames per second (50).
    pub rate_hz: f64,
    /// Standard deviation of the position noise, per axis, m (0.002).
    pub position_noise_sd_m: f64,
    /// Standard deviation of the yaw noise, rad (0.01).
    pub yaw_noise_sd_rad: f64,
    /// Probability that a marker is missing from a frame (0).
    pub dropout_probability: f64,
    /// Delay from capture to delivery, s (0).
    pub latency_s: f64,
}

impl Default for TrackerSpec {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            position_noise_sd_m: 0.002,
            yaw_noise_sd_rad: 0.01,
            dropout_probability: 0.0,
            latency_s: 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FormationSpec {
    /// Starting shape.
    pub shape: ShapeKind,
    /// What morphing may choose from.
    pub shapes: Vec<ShapeKind>,
    /// The leader's cruise speed, m/s (0.07).
    pub speed_mps: f64,
    /// Where the formation goes; the FL is the robot nearest to it, m.
    pub destination: [f64; 2],
}

impl Default for FormationSpec {
    fn default() -> Self {
        Self {
            shape: ShapeKind::Equilateral,
            shapes: ShapeKind::ALL.to_vec(),
            speed_mps: 0.07,
            destination: [6.0, 0.0],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaderSpec {
    /// The FL's path, m; it ends at the destination.
    pub waypoints: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotStart {
    /// Starting pose [x m, y m, yaw rad].
    pub pose: [f64; 3],
}

impl RobotStart {
    pub fn pose(&self) -> Pose {
        Pose::new(self.pose[0], self.pose[1], self.pose[2])
    }
}

/// One obstacle: exactly one of the keys.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub polyline: Option<Vec<[f64; 2]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub funnel: Option<FunnelSpec>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub circle: Option<CircleSpec>,
}

/// Two walls symmetric about the line y = `center_y_m`: `mouth_width_m` apart at
/// `throat_x_m - throat_m/2 - taper_m`, closing linearly to `path_width_m` at the throat,
/// straight for `throat_m`, opening again to `mouth_width_m` over `taper_m`, and ending there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunnelSpec {
    pub throat_x_m: f64,
    pub path_width_m: f64,
    pub mouth_width_m: f64,
    pub taper_m: f64,
    pub throat_m: f64,
    /// Offset of the axis of symmetry, m (0).
    #[serde(default)]
    pub center_y_m: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleSpec {
    pub center: [f64; 2],
    pub radius_m: f64,
}

/// A failure injected at a simulated time: exactly one of `kill`, `spawn`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventSpec {
    /// Robot index whose agent process gets SIGKILL.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kill: Option<usize>,
    /// Pose [x, y, yaw] of a robot to add.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spawn: Option<[f64; 3]>,
    /// Simulated time, s.
    pub at_s: f64,
}

fn v(p: [f64; 2]) -> DVec2 {
    DVec2::new(p[0], p[1])
}

impl FunnelSpec {
    /// The two walls, upper first, as polylines of four points.
    pub fn walls(&self) -> [[DVec2; 4]; 2] {
        let x1 = self.throat_x_m - self.throat_m / 2.0;
        let x2 = self.throat_x_m + self.throat_m / 2.0;
        let (x0, x3) = (x1 - self.taper_m, x2 + self.taper_m);
        let (m, p) = (self.mouth_width_m / 2.0, self.path_width_m / 2.0);
        let c = self.center_y_m;
        let wall = |s: f64| {
            [
                DVec2::new(x0, c + s * m),
                DVec2::new(x1, c + s * p),
                DVec2::new(x2, c + s * p),
                DVec2::new(x3, c + s * m),
            ]
        };
        [wall(1.0), wall(-1.0)]
    }
}

impl ObstacleSpec {
    /// Appends this obstacle's segments and circles to `out`.
    pub fn add_to(&self, out: &mut Obstacles) {
        if let Some(pts) = &self.polyline {
            let pts: Vec<DVec2> = pts.iter().copied().map(v).collect();
            out.segments.extend(polyline(&pts));
        }
        if let Some(pts) = &self.polygon {
            let mut pts: Vec<DVec2> = pts.iter().copied().map(v).collect();
            if let Some(&first) = pts.first() {
                pts.push(first);
            }
            out.segments.extend(polyline(&pts));
        }
        if let Some(f) = &self.funnel {
            for wall in f.walls() {
                out.segments.extend(polyline(&wall));
            }
        }
        if let Some(c) = &self.circle {
            out.circles.push(Circle {
                center: v(c.center),
                radius_m: c.radius_m,
            });
        }
    }
}

impl Scenario {
    /// Every obstacle as segments and circles.
    pub fn obstacles(&self) -> Obstacles {
        let mut out = Obstacles::default();
        for o in &self.obstacles {
            o.add_to(&mut out);
        }
        out
    }

    /// Robots at the start.
    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    /// Most robots the run can hold: those at the start plus those spawned by events. Every
    /// process sizes its services from this, so all ask for the same limits.
    pub fn capacity(&self) -> usize {
        self.robots.len() + self.events.iter().filter(|e| e.spawn.is_some()).count()
    }

    /// The kills of the scenario's events: (step, robot), in order of step then robot.
    pub fn kill_steps(&self) -> Vec<(u64, usize)> {
        let mut k: Vec<(u64, usize)> = self
            .events
            .iter()
            .filter_map(|e| e.kill.map(|r| ((e.at_s / self.dt_s).round() as u64, r)))
            .collect();
        k.sort_unstable();
        k
    }

    /// The robots the events add: (step, robot index, pose), in the order they join. They
    /// are numbered after the robots at the start, in the order of their times (then of the
    /// events).
    pub fn spawn_steps(&self) -> Vec<(u64, usize, Pose)> {
        let mut due: Vec<(u64, usize, Pose)> = self
            .events
            .iter()
            .enumerate()
            .filter_map(|(j, e)| {
                e.spawn.map(|p| {
                    let step = (e.at_s / self.dt_s).round() as u64;
                    (step, j, Pose::new(p[0], p[1], p[2]))
                })
            })
            .collect();
        due.sort_by_key(|&(k, j, _)| (k, j));
        due.into_iter()
            .enumerate()
            .map(|(n, (k, _, p))| (k, self.robots.len() + n, p))
            .collect()
    }

    /// Steps in `duration_s`.
    pub fn max_steps(&self) -> u64 {
        (self.duration_s / self.dt_s).ceil() as u64
    }

    pub fn destination(&self) -> DVec2 {
        v(self.formation.destination)
    }

    pub fn waypoints(&self) -> Vec<DVec2> {
        self.leader.waypoints.iter().copied().map(v).collect()
    }

    /// The scenario as TOML, every default written out: what the processes of a run read.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }
}
