//! `agent/<i>/status`: agent i to the launcher only (telemetry; no agent reads it).

use iceoryx2::prelude::ZeroCopySend;

/// No FP, no LL.
pub const NONE: u16 = u16::MAX;

/// What the agent is doing.
pub const MODE_NORMAL: u8 = 0;
pub const MODE_AVOIDING: u8 = 1;
pub const MODE_WALL_FOLLOWING: u8 = 2;
pub const MODE_ESCAPING: u8 = 3;
/// Waiting for its FP assignment.
pub const MODE_UNASSIGNED: u8 = 4;

/// The agent's state at step `step`, after its control step.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Status {
    pub step: u64,
    pub robot: u16,
    /// Its FP, or [`NONE`]; FP 0 is the formation leader's.
    pub fp: u16,
    /// Robots that are its LLs, or [`NONE`].
    pub lls: [u16; 2],
    pub epoch: u32,
    /// [`crate::shape::ShapeKind::code`] of the current shape.
    pub shape: u8,
    /// `MODE_*`.
    pub mode: u8,
    /// Number of LLs in use (0 to 2).
    pub ll_count: u8,
    /// Non-zero when none of its LLs is in sight (the formation is broken).
    pub lost: u8,
    /// Non-zero when its scan shows an obstacle (not a robot) within R_scan.
    pub sees_obstacle: u8,
    /// Rebuilds of the formation so far, and the FP the last one started from ([`NONE`]).
    pub rebuilds: u8,
    pub rebuild_from_fp: u16,
    /// The robot the last rebuild was for ([`NONE`]), and 1 if it joined, 0 if it failed.
    pub rebuild_robot: u16,
    pub rebuild_joined: u8,
    pub _pad: u8,
    /// The constraint to each LL: the FP's offset from it, formation frame, current scale, m.
    pub offsets_m: [[f64; 2]; 2],
    /// Current scale of the constraints (K_scale_min to 1).
    pub scale: f64,
    /// The agent's own estimate of d_error, m.
    pub d_error_m: f64,
    /// The command sent, m/s and rad/s.
    pub v_mps: f64,
    pub omega_radps: f64,
}

impl Default for Status {
    fn default() -> Self {
        Self {
            step: 0,
            robot: 0,
            fp: NONE,
            lls: [NONE; 2],
            epoch: 0,
            shape: 0,
            mode: MODE_UNASSIGNED,
            ll_count: 0,
            lost: 0,
            sees_obstacle: 0,
            rebuilds: 0,
            rebuild_from_fp: NONE,
            rebuild_robot: NONE,
            rebuild_joined: 0,
            _pad: 0,
            offsets_m: [[0.0; 2]; 2],
            scale: 1.0,
            d_error_m: 0.0,
            v_mps: 0.0,
            omega_radps: 0.0,
        }
    }
}

const _: () = assert!(core::mem::size_of::<Status>() == 96);
