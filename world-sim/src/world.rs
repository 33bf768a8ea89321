//! The world's state and [`step`], which advances it by one dt.

use crate::contacts::{self, Bodies, Resolution};
use crate::kinematics::{self, DriveLimits};
use crate::lidar::{self, LaserParams};
use glam::DVec2;
use shared_types::geometry::{wrap_angle, Obstacles, Pose};
use shared_types::msg::world_to_observers::{
    CONTACT_NONE, CONTACT_OBSTACLE, CONTACT_ROBOT, SLOT_ACTIVE, SLOT_EMPTY, SLOT_STOPPED,
};

/// What the world is made of, fixed for a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldParams {
    /// Step, s.
    pub dt_s: f64,
    /// Every robot's body radius, m.
    pub robot_radius_m: f64,
    /// Every robot's wheels.
    pub drive: DriveLimits,
}

impl Default for WorldParams {
    /// 0.02 s steps, 0.06 m robots, default wheels.
    fn default() -> Self {
        Self {
            dt_s: 0.02,
            robot_radius_m: 0.06,
            drive: DriveLimits::default(),
        }
    }
}

/// One robot's true state after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// Pose, m and rad (world frame).
    pub pose: Pose,
    /// Speed actually driven in the last step, along the heading, m/s.
    pub v_mps: f64,
    /// Turn rate actually driven in the last step, rad/s.
    pub omega_radps: f64,
    /// `SLOT_ACTIVE` (drives) or `SLOT_STOPPED` (stands still, still an obstacle).
    pub slot: u8,
    /// What it touches after the last step: `CONTACT_*` bits.
    pub contact: u8,
    /// Contacts that began in the last step: `CONTACT_*` bits.
    pub new_contact: u8,
}

impl RobotState {
    fn at(pose: Pose) -> Self {
        Self {
            pose: Pose::new(pose.x, pose.y, wrap_angle(pose.yaw)),
            v_mps: 0.0,
            omega_radps: 0.0,
            slot: SLOT_ACTIVE,
            contact: CONTACT_NONE,
            new_contact: CONTACT_NONE,
        }
    }
}

/// Every robot and obstacle, and the contacts so far.
#[derive(Clone, Debug, Default)]
pub struct World {
    /// Steps taken.
    pub step: u64,
    /// Robot i is `robots[i]`; robots are never removed.
    pub robots: Vec<RobotState>,
    pub obstacles: Obstacles,
    /// Contacts begun since the start: one per robot that starts touching obstacles, one per
    /// pair of robots that starts touching.
    pub contacts_total: u64,
    /// Whether each pair touched after the last step, by [`contacts::pair_index`].
    pair_touching: Vec<bool>,
    /// What the contacts of the last step took.
    resolution: Resolution,
    /// Scratch of [`step`], kept to avoid allocating every step.
    before: Vec<Pose>,
    prev: Vec<DVec2>,
    pos: Vec<DVec2>,
    movable: Vec<bool>,
    /// The robots' poses and presence as slices, for [`lidar::cast_scan`].
    poses: Vec<Pose>,
    present: Vec<bool>,
}

impl World {
    /// A world with an active robot at each of `poses` (yaw wrapped), none touching anything yet:
    /// a robot that starts in contact counts it in its first step.
    pub fn new(poses: &[Pose], obstacles: Obstacles) -> World {
        let mut w = World {
            obstacles,
            ..World::default()
        };
        for p in poses {
            w.add_robot(*p);
        }
        w
    }

    /// Adds an active robot at `pose`; its index.
    pub fn add_robot(&mut self, pose: Pose) -> usize {
        self.robots.push(RobotState::at(pose));
        self.pair_touching
            .resize(contacts::pair_count(self.robots.len()), false);
        self.sync_views();
        self.robots.len() - 1
    }

    /// Stops robot `i` (an index out of range is ignored): it no longer moves, and stays in the
    /// world as an obstacle that nothing can push.
    pub fn stop_robot(&mut self, i: usize) {
        if let Some(r) = self.robots.get_mut(i) {
            r.slot = SLOT_STOPPED;
            r.v_mps = 0.0;
            r.omega_radps = 0.0;
        }
        self.sync_views();
    }

    /// Simulated time after `step` steps of `dt_s`, s.
    pub fn t_s(&self, dt_s: f64) -> f64 {
        self.step as f64 * dt_s
    }

    /// Every robot's pose, as of the last change made through this API.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// Whether each robot is physically there (active or stopped).
    pub fn present(&self) -> &[bool] {
        &self.present
    }

    /// What resolving the contacts of the last step took (passes, robots put back).
    pub fn last_resolution(&self) -> Resolution {
        self.resolution
    }

    /// Refreshes [`World::poses`] and [`World::present`] after `robots` was edited by hand.
    pub fn sync_views(&mut self) {
        self.poses.clear();
        self.poses.extend(self.robots.iter().map(|r| r.pose));
        self.present.clear();
        self.present
            .extend(self.robots.iter().map(|r| r.slot != SLOT_EMPTY));
    }

    /// Robot `me`'s true scan: [`lidar::cast_scan`] against this world.
    pub fn cast_scan(&self, me: usize, params: &WorldParams, laser: &LaserParams, out: &mut [f32]) {
        let r = params.robot_radius_m;
        lidar::cast_scan(
            me,
            &self.poses,
            &self.present,
            r,
            &self.obstacles,
            laser,
            out,
        );
    }
}

/// Advances `world` by `params.dt_s`: every active robot drives `cmds[i]` = (v m/s, omega
/// rad/s), limited by its wheels (a missing entry is (0, 0)); then contacts are resolved so
/// that nothing overlaps, and counted. A dt that is not finite and positive moves nothing.
pub fn step(world: &mut World, params: &WorldParams, cmds: &[(f64, f64)]) {
    let dt = if params.dt_s.is_finite() && params.dt_s > 0.0 {
        params.dt_s
    } else {
        0.0
    };
    let n = world.robots.len();
    // `robots` is public: size the pair table from it rather than trust add_robot was used.
    world.pair_touching.resize(contacts::pair_count(n), false);
    world.before.clear();
    world.prev.clear();
    world.pos.clear();
    world.movable.clear();
    for (i, r) in world.robots.iter_mut().enumerate() {
        let active = r.slot == SLOT_ACTIVE;
        world.before.push(r.pose);
        world.prev.push(r.pose.p());
        world.movable.push(active);
        if active {
            let (v, w) = cmds.get(i).copied().unwrap_or((0.0, 0.0));
            let (v, w) = kinematics::limit(v, w, &params.drive);
            r.pose = kinematics::integrate(r.pose, v, w, dt);
        }
        world.pos.push(r.pose.p());
    }

    let bodies = Bodies {
        pos: &mut world.pos,
        prev: &world.prev,
        movable: &world.movable,
    };
    world.resolution = contacts::resolve(bodies, params.robot_radius_m, &world.obstacles);

    for (i, r) in world.robots.iter_mut().enumerate() {
        (r.pose.x, r.pose.y) = (world.pos[i].x, world.pos[i].y);
        (r.v_mps, r.omega_radps) = driven(&world.before[i], &r.pose, dt);
    }
    count_contacts(world, params.robot_radius_m, n);
    world.step += 1;
    world.sync_views();
}

/// The (v m/s, omega rad/s) that took a robot from `a` to `b` in `dt` s: the inverse of
/// [`kinematics::integrate`], so a free robot reports its command and a blocked one less.
fn driven(a: &Pose, b: &Pose, dt: f64) -> (f64, f64) {
    if dt <= 0.0 {
        return (0.0, 0.0);
    }
    let dyaw = wrap_angle(b.yaw - a.yaw);
    let along = (b.p() - a.p()).dot(DVec2::from_angle(a.yaw + dyaw / 2.0));
    // The chord of an arc is sinc(dyaw / 2) of its length.
    let sinc = kinematics::sinc(dyaw / 2.0);
    let v = if sinc > 1e-6 { along / sinc } else { along };
    (v / dt, dyaw / dt)
}

/// Sets every robot's contact bits after a step and counts the contacts that began.
fn count_contacts(world: &mut World, radius_m: f64, n: usize) {
    for r in world.robots.iter_mut() {
        let was = r.contact & CONTACT_OBSTACLE != 0;
        let now = contacts::touches_obstacle(r.pose.p(), radius_m, &world.obstacles);
        r.contact = if now { CONTACT_OBSTACLE } else { CONTACT_NONE };
        r.new_contact = CONTACT_NONE;
        if now && !was {
            r.new_contact = CONTACT_OBSTACLE;
            world.contacts_total += 1;
        }
    }
    for j in 1..n {
        for i in 0..j {
            let k = contacts::pair_index(i, j);
            let now = contacts::touch(world.pos[i], world.pos[j], radius_m);
            let began = now && !world.pair_touching[k];
            world.pair_touching[k] = now;
            for r in [i, j] {
                let r = &mut world.robots[r];
                if now {
                    r.contact |= CONTACT_ROBOT;
                }
                if began {
                    r.new_contact |= CONTACT_ROBOT;
                }
            }
            world.contacts_total += u64::from(began);
        }
    }
}

#[cfg(test)]
mod tests;
