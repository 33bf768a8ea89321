//! The formation leader (FL): pure pursuit along its waypoints at the formation's speed,
//! slowing into the destination and stopping there. (In the paper a person steered it.)

use glam::DVec2;
use shared_types::geometry::{wrap_angle, Pose};

/// Lookahead of the pursuit, m.
pub const LOOKAHEAD_M: f64 = 0.25;
/// Within this of the destination the FL has arrived, m.
pub const ARRIVAL_M: f64 = 0.02;
/// The FL slows linearly over this last stretch, m.
const SLOWDOWN_M: f64 = 0.3;
/// Slowest approach speed, m/s, so that the FL does not creep for ever.
const CREEP_MPS: f64 = 0.005;

/// The FL's progress along its path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LeaderState {
    /// Segment of the path the FL is on.
    pub segment: usize,
    pub arrived: bool,
}

/// The FL's path: its waypoints, ending at the destination.
pub fn path(waypoints: &[DVec2], destination: DVec2) -> Vec<DVec2> {
    let mut p = waypoints.to_vec();
    if p.last() != Some(&destination) {
        p.push(destination);
    }
    p
}

/// The FL's command, (m/s, rad/s), and its updated progress. `path` has at least one point.
pub fn leader_cmd(
    state: &mut LeaderState,
    pose: Pose,
    path: &[DVec2],
    speed_mps: f64,
    k_omega: f64,
) -> (f64, f64) {
    let p = pose.p();
    let goal = *path.last().expect("a path has a point");
    if state.arrived || p.distance(goal) < ARRIVAL_M {
        state.arrived = true;
        return (0.0, 0.0);
    }
    // Move on to a later segment once the robot is past this one's end.
    while state.segment + 2 < path.len() {
        let (a, b) = (path[state.segment], path[state.segment + 1]);
        if (p - a).dot(b - a) >= (b - a).length_squared() {
            state.segment += 1;
        } else {
            break;
        }
    }
    let target = lookahead_point(path, state.segment, p, LOOKAHEAD_M);
    let to = pose.to_body(target - p);
    let alpha = wrap_angle(to.y.atan2(to.x));
    if alpha.abs() > core::f64::consts::FRAC_PI_2 {
        return (0.0, k_omega * alpha);
    }
    let remaining = p.distance(goal);
    let v = (speed_mps * (remaining / SLOWDOWN_M).min(1.0)).max(CREEP_MPS.min(speed_mps));
    // Pure pursuit: the arc through the lookahead point.
    let l2 = to.length_squared().max(1e-9);
    (v, 2.0 * v * to.y / l2)
}

/// The point `ahead` m along the path beyond the robot's projection on `segment`.
fn lookahead_point(path: &[DVec2], segment: usize, p: DVec2, ahead: f64) -> DVec2 {
    if path.len() == 1 {
        return path[0];
    }
    let (a, b) = (path[segment], path[segment + 1]);
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    let mut from = a + ab * t;
    let mut left = ahead;
    for w in path[segment + 1..].iter() {
        let d = from.distance(*w);
        if d >= left {
            return from + (*w - from) * (left / d);
        }
        left -= d;
        from = *w;
    }
    *path.last().expect("non-empty")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drives_straight_along_a_straight_path() {
        let path = path(&[DVec2::ZERO], DVec2::new(4.0, 0.0));
        let mut s = LeaderState::default();
        let (v, w) = leader_cmd(&mut s, Pose::new(1.0, 0.0, 0.0), &path, 0.07, 1.5);
        assert!((v - 0.07).abs() < 1e-12);
        assert!(w.abs() < 1e-12);
    }

    #[test]
    fn steers_back_onto_the_path() {
        let path = path(&[DVec2::ZERO], DVec2::new(4.0, 0.0));
        let mut s = LeaderState::default();
        // 0.1 m to the left of the path, heading along it: turn right.
        let (_, w) = leader_cmd(&mut s, Pose::new(1.0, 0.1, 0.0), &path, 0.07, 1.5);
        assert!(w < 0.0);
    }

    #[test]
    fn turns_in_place_towards_a_target_behind() {
        let path = path(&[DVec2::ZERO], DVec2::new(4.0, 0.0));
        let mut s = LeaderState::default();
        let (v, w) = leader_cmd(
            &mut s,
            Pose::new(1.0, 0.0, core::f64::consts::PI),
            &path,
            0.07,
            1.5,
        );
        assert_eq!(v, 0.0);
        assert!(w.abs() > 1.0);
    }

    #[test]
    fn slows_into_the_destination_and_stops() {
        let path = path(&[DVec2::ZERO], DVec2::new(4.0, 0.0));
        let mut s = LeaderState::default();
        let (v, _) = leader_cmd(&mut s, Pose::new(3.85, 0.0, 0.0), &path, 0.07, 1.5);
        assert!((v - 0.035).abs() < 1e-9, "{v}");
        let (v, w) = leader_cmd(&mut s, Pose::new(3.99, 0.0, 0.0), &path, 0.07, 1.5);
        assert_eq!((v, w), (0.0, 0.0));
        assert!(s.arrived);
    }

    #[test]
    fn lookahead_follows_corners() {
        let path = vec![DVec2::ZERO, DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0)];
        let q = lookahead_point(&path, 0, DVec2::new(0.9, 0.0), 0.25);
        assert!((q - DVec2::new(1.0, 0.15)).length() < 1e-12);
    }
}
