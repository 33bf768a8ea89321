//! Eqs. (1)-(3): the cost of a robot for a formation position (FP), from local sensing only.
//!
//! The paper measures both the required and the actual follower-to-LL vector from the
//! direction opposite to the formation's heading; their difference is where the FP lies from
//! the robot. We work with that vector directly, in the formation frame (x along the
//! formation's heading, y to its left):
//!
//! `FP - robot = (LL - robot) + offset`, with `offset` the FP's constraint from that LL;
//! `e_forward` is its x (positive: the FP is ahead), `e_normal` its y, `d_error` its length.
//! The paper's e_forward, measured along the backward direction, is our -e_forward: only its
//! magnitude and d_error enter the controllers and the bids.

use glam::DVec2;

/// The error of a robot to a FP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FpError {
    /// Where the FP lies from the robot, formation frame, m.
    pub to_fp_m: DVec2,
}

impl FpError {
    /// Eq. (1): along the formation's heading, m (positive: the FP is ahead).
    pub fn e_forward_m(&self) -> f64 {
        self.to_fp_m.x
    }
    /// Eq. (2): across the formation's heading, m (positive: the FP is to the left).
    pub fn e_normal_m(&self) -> f64 {
        self.to_fp_m.y
    }
    /// Eq. (3): Euclidean distance to the FP, m.
    pub fn d_error_m(&self) -> f64 {
        self.e_forward_m().hypot(self.e_normal_m())
    }
}

/// A vector seen in the robot's body frame, turned into the formation frame: `rel_heading_rad`
/// is the formation's heading minus the robot's own.
pub fn body_to_formation(v_body: DVec2, rel_heading_rad: f64) -> DVec2 {
    DVec2::from_angle(-rel_heading_rad).rotate(v_body)
}

/// The error to a FP from one LL: `ll_m` is where the LL is seen from the robot (formation
/// frame), `offset_m` the FP's constraint from it at the current scale.
pub fn fp_error(ll_m: DVec2, offset_m: DVec2) -> FpError {
    FpError {
        to_fp_m: ll_m + offset_m,
    }
}

/// The cost (bid) for a FP from the LLs in sight: the mean d_error over them; `None` when no
/// LL is in sight (the robot cannot contend for the FP).
pub fn bid_cost(errors: &[FpError]) -> Option<f64> {
    if errors.is_empty() {
        return None;
    }
    Some(errors.iter().map(FpError::d_error_m).sum::<f64>() / errors.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::FRAC_PI_2;

    #[test]
    fn robot_at_its_fp_has_no_error() {
        let e = fp_error(DVec2::new(0.36, 0.0), DVec2::new(-0.36, 0.0));
        assert_eq!(e.d_error_m(), 0.0);
    }

    #[test]
    fn hand_computed_error() {
        // LL seen 0.5 m ahead and 0.1 m left; the FP is 0.36 m behind the LL.
        let e = fp_error(DVec2::new(0.5, 0.1), DVec2::new(-0.36, 0.0));
        assert!((e.e_forward_m() - 0.14).abs() < 1e-12);
        assert!((e.e_normal_m() - 0.1).abs() < 1e-12);
        assert!((e.d_error_m() - (0.14f64 * 0.14 + 0.01).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn paper_form_gives_the_same_magnitudes() {
        // Eqs. (1)-(2) with angles from the backward direction: l_cstr = 0.36 at 180 deg
        // (LL straight ahead), actual LL at 0.5 m, 0.1 m left.
        let (l_c, th_c) = (0.36f64, core::f64::consts::PI);
        let actual = DVec2::new(0.5, 0.1);
        // Backward-based angle of the actual follower->LL vector.
        let (l_a, th_a) = (actual.length(), (-actual.y).atan2(-actual.x));
        let e_fwd_paper = l_c * th_c.cos() - l_a * th_a.cos();
        let e_nrm_paper = l_c * th_c.sin() - l_a * th_a.sin();
        let ours = fp_error(actual, DVec2::new(-0.36, 0.0));
        assert!((e_fwd_paper.abs() - ours.e_forward_m().abs()).abs() < 1e-12);
        assert!((e_nrm_paper.abs() - ours.e_normal_m().abs()).abs() < 1e-12);
        assert!((e_fwd_paper.hypot(e_nrm_paper) - ours.d_error_m()).abs() < 1e-12);
    }

    #[test]
    fn body_frame_is_rotated_into_the_formation_frame() {
        // The formation heads 90 deg left of the robot: what is ahead of the robot is to the
        // formation's right.
        let v = body_to_formation(DVec2::new(1.0, 0.0), FRAC_PI_2);
        assert!((v - DVec2::new(0.0, -1.0)).length() < 1e-12);
    }

    #[test]
    fn two_leaders_bid_their_mean_and_none_cannot_bid() {
        let a = fp_error(DVec2::new(0.3, 0.0), DVec2::new(-0.36, 0.0)); // 0.06
        let b = fp_error(DVec2::new(0.0, 0.5), DVec2::new(0.0, -0.36)); // 0.14
        assert!((bid_cost(&[a, b]).unwrap() - 0.10).abs() < 1e-12);
        assert_eq!(bid_cost(&[]), None);
    }
}
