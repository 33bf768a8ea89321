//! `robot/<i>/scan`: world-sim to agent i, laid out as `sensor_msgs/LaserScan`.

use crate::MAX_BEAMS;
use iceoryx2::prelude::ZeroCopySend;

/// One 360 deg laser scan of step `step`, in the robot's body frame (x forward, y left).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Scan {
    pub step: u64,
    /// Simulated time of the scan, s.
    pub t_s: f64,
    /// Angle of beam 0, rad (-pi).
    pub angle_min_rad: f32,
    /// Angle between beams, rad (2 pi / beams).
    pub angle_increment_rad: f32,
    /// Shortest range reported, m.
    pub range_min_m: f32,
    /// Longest range, m (R_scan).
    pub range_max_m: f32,
    /// Beams in use (`ranges_m[0..beams]`).
    pub beams: u32,
    /// Non-zero on the last message of a run.
    pub end: u32,
    /// Range of each beam, m; +inf for no return within range_max_m.
    pub ranges_m: [f32; MAX_BEAMS],
}

impl Default for Scan {
    fn default() -> Self {
        Self {
            step: 0,
            t_s: 0.0,
            angle_min_rad: -core::f32::consts::PI,
            angle_increment_rad: 0.0,
            range_min_m: 0.0,
            range_max_m: 0.0,
            beams: 0,
            end: 0,
            ranges_m: [f32::INFINITY; MAX_BEAMS],
        }
    }
}

impl Scan {
    /// The beams in use.
    pub fn ranges(&self) -> &[f32] {
        &self.ranges_m[..(self.beams as usize).min(MAX_BEAMS)]
    }
    /// Body-frame angle of beam `i`, rad.
    pub fn angle_of(&self, i: usize) -> f64 {
        self.angle_min_rad as f64 + i as f64 * self.angle_increment_rad as f64
    }
}

const _: () = assert!(core::mem::size_of::<Scan>() == 40 + 4 * MAX_BEAMS);
