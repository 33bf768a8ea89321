//! The angular-velocity controller (AVC), eqs. (5)-(7).
//!
//! `alpha = theta_desired - theta_heading` (5): the bearing of the FP from the robot's heading.
//! `beta = 180 deg - theta_heading` (6): the paper measures formation angles from the direction
//! opposite to the formation's heading, so beta is the formation's direction of travel from the
//! robot's heading. Outside the dead zone (d_error > R_dzone) the robot turns to face its FP,
//! `omega = K_omega alpha`; inside it, (7) blends from facing the FP at the edge to facing the
//! formation's heading at the centre: `omega = K_omega (beta - (beta - alpha) d_error / R_dzone)`.
//! The difference beta - alpha is wrapped so the blend turns the short way.

use shared_types::geometry::wrap_angle;

/// The AVC output, rad/s (counter-clockwise positive).
///
/// - `alpha_rad`, `beta_rad`: as above, rad, in (-pi, pi];
/// - `d_error_m`: distance to the FP, m; `r_dzone_m`: dead-zone radius, m;
/// - `k_omega`: K_omega, 1/s.
pub fn angular_velocity(
    alpha_rad: f64,
    beta_rad: f64,
    d_error_m: f64,
    r_dzone_m: f64,
    k_omega: f64,
) -> f64 {
    if d_error_m > r_dzone_m {
        k_omega * alpha_rad
    } else {
        k_omega * (beta_rad - wrap_angle(beta_rad - alpha_rad) * (d_error_m / r_dzone_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: f64 = 1.5;
    const R: f64 = 0.1;

    #[test]
    fn outside_the_dead_zone_it_faces_the_fp() {
        assert!((angular_velocity(0.4, -0.2, 0.5, R, K) - 0.6).abs() < 1e-12);
    }

    #[test]
    fn at_the_centre_it_faces_the_formation_heading() {
        assert!((angular_velocity(1.0, -0.2, 0.0, R, K) + 0.3).abs() < 1e-12);
    }

    #[test]
    fn hand_computed_blend() {
        // Halfway: K (beta - (beta - alpha) / 2) = 1.5 * (0.1 - (0.1 - 0.5) * 0.5) = 0.45.
        assert!((angular_velocity(0.5, 0.1, 0.05, R, K) - 0.45).abs() < 1e-12);
        // At the edge the two states agree.
        let inner = angular_velocity(0.5, 0.1, R, R, K);
        let outer = angular_velocity(0.5, 0.1, R + 1e-12, R, K);
        assert!((inner - outer).abs() < 1e-9);
    }

    #[test]
    fn the_blend_turns_the_short_way() {
        // alpha just short of +pi, beta just past -pi: they are 0.2 rad apart, not 2pi - 0.2.
        let w = angular_velocity(3.04, -3.04, 0.05, R, K);
        // K (beta - wrap(beta - alpha)/2) = 1.5 * (-3.04 - (0.2031...)/2)
        let expected = K * (-3.04 - wrap_angle(-3.04 - 3.04) * 0.5);
        assert!((w - expected).abs() < 1e-12);
        assert!(wrap_angle(-3.04 - 3.04).abs() < 0.21);
    }
}
