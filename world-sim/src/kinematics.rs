//! Differential drive: wheel-speed limits and exact unicycle integration.

use shared_types::geometry::{wrap_angle, Pose};

/// Below this turn rate, rad/s, a motion is integrated as a straight line.
const STRAIGHT_OMEGA_RADPS: f64 = 1e-9;

/// What the wheels of a differential-drive robot can do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveLimits {
    /// Distance between the two wheels, m.
    pub wheel_base_m: f64,
    /// Fastest speed of either wheel, forwards or backwards, m/s.
    pub max_wheel_speed_mps: f64,
}

impl Default for DriveLimits {
    /// The eBug: 0.10 m wheel base, 0.25 m/s per wheel.
    fn default() -> Self {
        Self {
            wheel_base_m: 0.10,
            max_wheel_speed_mps: 0.25,
        }
    }
}

/// Clamps a command (v m/s, omega rad/s) to what the wheels can drive.
///
/// The wheel speeds are `v -/+ omega * b / 2`; when either exceeds the limit both are scaled by
/// the same factor, so the robot still follows the commanded curvature, only slower.
/// A non-finite command gives (0, 0): a robot never acts on garbage.
pub fn limit(v_mps: f64, omega_radps: f64, limits: &DriveLimits) -> (f64, f64) {
    if !v_mps.is_finite() || !omega_radps.is_finite() {
        return (0.0, 0.0);
    }
    let half = omega_radps * limits.wheel_base_m / 2.0;
    let fastest = (v_mps - half).abs().max((v_mps + half).abs());
    let max = limits.max_wheel_speed_mps.max(0.0);
    if fastest > max {
        let s = max / fastest;
        (v_mps * s, omega_radps * s)
    } else {
        (v_mps, omega_radps)
    }
}

/// The pose after driving at constant (v m/s, omega rad/s) for `dt_s` s from `pose`.
///
/// Exact for the unicycle: the robot moves along the chord of its arc, of length
/// `v dt sinc(omega dt / 2)`, in the direction of the mean heading. That form stays accurate
/// as omega goes to zero, where `v / omega` would not.
pub fn integrate(pose: Pose, v_mps: f64, omega_radps: f64, dt_s: f64) -> Pose {
    let (chord_m, dyaw) = if omega_radps.abs() < STRAIGHT_OMEGA_RADPS {
        (v_mps * dt_s, 0.0)
    } else {
        let dyaw = omega_radps * dt_s;
        (v_mps * dt_s * sinc(dyaw / 2.0), dyaw)
    };
    let heading = pose.yaw + dyaw / 2.0;
    Pose::new(
        pose.x + chord_m * heading.cos(),
        pose.y + chord_m * heading.sin(),
        wrap_angle(pose.yaw + dyaw),
    )
}

/// sin(x) / x, and its series near 0 where the quotient loses digits.
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    const EPS: f64 = 1e-9;

    #[test]
    fn straight_line_is_exact() {
        let start = Pose::new(1.0, -2.0, 0.3);
        let p = integrate(start, 0.2, 0.0, 1.5);
        assert!((p.x - (1.0 + 0.3 * 0.3f64.cos())).abs() < EPS);
        assert!((p.y - (-2.0 + 0.3 * 0.3f64.sin())).abs() < EPS);
        assert_eq!(p.yaw, 0.3);
        // Many small steps land on the same point.
        let mut q = start;
        for _ in 0..75 {
            q = integrate(q, 0.2, 0.0, 0.02);
        }
        assert!((q.p() - p.p()).length() < EPS);
    }

    #[test]
    fn turn_in_place_keeps_position_and_wraps_yaw() {
        let start = Pose::new(0.5, 0.5, 3.0);
        let p = integrate(start, 0.0, 2.0, 0.2);
        assert_eq!((p.x, p.y), (0.5, 0.5));
        assert!((p.yaw - wrap_angle(3.4)).abs() < EPS);
        assert!(
            p.yaw < 0.0 && p.yaw > -PI,
            "wrapped to (-pi, pi]: {}",
            p.yaw
        );
        let back = integrate(p, 0.0, -2.0, 0.2);
        assert!((back.yaw - 3.0).abs() < EPS);
    }

    #[test]
    fn arc_has_radius_v_over_omega() {
        // A quarter turn takes exactly 100 steps.
        let (v, dt) = (0.1, 0.02);
        let omega = FRAC_PI_2 / (100.0 * dt);
        let radius = v / omega;
        // Facing +x at the origin, turning left: the centre is at (0, R).
        let centre = glam::DVec2::new(0.0, radius);
        let mut p = Pose::new(0.0, 0.0, 0.0);
        let quarter_steps = 100;
        for k in 1..=4 * quarter_steps {
            p = integrate(p, v, omega, dt);
            assert!(
                ((p.p() - centre).length() - radius).abs() < 1e-12,
                "off the circle"
            );
            if k == quarter_steps {
                // A quarter turn: at (R, R), facing +y.
                assert!(
                    (p.x - radius).abs() < 1e-9 && (p.y - radius).abs() < 1e-9,
                    "{p:?}"
                );
                assert!((p.yaw - FRAC_PI_2).abs() < 1e-9);
            }
        }
        // A full turn brings it home.
        assert!(p.p().length() < 1e-9 && p.yaw.abs() < 1e-9, "{p:?}");
        // One big step is the same arc as many small ones.
        let one = integrate(Pose::default(), v, omega, quarter_steps as f64 * dt);
        assert!((one.x - radius).abs() < 1e-12 && (one.y - radius).abs() < 1e-12);
    }

    #[test]
    fn tiny_omega_matches_straight_line() {
        let a = integrate(Pose::new(0.0, 0.0, 1.0), 0.2, 1e-7, 0.02);
        let b = integrate(Pose::new(0.0, 0.0, 1.0), 0.2, 0.0, 0.02);
        // The heading differs by omega dt / 2 = 1e-9 rad over 4 mm.
        assert!((a.p() - b.p()).length() < 1e-11);
    }

    #[test]
    fn saturation_keeps_curvature_and_wheel_limits() {
        let lim = DriveLimits::default();
        let b = lim.wheel_base_m;
        for &(v, w) in &[
            (1.0, 0.0),
            (0.2, 4.0),
            (-0.3, 2.0),
            (0.0, -20.0),
            (0.5, -7.0),
        ] {
            let (lv, lw) = limit(v, w, &lim);
            let (vl, vr) = (lv - lw * b / 2.0, lv + lw * b / 2.0);
            assert!(
                vl.abs() <= lim.max_wheel_speed_mps + 1e-12,
                "{v} {w}: left {vl}"
            );
            assert!(
                vr.abs() <= lim.max_wheel_speed_mps + 1e-12,
                "{v} {w}: right {vr}"
            );
            // Saturated: one wheel at the limit, same ratio (hence curvature).
            let fastest = vl.abs().max(vr.abs());
            assert!((fastest - lim.max_wheel_speed_mps).abs() < 1e-12);
            assert!(
                (lv * w - lw * v).abs() < 1e-12,
                "ratio changed: {v} {w} -> {lv} {lw}"
            );
            assert!(lv * v >= 0.0 && lw * w >= 0.0, "direction flipped");
        }
        // Within the limits nothing changes.
        assert_eq!(limit(0.1, 1.0, &lim), (0.1, 1.0));
        assert_eq!(limit(f64::NAN, 1.0, &lim), (0.0, 0.0));
        assert_eq!(limit(0.1, f64::INFINITY, &lim), (0.0, 0.0));
    }
}
