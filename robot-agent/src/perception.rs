//! What the robot senses. Other robots: the tracker's markers within R_scan and in line of
//! sight, turned into relative distance and angle (the paper's emulated laser range finder).
//! Line of sight is judged by the robot's own scan: the beam towards a robot must reach it.

use glam::DVec2;
use shared_types::geometry::{rem_tau, wrap_angle, Pose};
use shared_types::msg::world_to_agent::Scan;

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

impl<'a> ScanView<'a> {
    /// The view of scan message `s`.
    pub fn of(s: &'a Scan) -> Self {
        Self {
            angle_min_rad: s.angle_min_rad as f64,
            angle_increment_rad: s.angle_increment_rad as f64,
            ranges_m: s.ranges(),
        }
    }

    /// The beam nearest to body-frame angle `a`, if the scan has beams.
    pub fn beam_at(&self, a: f64) -> Option<usize> {
        let n = self.ranges_m.len();
        let usable = self.angle_increment_rad.is_finite() && self.angle_increment_rad > 0.0;
        if n == 0 || !usable {
            return None;
        }
        let i = (rem_tau(wrap_angle(a - self.angle_min_rad)) / self.angle_increment_rad).round();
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
        let d = m.p() - own.p();
        // Far beyond R_scan (most robots of a large swarm): no need to turn it into the body
        // frame. The margin keeps the exact test below the one that decides.
        if d.length_squared() > (r_scan_m + 0.01) * (r_scan_m + 0.01) {
            continue;
        }
        let rel_m = own.to_body(d);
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

/// Something the scan returns: the nearest point of a run of neighbouring beams.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// Bearing of its nearest point in the body frame, rad (0 ahead, counter-clockwise).
    pub bearing_rad: f64,
    /// Distance from the robot's surface to its nearest point, m (the paper's d_object).
    pub distance_m: f64,
    /// It is another robot (its nearest point lies on a robot in sight), not an obstacle.
    pub is_robot: bool,
}

impl Object {
    /// An obstacle (not a robot) at `bearing_deg` degrees, `distance_m` from the surface.
    pub fn obstacle_at(bearing_deg: f64, distance_m: f64) -> Self {
        Object {
            bearing_rad: bearing_deg.to_radians(),
            distance_m,
            is_robot: false,
        }
    }
}

/// Neighbouring beams whose ranges differ by more than this belong to different objects, m.
const OBJECT_GAP_M: f64 = 0.05;
/// A return this close to a robot's disc is that robot, m (marker and range noise).
const ROBOT_SLACK_M: f64 = 0.03;

/// The objects in `scan` within `range_m` of the robot's centre: runs of neighbouring beams
/// with finite returns, split further at every prominent corner that points away from the
/// robot (an inside corner, a pocket), each piece represented by its nearest point, in order
/// of bearing. So a flat wall is one object, a U-shaped pocket three. Returns that lie on a
/// robot in `seen` make that object a robot. NaN and infinite ranges are no return.
pub fn objects(scan: &ScanView, seen: &[Sighting], radius_m: f64, range_m: f64) -> Vec<Object> {
    let n = scan.ranges_m.len();
    let hit = |i: usize| {
        let r = scan.ranges_m[i] as f64;
        (r.is_finite() && r <= range_m).then_some(r)
    };
    let mut out = Vec::new();
    // Start at a beam with no return (or a jump) so that no run is split by the wrap-around.
    let start = (0..n).find(|&i| hit(i).is_none()).unwrap_or(0);
    // Taken beam by beam, not from a list of the run's beams: that list, sized for the
    // longest run, was most of an agent's allocations a step.
    let mut run = Facets::default();
    let mut prev: Option<f64> = None;
    for k in 0..=n {
        // Not `(start + k) % n`: a division a beam was a tenth of this loop.
        let i = if start + k < n {
            start + k
        } else {
            start + k - n
        };
        let r = if k < n { hit(i) } else { None };
        let continues = matches!((r, prev), (Some(a), Some(b)) if (a - b).abs() <= OBJECT_GAP_M);
        if !continues {
            if let Some((b, rb)) = run.end() {
                out.push(make_object(scan, b, rb, seen, radius_m));
            }
        }
        if let Some(r) = r {
            if let Some((b, rb)) = run.push((i, r)) {
                out.push(make_object(scan, b, rb, seen, radius_m));
            }
        }
        prev = r;
    }
    out.sort_by(|a, b| a.bearing_rad.total_cmp(&b.bearing_rad));
    out
}

/// A corner whose range stands out by this much from the walls on both sides splits them, m.
const CORNER_PROMINENCE_M: f64 = 0.02;

/// The nearest beam of each facet of a run, in order, as the run's beams come: the run's
/// ranges fall to a facet's nearest point and rise to the corner where the next facet begins.
/// Hysteresis of [`CORNER_PROMINENCE_M`] keeps range noise from splitting a flat wall.
#[derive(Default)]
struct Facets {
    /// The nearest beam of the facet under way (none: no run under way).
    low: Option<(usize, f64)>,
    /// The top since `low`, once clearly rising.
    high: Option<(usize, f64)>,
}

impl Facets {
    /// The run's next beam and its range; a facet it ends.
    fn push(&mut self, p: (usize, f64)) -> Option<(usize, f64)> {
        let Some(low) = self.low else {
            self.low = Some(p);
            return None;
        };
        match self.high {
            None if p.1 < low.1 => self.low = Some(p),
            None if p.1 > low.1 + CORNER_PROMINENCE_M => self.high = Some(p),
            None => {}
            Some(h) if p.1 > h.1 => self.high = Some(p),
            Some(h) if p.1 < h.1 - CORNER_PROMINENCE_M => {
                (self.low, self.high) = (Some(p), None);
                return Some(low);
            }
            Some(_) => {}
        }
        None
    }

    /// The run has ended: its last facet, if a run was under way.
    fn end(&mut self) -> Option<(usize, f64)> {
        self.high = None;
        self.low.take()
    }
}

fn make_object(
    scan: &ScanView,
    beam: usize,
    range: f64,
    seen: &[Sighting],
    radius_m: f64,
) -> Object {
    let bearing = wrap_angle(scan.angle_min_rad + beam as f64 * scan.angle_increment_rad);
    let point = DVec2::from_angle(bearing) * range;
    let is_robot = seen
        .iter()
        .any(|s| s.rel_m.distance(point) <= radius_m + ROBOT_SLACK_M);
    Object {
        bearing_rad: bearing,
        distance_m: (range - radius_m).max(0.0),
        is_robot,
    }
}

#[cfg(test)]
mod object_tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI, TAU};

    fn view(r: &[f32]) -> ScanView<'_> {
        ScanView {
            angle_min_rad: -PI,
            angle_increment_rad: TAU / r.len() as f64,
            ranges_m: r,
        }
    }

    #[test]
    fn runs_of_beams_are_objects_at_their_nearest_point() {
        let mut r = [f32::INFINITY; 360];
        // A wall ahead (beams 170..=190, nearest at 180) and a post to the left (beam 270).
        for (i, x) in r.iter_mut().enumerate().take(191).skip(170) {
            *x = 0.3 + 0.002 * (i as f32 - 180.0).abs();
        }
        r[270] = 0.5;
        let o = objects(&view(&r), &[], 0.06, 1.0);
        assert_eq!(o.len(), 2);
        assert!(o[0].bearing_rad.abs() < 1e-9);
        assert!((o[0].distance_m - 0.24).abs() < 1e-6);
        assert!((o[1].bearing_rad - FRAC_PI_2).abs() < 1e-9);
        assert!(!o[0].is_robot);
    }

    #[test]
    fn a_run_across_the_back_is_one_object() {
        let mut r = [f32::INFINITY; 360];
        for i in [358, 359, 0, 1, 2] {
            r[i] = 0.4;
        }
        r[0] = 0.37;
        let o = objects(&view(&r), &[], 0.06, 1.0);
        assert_eq!(o.len(), 1);
        assert!((o[0].bearing_rad.abs() - PI).abs() < 1e-9);
    }

    #[test]
    fn returns_on_a_robot_in_sight_are_a_robot() {
        let mut r = [f32::INFINITY; 360];
        r[180] = 0.44; // the near surface of a robot 0.5 m ahead
        let seen = [Sighting {
            robot: 3,
            rel_m: DVec2::new(0.5, 0.0),
        }];
        let o = objects(&view(&r), &seen, 0.06, 1.0);
        assert!(o[0].is_robot);
    }

    #[test]
    fn a_pocket_is_one_object_per_wall() {
        // Seen from inside a U pocket open behind the robot: the back wall 0.3 m ahead, the
        // side walls 0.15 m to the left and right. Each is an object at its nearest point.
        let mut r = [f32::INFINITY; 360];
        for (i, x) in r.iter_mut().enumerate() {
            let a = -PI + i as f64 * TAU / 360.0;
            let (c, s) = (a.cos(), a.sin());
            let mut best = f64::INFINITY;
            if c > 1e-9 {
                let t = 0.3 / c;
                if (t * s).abs() <= 0.15 {
                    best = best.min(t);
                }
            }
            if s.abs() > 1e-9 {
                let t = 0.15 / s.abs();
                if t * c <= 0.3 && t * c >= -0.4 {
                    best = best.min(t);
                }
            }
            if best <= 1.0 {
                *x = best as f32;
            }
        }
        let o = objects(&view(&r), &[], 0.06, 1.0);
        let bearings: Vec<i64> = o
            .iter()
            .map(|o| o.bearing_rad.to_degrees().round() as i64)
            .collect();
        assert_eq!(bearings, vec![-90, 0, 90], "{o:?}");
        assert!((o[1].distance_m - 0.24).abs() < 1e-6);
        assert!((o[0].distance_m - 0.09).abs() < 1e-6);
    }

    #[test]
    fn a_flat_wall_with_noise_is_one_object() {
        let mut r = [f32::INFINITY; 360];
        let mut k = 1u32;
        for (i, x) in r.iter_mut().enumerate() {
            let a = -PI + i as f64 * TAU / 360.0;
            if a.cos() > 0.5 {
                // +-2 mm of pseudo-noise
                k = k.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                let noise = ((k >> 16) % 5) as f64 * 0.001 - 0.002;
                *x = (0.3 / a.cos() + noise) as f32;
            }
        }
        assert_eq!(objects(&view(&r), &[], 0.06, 1.0).len(), 1);
    }

    #[test]
    fn nan_and_far_returns_are_nothing() {
        let mut r = [f32::NAN; 360];
        r[10] = 1.5;
        assert!(objects(&view(&r), &[], 0.06, 1.0).is_empty());
        assert!(objects(&view(&[]), &[], 0.06, 1.0).is_empty());
    }
}

/// Whether a robot could stand at `point` (body frame) as far as its own scan shows: no
/// obstacle return within `clearance_m` of it, and none cutting the beam towards it short.
/// Returns that lie on a robot in `seen` do not count (robots move out of the way); a point
/// beyond the scan's reach counts as free.
pub fn is_free(
    point: DVec2,
    scan: &ScanView,
    seen: &[Sighting],
    radius_m: f64,
    clearance_m: f64,
) -> bool {
    let on_robot = |q: DVec2| {
        seen.iter()
            .any(|s| s.rel_m.distance(q) <= radius_m + ROBOT_SLACK_M)
    };
    let reach = point.length();
    for (i, &r) in scan.ranges_m.iter().enumerate() {
        let r = r as f64;
        if !r.is_finite() {
            continue;
        }
        let q = DVec2::from_angle(scan.angle_min_rad + i as f64 * scan.angle_increment_rad) * r;
        if q.distance(point) < clearance_m && !on_robot(q) {
            return false;
        }
    }
    match scan.beam_at(point.y.atan2(point.x)) {
        Some(b) => {
            let r = scan.ranges_m[b] as f64;
            let q = DVec2::from_angle(point.y.atan2(point.x)) * r;
            !(r.is_finite() && r < reach - radius_m && !on_robot(q))
        }
        None => true,
    }
}

#[cfg(test)]
mod free_tests {
    use super::*;
    use core::f64::consts::{PI, TAU};

    #[test]
    fn a_point_by_a_wall_or_behind_it_is_not_free() {
        // A wall along y = 0.12 (left), seen by the beams that reach it within 1 m.
        let mut r = [f32::INFINITY; 360];
        for (i, x) in r.iter_mut().enumerate() {
            let a = -PI + i as f64 * TAU / 360.0;
            if a.sin() > 0.13 {
                *x = (0.12 / a.sin()) as f32;
            }
        }
        let scan = ScanView {
            angle_min_rad: -PI,
            angle_increment_rad: TAU / 360.0,
            ranges_m: &r,
        };
        assert!(is_free(DVec2::new(-0.3, 0.0), &scan, &[], 0.06, 0.08));
        assert!(
            !is_free(DVec2::new(-0.3, 0.1), &scan, &[], 0.06, 0.08),
            "0.02 m from the wall"
        );
        assert!(
            !is_free(DVec2::new(0.0, 0.5), &scan, &[], 0.06, 0.08),
            "behind the wall"
        );
        // A robot standing there is no obstacle.
        let mut r2 = [f32::INFINITY; 360];
        r2[180] = 0.44;
        let scan2 = ScanView {
            ranges_m: &r2,
            ..scan
        };
        let seen = [Sighting {
            robot: 1,
            rel_m: DVec2::new(0.5, 0.0),
        }];
        assert!(is_free(DVec2::new(0.5, 0.0), &scan2, &seen, 0.06, 0.08));
        assert!(!is_free(DVec2::new(0.5, 0.0), &scan2, &[], 0.06, 0.08));
    }
}
