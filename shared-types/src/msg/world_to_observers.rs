//! `world/truth`: world-sim to the tracker and the launcher. Never read by an agent.

use crate::MAX_ROBOTS;
use iceoryx2::prelude::ZeroCopySend;

/// The robot's slot is unused.
pub const SLOT_EMPTY: u8 = 0;
/// The robot's agent answers; it drives.
pub const SLOT_ACTIVE: u8 = 1;
/// The robot's agent stopped answering: it stands still and stays in the world.
pub const SLOT_STOPPED: u8 = 2;

/// Not touching anything.
pub const CONTACT_NONE: u8 = 0;
/// Touching a wall or pillar.
pub const CONTACT_OBSTACLE: u8 = 1;
/// Touching another robot.
pub const CONTACT_ROBOT: u8 = 2;

/// One robot's true state at a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct RobotTruth {
    /// Pose, m and rad (world frame).
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Velocity actually driven in the last step, m/s and rad/s.
    pub v_mps: f64,
    pub omega_radps: f64,
    /// [`SLOT_EMPTY`], [`SLOT_ACTIVE`] or [`SLOT_STOPPED`].
    pub slot: u8,
    /// What the robot touches after this step: `CONTACT_*` bits.
    pub contact: u8,
    /// Contacts that began in this step: `CONTACT_*` bits.
    pub new_contact: u8,
    pub _pad: [u8; 5],
}

/// Every robot's true pose at step `step`.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Truth {
    pub step: u64,
    /// Simulated time, s.
    pub t_s: f64,
    /// Robots in use (slots `0..count`).
    pub count: u32,
    /// Set on the last message of a run.
    pub end: u32,
    /// Contacts begun so far (a pair of robots touching counts once), as world-sim counts them.
    pub contacts_total: u64,
    /// Realtime: commands so far that missed their step's deadline (an active robot's
    /// command for step k not in when step k ended: it drove its last one); 0 in lockstep.
    pub missed_commands_total: u64,
    /// Realtime: steps so far whose scans went out after the step had ended (world-sim
    /// itself behind the clock); 0 in lockstep.
    pub late_steps_total: u64,
    /// Realtime: how far simulated time has fallen behind the wall clock so far, s (each late
    /// step's overrun: the clock goes on from the late step's start); 0 in lockstep.
    pub behind_wall_clock_s: f64,
    pub robots: [RobotTruth; MAX_ROBOTS],
}

impl Default for Truth {
    fn default() -> Self {
        Self {
            step: 0,
            t_s: 0.0,
            count: 0,
            end: 0,
            contacts_total: 0,
            missed_commands_total: 0,
            late_steps_total: 0,
            behind_wall_clock_s: 0.0,
            robots: [RobotTruth::default(); MAX_ROBOTS],
        }
    }
}

const _: () = assert!(core::mem::size_of::<RobotTruth>() == 48);
const _: () = assert!(core::mem::size_of::<Truth>() == 56 + 48 * MAX_ROBOTS);
