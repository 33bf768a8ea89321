//! The constants of the formation-control algorithm: the paper's Table I (as read in
//! `paper/READING.md`) and the few the paper leaves to the implementer.
//!
//! Every field can be set per scenario under `[params]`; anything not set takes the default.

use crate::units::{deg, mm};
use serde::{Deserialize, Serialize};

/// Formation-control constants. SI units; the paper's values are converted in [`Default`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// l_cstr(0): starting distance between a robot and each of its local leaders, m (0.36).
    pub spacing_m: f64,
    /// K_V: velocity-controller gain, m/s per decade of error, eq. (4) (0.030).
    pub k_v_mps: f64,
    /// e0 of our well-defined eq. (4), `K_V log10(1 + |e_forward| / e0)`: the error at which the
    /// logarithm bends, m (0.001: the paper takes log10 of the error in mm). Not in the paper.
    pub k_v_e0_m: f64,
    /// K_omega: angular-velocity-controller gain, 1/s, eq. (7) (1.5).
    pub k_omega: f64,
    /// R_dzone: dead-zone radius of the AVC around the FP, m (0.10).
    pub r_dzone_m: f64,
    /// R_avoid: avoidance zone, measured from the robot's surface, m (0.10).
    pub r_avoid_m: f64,
    /// R_wf: wall-following zone, measured from the robot's surface, m (0.02).
    pub r_wf_m: f64,
    /// R_stop: stop zone, measured from the robot's surface, m (0.005).
    pub r_stop_m: f64,
    /// K_rise: rise constant of the slow-down, eq. (8), unitless (10).
    pub k_rise: f64,
    /// T_morph: no second morph within this time of the last, s (0.5).
    pub t_morph_s: f64,
    /// K_morph: a new shape is taken only if the current one costs this factor more (1.5).
    pub k_morph: f64,
    /// theta_side: side threshold for wall following and escape, from the centre of the
    /// forward arc, rad (60 deg).
    pub theta_side_rad: f64,
    /// omega_min: multiplier of eq. (12) at the edge of R_avoid, unitless (1.0).
    pub omega_min: f64,
    /// omega_max: multiplier of eq. (12) at contact, unitless (2.5).
    pub omega_max: f64,
    /// K_scale: factor of formation scaling per `k_scale_step_s`, eqs. (14)-(15) (0.999).
    pub k_scale: f64,
    /// The period K_scale applies to, s (0.01). The paper gives K_scale per control step but not
    /// its control rate; at our 50 Hz a per-step 0.999 takes 13.9 s to grow back from half
    /// size, longer than the paper's 12 s regeneration, so we read it as per 10 ms: 6.9 s from
    /// half size. Not in the paper.
    pub k_scale_step_s: f64,
    /// K_scale_min: smallest scale of the constraints, unitless (0.5).
    pub k_scale_min: f64,
    /// V_lock: wall-following speed, m/s (0.07).
    pub v_lock_mps: f64,
    /// V_trap: below this speed for T_trap a robot is trapped, m/s (0.005). Not in the paper.
    pub v_trap_mps: f64,
    /// T_trap: time below V_trap that means trapped, s (1.5).
    pub t_trap_s: f64,
    /// T_escape: forced escape time, s (10).
    pub t_escape_s: f64,
    /// After a rebuild, until every follower is back within this of its FP, the FL slows the
    /// formation down so that the robots that must change places catch up, m (0.05). Not in
    /// the paper (Section IV leaves the speed alone).
    pub rejoin_m: f64,
    /// The FL's speed falls linearly from full, for a follower whose FP lies `rejoin_m` ahead
    /// of it, to `rejoin_min_speed` times full at `rejoin_m + rejoin_span_m`, m (0.1).
    pub rejoin_span_m: f64,
    /// The least fraction of the formation's speed while it rejoins, unitless (0: the FL
    /// waits).
    pub rejoin_min_speed: f64,
    /// The FL stops waiting this long after the rebuild, s (20): a robot that cannot rejoin
    /// does not hold the formation for ever.
    pub rejoin_max_s: f64,
    /// While rejoining, the FL waits for every follower away from its FP until the farthest
    /// one's distance has not fallen by `rejoin_progress_m` for this long, s (3); then only for
    /// followers whose FP lies ahead of them (robots in each other's way).
    pub rejoin_stall_s: f64,
    /// Progress that counts for `rejoin_stall_s`, m (0.01).
    pub rejoin_progress_m: f64,
    /// The formation has rejoined once every follower has been within `rejoin_m` of its FP
    /// for this long, s (0.5).
    pub rejoin_settle_s: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            spacing_m: mm(360.0),
            k_v_mps: mm(30.0),
            k_v_e0_m: mm(1.0),
            k_omega: 1.5,
            r_dzone_m: mm(100.0),
            r_avoid_m: mm(100.0),
            r_wf_m: mm(20.0),
            r_stop_m: mm(5.0),
            k_rise: 10.0,
            t_morph_s: 0.5,
            k_morph: 1.5,
            theta_side_rad: deg(60.0),
            omega_min: 1.0,
            omega_max: 2.5,
            k_scale: 0.999,
            k_scale_step_s: 0.01,
            k_scale_min: 0.5,
            v_lock_mps: mm(70.0),
            v_trap_mps: mm(5.0),
            t_trap_s: 1.5,
            t_escape_s: 10.0,
            rejoin_m: mm(50.0),
            rejoin_span_m: mm(100.0),
            rejoin_min_speed: 0.0,
            rejoin_max_s: 20.0,
            rejoin_stall_s: 3.0,
            rejoin_progress_m: mm(10.0),
            rejoin_settle_s: 0.5,
        }
    }
}

impl Params {
    /// Every field with its name, for validation and for listing them in messages.
    pub fn fields(&self) -> [(&'static str, f64); 28] {
        [
            ("spacing_m", self.spacing_m),
            ("k_v_mps", self.k_v_mps),
            ("k_v_e0_m", self.k_v_e0_m),
            ("k_omega", self.k_omega),
            ("r_dzone_m", self.r_dzone_m),
            ("r_avoid_m", self.r_avoid_m),
            ("r_wf_m", self.r_wf_m),
            ("r_stop_m", self.r_stop_m),
            ("k_rise", self.k_rise),
            ("t_morph_s", self.t_morph_s),
            ("k_morph", self.k_morph),
            ("theta_side_rad", self.theta_side_rad),
            ("omega_min", self.omega_min),
            ("omega_max", self.omega_max),
            ("k_scale", self.k_scale),
            ("k_scale_step_s", self.k_scale_step_s),
            ("k_scale_min", self.k_scale_min),
            ("v_lock_mps", self.v_lock_mps),
            ("v_trap_mps", self.v_trap_mps),
            ("t_trap_s", self.t_trap_s),
            ("t_escape_s", self.t_escape_s),
            ("rejoin_m", self.rejoin_m),
            ("rejoin_span_m", self.rejoin_span_m),
            ("rejoin_min_speed", self.rejoin_min_speed),
            ("rejoin_max_s", self.rejoin_max_s),
            ("rejoin_stall_s", self.rejoin_stall_s),
            ("rejoin_progress_m", self.rejoin_progress_m),
            ("rejoin_settle_s", self.rejoin_settle_s),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_one_in_si() {
        let p = Params::default();
        assert_eq!(p.spacing_m, 0.36);
        assert_eq!(p.k_v_mps, 0.03);
        assert_eq!(p.r_dzone_m, 0.1);
        assert_eq!(p.r_wf_m, 0.02);
        assert_eq!(p.r_stop_m, 0.005);
        assert_eq!(p.v_lock_mps, 0.07);
        assert!((p.theta_side_rad - core::f64::consts::FRAC_PI_3).abs() < 1e-12);
        assert_eq!(p.k_scale, 0.999);
    }
}
