//! What the robot senses. Other robots: the tracker's markers within R_scan and in line of
//! sight, turned into relative distance and angle (the paper's emulated laser range finder).
//! Line of sight is judged by the robot's own scan: the beam towards a robot must reach it.

use glam::DVec2;
use shared_types::geometry::{wrap_angle, Pose};

/// A scan as the agent reads it (`sensor_msgs/LaserScan` layout), body frame.
#[derive(Clone, Copy, Debug)]
pub struct ScanView<'a> {
    /// Angle of beam 0, rad.
    pub angle_min_rad: f64,
    /// Angle between beams, rad.
    pub angle_increment_rad: f64,
    /// Range of each beam, m; +inf for no return. NaN is read as no information.
    pub ranges_m: &'a [f32],
}

impl ScanView<'_> {
    /// The beam nearest to body-frame angle `a`, if the scan has beams.
    pub fn beam_at(&self, a: f64) -> Option<usize> {
        let n = self.ranges_m.len();
        let usable = self.angle_increment_rad.is_finite() && self.angle_increment_rad > 0.0;
        if n == 0 || !usable {
            return None;
        }
        let i = ((wrap_angle(a - self.angle_min_rad).rem_euclid(core::f64::consts::TAU))
            / self.angle_increment_rad)
            .round();
        Some((i as usize) % n)
    }
}

/// Another robot in sight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sighting {
    pub robot: usize,
    /// Where it is in this robot's body frame, m.
    pub rel_m: DVec2,
}

impl Sighting {
    /// Distance to its centre, m.
    pub fn range_m(&self) -> f64 {
        self.rel_m.length()
    }
    /// Bearing in the body frame, rad.
    pub fn bearing_rad(&self) -> f64 {
        self.rel_m.y.atan2(self.rel_m.x)
    }
}

/// How much shorter than the distance to a robot's surface a beam may read and still count as
/// reaching it, m: range noise plus marker noise.
const LOS_SLACK_M: f64 = 0.03;

/// The robots in sight of `own` (sorted by robot index): markers (world frame, `None` for
/// missing) within `r_scan_m` whose beam in `scan` is not cut short by something nearer.
pub fn sightings(
    me: usize,
    own: Pose,
    markers: &[Option<Pose>],
    scan: &ScanView,
    r_scan_m: f64,
    radius_m: f64,
) -> Vec<Sighting> {
    let mut out = Vec::new();
    for (j, m) in markers.iter().enumerate() {
        let Some(m) = m else { continue };
        if j == me || !(m.x.is_finite() && m.y.is_finite()) {
            continue;
        }
        let rel_m = own.to_body(m.p() - own.p());
        let range = rel_m.length();
        // NaN ranges fail this too.
        if range.is_nan() || range > r_scan_m {
            continue;
        }
        let s = Sighting { robot: j, rel_m };
        let blocked = scan.beam_at(s.bearing_rad()).is_some_and(|b| {
            let r = scan.ranges_m[b] as f64;
            r < range - radius_m - LOS_SLACK_M
        });
        if !blocked {
            out.push(s);
        }
    }
    out
}

/// A marker as a pose, if it is valid and finite.
pub fn marker_pose(x: f64, y: f64, yaw: f64, valid: bool) -> Option<Pose> {
    (valid && x.is_finite() && y.is_finite() && yaw.is_finite())
        .then(|| Pose::new(x, y, wrap_angle(yaw)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(ranges: &[f32]) -> ScanView<'_> {
        ScanView {
            angle_min_rad: -core::f64::consts::PI,
            angle_increment_rad: core::f64::consts::TAU / ranges.len() as f64,
            ranges_m: ranges,
        }
    }

    #[test]
    fn beam_lookup() {
        let r = [f32::INFINITY; 360];
        let s = scan(&r);
        assert_eq!(s.beam_at(0.0), Some(180));
        assert_eq!(s.beam_at(-core::f64::consts::PI), Some(0));
        assert_eq!(s.beam_at(core::f64::consts::FRAC_PI_2), Some(270));
        assert_eq!(s.beam_at(core::f64::consts::PI - 0.001), Some(0));
    }

    #[test]
    fn robots_in_range_and_in_sight_are_seen_in_the_body_frame() {
        let r = [f32::INFINITY; 360];
        let own = Pose::new(1.0, 1.0, core::f64::consts::FRAC_PI_2);
        let markers = [
            Some(own),
            Some(Pose::new(1.0, 1.5, 0.0)),
            Some(Pose::new(3.0, 1.0, 0.0)),
        ];
        let seen = sightings(0, own, &markers, &scan(&r), 1.0, 0.06);
        assert_eq!(seen.len(), 1, "robot 2 is 2 m away, beyond R_scan");
        assert_eq!(seen[0].robot, 1);
        // 0.5 m ahead of a robot facing +y.
        assert!((seen[0].rel_m - DVec2::new(0.5, 0.0)).length() < 1e-12);
        assert!((seen[0].range_m() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_robot_behind_an_obstacle_is_not_seen() {
        let mut r = [f32::INFINITY; 360];
        let own = Pose::new(0.0, 0.0, 0.0);
        let markers = [
            Some(own),
            Some(Pose::new(0.8, 0.0, 0.0)),
            Some(Pose::new(0.0, 0.8, 0.0)),
        ];
        r[180] = 0.3; // a wall 0.3 m straight ahead
        r[270] = 0.74; // the beam to the left reaches robot 2's surface
        let seen = sightings(0, own, &markers, &scan(&r), 1.0, 0.06);
        assert_eq!(seen.iter().map(|s| s.robot).collect::<Vec<_>>(), vec![2]);
    }

    #[test]
    fn bad_markers_are_ignored() {
        let r = [f32::INFINITY; 360];
        let own = Pose::default();
        let markers = [Some(own), Some(Pose::new(f64::NAN, 0.0, 0.0)), None];
        assert!(sightings(0, own, &markers, &scan(&r), 1.0, 0.06).is_empty());
        assert_eq!(marker_pose(f64::INFINITY, 0.0, 0.0, true), None);
        assert_eq!(marker_pose(0.0, 0.0, 0.0, false), None);
    }
}
