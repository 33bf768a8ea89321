//! Wall following (Section III-D).
//!
//! A robot facing roughly 90 deg away from its FP with an obstacle in between is pushed away by
//! the obstacle while the AVC turns it back, and the slow-down leaves it too little speed to
//! get past. So: when an obstacle is within R_wf and lies beyond theta_side from the centre of
//! the forward arc, and no object lies within theta_side of it nor within R_stop, the robot
//! ignores v_final and drives on in the forward direction at V_lock (the turn away still
//! steers it along the wall).

use crate::avoidance::from_forward;
use crate::perception::Object;
use shared_types::params::Params;

/// Whether to follow the wall, for a robot whose VC output is `v_mps`.
pub fn should_follow(objects: &[Object], v_mps: f64, p: &Params) -> bool {
    let near = |o: &&Object| o.distance_m <= p.r_avoid_m;
    let beside_wall = objects.iter().any(|o| {
        !o.is_robot
            && o.distance_m <= p.r_wf_m
            && from_forward(o.bearing_rad, v_mps).abs() > p.theta_side_rad
    });
    let ahead = objects
        .iter()
        .filter(near)
        .any(|o| from_forward(o.bearing_rad, v_mps).abs() <= p.theta_side_rad);
    let too_close = objects.iter().any(|o| o.distance_m <= p.r_stop_m);
    beside_wall && !ahead && !too_close
}

/// The speed while following: V_lock in the forward direction, m/s.
pub fn wall_speed(v_mps: f64, p: &Params) -> f64 {
    if v_mps < 0.0 {
        -p.v_lock_mps
    } else {
        p.v_lock_mps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(bearing_deg: f64, d_m: f64) -> Object {
        Object::obstacle_at(bearing_deg, d_m)
    }

    #[test]
    fn follows_a_wall_at_the_side() {
        let p = Params::default();
        assert!(should_follow(&[wall(80.0, 0.015)], 0.01, &p));
        assert_eq!(wall_speed(0.01, &p), 0.07);
        // Backing up, the forward arc is the back: a wall at 80 deg is ahead-ish of... 100 deg
        // from the back, beyond theta_side.
        assert!(should_follow(&[wall(80.0, 0.015)], -0.01, &p));
        assert_eq!(wall_speed(-0.01, &p), -0.07);
    }

    #[test]
    fn not_when_the_wall_is_ahead_or_too_close_or_far() {
        let p = Params::default();
        assert!(
            !should_follow(&[wall(40.0, 0.015)], 0.01, &p),
            "within theta_side"
        );
        assert!(
            !should_follow(&[wall(80.0, 0.004)], 0.01, &p),
            "within R_stop"
        );
        assert!(!should_follow(&[wall(80.0, 0.05)], 0.01, &p), "beyond R_wf");
        assert!(
            !should_follow(&[wall(80.0, 0.015), wall(10.0, 0.09)], 0.01, &p),
            "something ahead"
        );
        let robot = Object {
            is_robot: true,
            ..wall(80.0, 0.015)
        };
        assert!(!should_follow(&[robot], 0.01, &p), "a robot is not a wall");
    }
}
