//! Rejoining after a rebuild (Section IV, extended): while robots change places after a
//! failure, the FL slows the formation down so that they can catch up.
//!
//! The paper leaves the formation's speed alone during a rebuild. A follower behind its FP
//! closes on it only at its top speed less the formation's (0.13 - 0.07 m/s for our robots),
//! so a robot that has to move up a row, round the failed one, takes longer than 12 s. The FL
//! hears in its flags how far each follower is from its FP, and how far that FP lies ahead of
//! it; from a rebuild until every follower is back within `rejoin_m` of its FP, it drives at a
//! fraction of the formation's speed that falls with the largest such lag. (A robot that must
//! fall back to a FP behind it is helped by the formation going on, so only lags count.)

use shared_types::params::Params;

/// The fraction of the formation's speed for the farthest follower `d_max_m` from its FP:
/// 1 within `rejoin_m`, falling linearly to `rejoin_min_speed` at `rejoin_m + rejoin_span_m`
/// and beyond.
pub fn speed_factor(d_max_m: f64, p: &Params) -> f64 {
    if !d_max_m.is_finite() || p.rejoin_span_m <= 0.0 {
        return if d_max_m <= p.rejoin_m {
            1.0
        } else {
            p.rejoin_min_speed
        };
    }
    let over = ((d_max_m - p.rejoin_m) / p.rejoin_span_m).clamp(0.0, 1.0);
    1.0 - over * (1.0 - p.rejoin_min_speed)
}

/// Whether the formation is rejoining after a rebuild, since when (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rejoin {
    pub since_s: Option<f64>,
}

impl Rejoin {
    /// Starts at a rebuild (at `t_s`, s); ends at the first step at which every FP has its
    /// robot and every follower is within `rejoin_m` of its FP (`d_max_m` the farthest), or
    /// `rejoin_max_s` after the rebuild. Returns the speed factor for this step, from the
    /// largest lag `lag_max_m`.
    pub fn update(
        &mut self,
        t_s: f64,
        rebuilt: bool,
        complete: bool,
        d_max_m: f64,
        lag_max_m: f64,
        p: &Params,
    ) -> f64 {
        if rebuilt {
            self.since_s = Some(t_s);
        }
        let Some(since) = self.since_s else {
            return 1.0;
        };
        if (complete && d_max_m <= p.rejoin_m) || t_s - since >= p.rejoin_max_s {
            self.since_s = None;
            return 1.0;
        }
        speed_factor(lag_max_m, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_at_hand_computed_lags() {
        let p = Params {
            rejoin_span_m: 0.25,
            rejoin_min_speed: 0.25,
            ..Params::default()
        };
        assert_eq!(speed_factor(0.0, &p), 1.0);
        assert_eq!(speed_factor(0.05, &p), 1.0);
        // Half way through the span: 1 - 0.5 * 0.75.
        assert!((speed_factor(0.175, &p) - 0.625).abs() < 1e-12);
        assert!((speed_factor(0.30, &p) - 0.25).abs() < 1e-12);
        assert!((speed_factor(2.0, &p) - 0.25).abs() < 1e-12);
        assert_eq!(speed_factor(f64::NAN, &p), 0.25);
        // The defaults: full speed to 0.05 m, waiting from 0.15 m.
        let d = Params::default();
        assert!((speed_factor(0.10, &d) - 0.5).abs() < 1e-12);
        assert!(speed_factor(0.15, &d).abs() < 1e-12);
    }

    #[test]
    fn slows_only_from_a_rebuild_until_everyone_is_back() {
        let p = Params::default();
        let mut r = Rejoin::default();
        assert_eq!(r.update(0.0, false, true, 0.5, 0.5, &p), 1.0, "no rebuild");
        assert_eq!(
            r.update(1.0, true, false, 0.0, 0.0, &p),
            1.0,
            "FPs open, no lag"
        );
        assert_eq!(r.since_s, Some(1.0));
        assert_eq!(
            r.update(2.0, false, true, 0.30, 0.30, &p),
            0.0,
            "one lags: wait"
        );
        // Far from its FP but ahead of it: the formation need not wait.
        assert_eq!(r.update(3.0, false, true, 0.30, 0.0, &p), 1.0);
        assert!(r.since_s.is_some());
        assert_eq!(r.update(4.0, false, true, 0.04, 0.04, &p), 1.0);
        assert_eq!(r.since_s, None);
        assert_eq!(
            r.update(5.0, false, true, 0.3, 0.3, &p),
            1.0,
            "over until the next"
        );
    }

    #[test]
    fn gives_up_waiting_after_rejoin_max_s() {
        let p = Params::default();
        let mut r = Rejoin::default();
        r.update(10.0, true, true, 0.5, 0.5, &p);
        assert_eq!(r.update(29.9, false, true, 0.5, 0.5, &p), 0.0);
        assert_eq!(r.update(30.0, false, true, 0.5, 0.5, &p), 1.0);
        assert_eq!(r.since_s, None);
    }
}
