//! The velocity controller (VC), our well-defined form of eq. (4).
//!
//! The paper prints `v = K_V log10(e_forward) cos(theta_desired - theta_heading)` (e in mm).
//! As printed it is undefined for e_forward <= 0, negative below 1 mm, and, with no term for
//! the leader's own motion, it only moves a follower when it lags: at 70 mm/s it settles about
//! 215 mm behind its FP. We keep its spirit and fix those three points:
//!
//! `v = v_ff cos(beta) + K_V log10(1 + |e_forward| / e0) cos(alpha)`
//!
//! - `log10(1 + |e| / e0)`: the paper's logarithm (with e0 = 1 mm it is the paper's
//!   `log10(e in mm)` for e >> 1 mm), defined and non-negative everywhere, zero at zero error;
//! - `cos(alpha)`, alpha the bearing of the FP from the robot's heading: drive towards the FP,
//!   forwards if it is ahead, backwards if it is behind; no motion while the FP is abeam (the
//!   paper's term that suppresses motion across the formation direction);
//! - `v_ff cos(beta)`: feed-forward of the formation's speed (broadcast by the FL), projected on
//!   the robot's heading (beta: the formation's heading from the robot's), so that a follower
//!   at its FP keeps pace instead of lagging.

/// The VC output, m/s.
///
/// - `e_forward_m`: eq. (1), the FP's distance ahead along the formation's heading, m;
/// - `alpha_rad`: bearing of the FP from the robot's heading, rad;
/// - `beta_rad`: the formation's heading from the robot's heading, rad;
/// - `v_ff_mps`: the formation's speed, m/s;
/// - `k_v_mps`: K_V, m/s per decade; `e0_m`: the error where the logarithm bends, m.
pub fn velocity(
    e_forward_m: f64,
    alpha_rad: f64,
    beta_rad: f64,
    v_ff_mps: f64,
    k_v_mps: f64,
    e0_m: f64,
) -> f64 {
    let approach = k_v_mps * (1.0 + e_forward_m.abs() / e0_m).log10();
    v_ff_mps * beta_rad.cos() + approach * alpha_rad.cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    const K_V: f64 = 0.03;
    const E0: f64 = 0.001;

    #[test]
    fn at_the_fp_it_keeps_the_formation_speed() {
        assert!((velocity(0.0, 0.0, 0.0, 0.07, K_V, E0) - 0.07).abs() < 1e-15);
    }

    #[test]
    fn hand_computed_points() {
        // 99 mm ahead, facing it: 0.03 * log10(100) = 0.06 m/s more than the formation.
        assert!((velocity(0.099, 0.0, 0.0, 0.07, K_V, E0) - 0.13).abs() < 1e-12);
        // 9 mm behind, facing away from it: reverse at 0.03 * log10(10) = 0.03 m/s.
        assert!((velocity(-0.009, PI, 0.0, 0.0, K_V, E0) + 0.03).abs() < 1e-12);
        // FP abeam (alpha = 90 deg): no approach term.
        assert!((velocity(0.5, FRAC_PI_2, 0.0, 0.0, K_V, E0)).abs() < 1e-12);
        // Facing across the formation (beta = 90 deg): no feed-forward.
        assert!((velocity(0.0, 0.0, FRAC_PI_2, 0.07, K_V, E0)).abs() < 1e-12);
    }

    #[test]
    fn logarithmic_growth() {
        let v = |e| velocity(e, 0.0, 0.0, 0.0, K_V, E0);
        // Each decade of error adds about K_V.
        assert!(((v(0.999) - v(0.099)) - 0.03).abs() < 1e-3);
        assert!(v(0.0) == 0.0);
        assert!(v(1e-6) > 0.0);
    }
}
