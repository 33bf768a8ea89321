//! `tracker/markers`: the tracker to every agent: what the overhead camera read.

use crate::MAX_ROBOTS;
use iceoryx2::prelude::ZeroCopySend;

/// One marker detection.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Marker {
    /// Position, m, and heading, rad (world frame), with noise.
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Non-zero if the marker was detected in this frame.
    pub valid: u8,
    pub _pad: [u8; 7],
}

/// The detections delivered as of step `step`; `markers[i]` is robot i's marker.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Markers {
    pub step: u64,
    /// When the frame was captured, s of simulated time.
    pub capture_t_s: f64,
    pub count: u32,
    pub _pad: u32,
    pub markers: [Marker; MAX_ROBOTS],
}

impl Default for Markers {
    fn default() -> Self {
        Self {
            step: 0,
            capture_t_s: 0.0,
            count: 0,
            _pad: 0,
            markers: [Marker::default(); MAX_ROBOTS],
        }
    }
}

const _: () = assert!(core::mem::size_of::<Marker>() == 32);
const _: () = assert!(core::mem::size_of::<Markers>() == 24 + 32 * MAX_ROBOTS);
