//! Formation scaling (Section III-B, eqs. 14-15).
//!
//! While any robot of the formation sees an obstacle within R_scan (and says so in its flags),
//! every robot shrinks the distance constraints by K_scale per `k_scale_step_s`; when none does,
//! they grow back by the same rate. The scale is replicated: every agent computes it from the
//! same flags, so all agree on it. It never goes below K_scale_min, nor below the scale at
//! which neighbours would come within R_avoid of each other (the paper's "such that the robots
//! do not get within R_avoid of other robots"), nor above 1.

use shared_types::params::Params;

/// The smallest scale: K_scale_min, or more if neighbours at that scale would be closer than
/// a diameter plus R_avoid (centre to centre).
pub fn min_scale(p: &Params, diameter_m: f64) -> f64 {
    let keep_apart = (diameter_m + p.r_avoid_m) / p.spacing_m;
    p.k_scale_min.max(keep_apart).min(1.0)
}

/// The factor for one control step of `dt_s`.
pub fn step_factor(p: &Params, dt_s: f64) -> f64 {
    p.k_scale.powf(dt_s / p.k_scale_step_s)
}

/// Eqs. (14)-(15): the scale after one step, given whether any robot saw an obstacle.
pub fn next_scale(scale: f64, obstacle_seen: bool, p: &Params, dt_s: f64, min: f64) -> f64 {
    let k = step_factor(p, dt_s);
    if obstacle_seen {
        (scale * k).max(min)
    } else {
        (scale / k).min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_scale_keeps_neighbours_out_of_r_avoid() {
        let p = Params::default();
        // (0.12 + 0.10) / 0.36 = 0.611 > K_scale_min 0.5.
        assert!((min_scale(&p, 0.12) - 0.22 / 0.36).abs() < 1e-12);
        let wide = Params {
            spacing_m: 1.0,
            ..Params::default()
        };
        assert_eq!(min_scale(&wide, 0.12), 0.5);
    }

    #[test]
    fn shrinks_and_grows_by_k_scale_per_period() {
        let p = Params::default();
        // dt = 0.02 s is two periods of 0.01 s: 0.999^2 per step.
        let s = next_scale(1.0, true, &p, 0.02, 0.5);
        assert!((s - 0.998001).abs() < 1e-12);
        assert!((next_scale(s, false, &p, 0.02, 0.5) - 1.0).abs() < 1e-12);
        assert_eq!(next_scale(1.0, false, &p, 0.02, 0.5), 1.0);
        assert_eq!(next_scale(0.5001, true, &p, 0.02, 0.5), 0.5);
    }

    #[test]
    fn growing_back_from_half_size_takes_6_9_s() {
        let p = Params::default();
        let (mut s, mut t) = (0.5, 0.0f64);
        while s < 1.0 {
            s = next_scale(s, false, &p, 0.02, 0.5);
            t += 0.02;
        }
        // ln 2 / -ln 0.999 = 692.8 periods of 10 ms.
        assert!((t - 6.94).abs() < 0.03, "{t}");
    }
}
