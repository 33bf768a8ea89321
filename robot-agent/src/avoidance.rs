//! Potential-field obstacle avoidance (Section III-A, eqs. 8-13).
//!
//! Zones are measured from the robot's *surface*: R_avoid (start avoiding), R_wf (wall
//! following), R_stop (stop: the VC output is 0). Angles here are bearings in the body frame
//! (0 ahead, counter-clockwise); the paper measures them from the back of the robot, which only
//! shifts every formula by 180 deg.
//!
//! - Slow down (8)-(10), for the nearest *blocking* object: within R_avoid and in the forward
//!   180 deg arc, forward being the front if the VC output is positive and the back if it is
//!   negative. `m1 = 1 - exp(-(K_rise / R_avoid)(d - R_wf))` falls to 0 at R_wf; (9) is damaged,
//!   and we read it (with `paper/READING.md`) as damping m1 towards 1 as the object lies towards
//!   the side: `m = m1 + (1 - m1) s`, `s = |angle from forward| / 90 deg`;
//!   `v_final = v max(0, m)`; and `v_final = 0` within R_stop.
//! - Turn away (11)-(13), for every object within R_avoid: `omega_i = theta_i - sign(theta_i) 90 deg`
//!   (per second), which turns the robot so that the object moves towards its nearer side: an
//!   object dead ahead (or dead astern) gives the largest turn, one at the side none. (The
//!   paper's form, with angles from the back, has the opposite sign convention; the intent,
//!   turning away, is what we keep.) Each is weighted by
//!   `omega_multp_i = d_i (omega_min - omega_max) / R_avoid + omega_max`, and
//!   `omega_final = sum of omega_multp_i omega_i`. While avoiding, the AVC output is ignored.
//!   Robots slow down for every object, robots included, but turn away only from obstacles.

use crate::perception::Object;
use core::f64::consts::{FRAC_PI_2, PI};
use shared_types::geometry::wrap_angle;
use shared_types::params::Params;

/// The bearing of an object from the direction the robot is driving in (front if `v >= 0`,
/// back otherwise), rad in (-pi, pi].
pub fn from_forward(bearing_rad: f64, v_mps: f64) -> f64 {
    if v_mps >= 0.0 {
        wrap_angle(bearing_rad)
    } else {
        wrap_angle(bearing_rad - PI)
    }
}

/// The nearest object within R_avoid in the forward 180 deg arc, if any.
pub fn nearest_blocking(objects: &[Object], v_mps: f64, p: &Params) -> Option<Object> {
    objects
        .iter()
        .filter(|o| {
            o.distance_m <= p.r_avoid_m && from_forward(o.bearing_rad, v_mps).abs() < FRAC_PI_2
        })
        .min_by(|a, b| a.distance_m.total_cmp(&b.distance_m))
        .copied()
}

/// Eq. (8): the slow-down factor for an object at `d_m` from the surface (1 far, 0 at R_wf).
pub fn v_multp_1(d_m: f64, p: &Params) -> f64 {
    1.0 - (-(p.k_rise / p.r_avoid_m) * (d_m - p.r_wf_m)).exp()
}

/// Eqs. (8)-(10): the VC output `v_mps` slowed for the nearest blocking object, m/s.
pub fn slow_down(v_mps: f64, objects: &[Object], p: &Params) -> f64 {
    let Some(o) = nearest_blocking(objects, v_mps, p) else {
        return v_mps;
    };
    if o.distance_m <= p.r_stop_m {
        return 0.0;
    }
    let m1 = v_multp_1(o.distance_m, p);
    let side = (from_forward(o.bearing_rad, v_mps).abs() / FRAC_PI_2).min(1.0);
    v_mps * (m1 + (1.0 - m1) * side).max(0.0)
}

/// Eqs. (11)-(13): the turn away from every obstacle within R_avoid, rad/s; `None` when there
/// is none (the AVC steers). Other robots are left out: they are formation members whose
/// places the AVC already keeps apart, and turning away from a neighbour would fight the AVC
/// for the whole of a formation change; the slow-down still keeps a robot from driving into
/// one.
pub fn turn_away(objects: &[Object], p: &Params) -> Option<f64> {
    let mut any = false;
    let mut omega = 0.0;
    for o in objects
        .iter()
        .filter(|o| !o.is_robot && o.distance_m <= p.r_avoid_m)
    {
        any = true;
        let b = wrap_angle(o.bearing_rad);
        // Dead ahead (bearing 0) turns left, a tie broken one way; several objects smooth it.
        let sign = if b > 0.0 { 1.0 } else { -1.0 };
        let omega_i = b - sign * FRAC_PI_2;
        let multp = o.distance_m * (p.omega_min - p.omega_max) / p.r_avoid_m + p.omega_max;
        omega += multp * omega_i;
    }
    any.then_some(omega)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::units::deg;

    fn obj(bearing_deg: f64, d_m: f64) -> Object {
        Object::obstacle_at(bearing_deg, d_m)
    }

    #[test]
    fn eq8_at_hand_computed_points() {
        let p = Params::default();
        assert!(v_multp_1(0.02, &p).abs() < 1e-12, "0 at R_wf");
        // d = R_avoid: 1 - exp(-100 * 0.08) = 1 - exp(-8).
        assert!((v_multp_1(0.10, &p) - (1.0 - (-8.0f64).exp())).abs() < 1e-12);
        // d = 0.03: 1 - exp(-1).
        assert!((v_multp_1(0.03, &p) - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn slows_for_an_object_ahead_and_less_for_one_to_the_side() {
        let p = Params::default();
        let m1 = 1.0 - (-1.0f64).exp();
        // Dead ahead at 0.03 m: v m1.
        assert!((slow_down(0.1, &[obj(0.0, 0.03)], &p) - 0.1 * m1).abs() < 1e-12);
        // 45 deg to the side: m1 + (1 - m1) / 2.
        assert!(
            (slow_down(0.1, &[obj(45.0, 0.03)], &p) - 0.1 * (m1 + (1.0 - m1) * 0.5)).abs() < 1e-12
        );
        // Behind a robot driving forwards: not blocking.
        assert_eq!(slow_down(0.1, &[obj(180.0, 0.03)], &p), 0.1);
        // Behind a robot backing up: blocking.
        assert!((slow_down(-0.1, &[obj(180.0, 0.03)], &p) + 0.1 * m1).abs() < 1e-12);
        // Beyond R_avoid: nothing.
        assert_eq!(slow_down(0.1, &[obj(0.0, 0.2)], &p), 0.1);
    }

    #[test]
    fn stops_within_r_stop_and_never_reverses_the_command() {
        let p = Params::default();
        assert_eq!(slow_down(0.1, &[obj(10.0, 0.004)], &p), 0.0);
        // Inside R_wf dead ahead, m1 < 0: max(0, m) stops it.
        assert_eq!(slow_down(0.1, &[obj(0.0, 0.01)], &p), 0.0);
        // The nearest blocking object decides, not a nearer one behind.
        let v = slow_down(0.1, &[obj(0.0, 0.08), obj(170.0, 0.006)], &p);
        assert!(v > 0.09);
    }

    #[test]
    fn turns_away_most_from_an_object_ahead() {
        let p = Params::default();
        // Ahead-left at 30 deg, at R_avoid (multiplier omega_min = 1): turn right by 60 deg/s.
        let w = turn_away(&[obj(30.0, 0.1)], &p).unwrap();
        assert!((w - deg(-60.0)).abs() < 1e-12);
        // Ahead-right at -30 deg, touching (multiplier omega_max = 2.5): left, 2.5 * 60 deg/s.
        let w = turn_away(&[obj(-30.0, 0.0)], &p).unwrap();
        assert!((w - 2.5 * deg(60.0)).abs() < 1e-12);
        // At the side: no turn; behind-left at 150 deg: turn left, swinging the back away.
        assert!(turn_away(&[obj(90.0, 0.05)], &p).unwrap().abs() < 1e-12);
        assert!(turn_away(&[obj(150.0, 0.1)], &p).unwrap() > 0.0);
        // Nothing within R_avoid: the AVC steers.
        assert_eq!(turn_away(&[obj(0.0, 0.3)], &p), None);
        // Nor does a robot: the AVC steers, the slow-down keeps them apart.
        let robot = Object {
            is_robot: true,
            ..obj(20.0, 0.05)
        };
        assert_eq!(turn_away(&[robot], &p), None);
        assert!(slow_down(0.1, &[robot], &p) < 0.1);
    }

    #[test]
    fn walls_on_both_sides_cancel() {
        let p = Params::default();
        let w = turn_away(&[obj(80.0, 0.06), obj(-80.0, 0.06)], &p).unwrap();
        assert!(w.abs() < 1e-12);
    }
}
