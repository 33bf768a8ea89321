//! Rejoining after a rebuild (Section IV, extended): while robots change places after a
//! failure, the FL holds the formation back so that they can get there.
//!
//! The paper leaves the formation's speed alone during a rebuild. A follower behind its FP
//! closes on it only at its top speed less the formation's (0.13 - 0.07 m/s for our robots),
//! so a robot that has to move up a row, round the failed one, takes longer than 12 s. The FL
//! hears in its flags how far each follower is from its FP and how far that FP lies ahead of
//! it. From a rebuild until every follower has been back within `rejoin_m` of its FP for
//! `rejoin_settle_s`:
//! - after a follower failed (or a robot joined), the FL drives at a fraction of the
//!   formation's speed that falls with the largest lag: a robot that must fall back to a FP
//!   behind it is helped by the formation going on;
//! - after the FL failed, the new FL stood in a row of followers, with the old FL's wreck
//!   just ahead: a formation that drives on meets the wreck while it re-forms, shrinks and
//!   morphs round it, and hands out new FPs before the old ones are reached. So the new FL
//!   stands until everyone is in place, and says so in its flags, which stops morph
//!   evaluations meanwhile; as long as the farthest follower keeps getting closer. Once it has
//!   not got closer by `rejoin_progress_m` for `rejoin_stall_s` (robots in each other's way,
//!   an FP beside the wreck), the FL goes back to waiting for lags only: the formation going
//!   on moves the FPs, and the robots, apart.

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

/// A follower whose FP lies this far ahead of it, m, holds the FL back outside a rejoin too.
pub const KEEP_UP_LAG_M: f64 = 0.4;
/// The least fraction of the formation's speed it holds back to: the FL never stops for it
/// (a follower trapped beside the path, `trap.toml`, gets out as its FP moves on; with the FL
/// stopped it stayed in the trap).
pub const KEEP_UP_MIN_SPEED: f64 = 0.25;

/// The fraction of the formation's speed outside a rejoin, for the largest lag `lag_max_m`
/// (how far a follower's FP lies ahead of it): 1 up to [`KEEP_UP_LAG_M`], then falling as
/// [`speed_factor`] falls beyond `rejoin_m`, to [`KEEP_UP_MIN_SPEED`]. Not in the paper,
/// whose FL does not wait: at speed, a follower held up in a taper lost sight of a leader
/// that drove on.
pub fn keep_up_factor(lag_max_m: f64, p: &Params) -> f64 {
    if lag_max_m > KEEP_UP_LAG_M {
        speed_factor(lag_max_m - KEEP_UP_LAG_M + p.rejoin_m, p).max(KEEP_UP_MIN_SPEED)
    } else {
        1.0
    }
}

/// What a rebuild replaced, which decides what the formation waits for while it rejoins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rebuilt {
    /// A follower failed, or a robot joined: the FL waits for followers whose FP lies ahead.
    Follower,
    /// The FL failed: the new FL stands while the formation re-forms round it, as long as
    /// the farthest follower gets closer.
    Leader,
}

/// Whether the formation is rejoining after a rebuild, since when (s), and how it is going.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rejoin {
    pub since_s: Option<f64>,
    /// The formation waits for every follower, not only the lagging ones.
    hold: bool,
    /// The farthest follower's smallest distance from its FP so far, m, and when, s.
    best: Option<(f64, f64)>,
    /// The farthest follower has stopped getting closer: the FL waits for lags only.
    pub stalled: bool,
    /// Since when every follower has been within `rejoin_m` of its FP, s.
    in_place_since: Option<f64>,
}

impl Rejoin {
    /// Starts at a rebuild (at `t_s`, s); ends at the first step at which every FP has its
    /// robot and every follower is within `rejoin_m` of its FP (`d_max_m` the farthest), or
    /// `rejoin_max_s` after the rebuild. Returns the speed factor for this step: from the
    /// largest lag `lag_max_m`; after an FL failure from the farthest follower's distance
    /// `d_max_m`, until that has stalled.
    pub fn update(
        &mut self,
        t_s: f64,
        rebuilt: Option<Rebuilt>,
        complete: bool,
        d_max_m: f64,
        lag_max_m: f64,
        p: &Params,
    ) -> f64 {
        if let Some(r) = rebuilt {
            *self = Rejoin {
                since_s: Some(t_s),
                hold: r == Rebuilt::Leader,
                best: None,
                stalled: false,
                in_place_since: None,
            };
        }
        let Some(since) = self.since_s else {
            return 1.0;
        };
        // In place for a while, not for a step: the distances are the agents' own, from noisy
        // markers, and one step of them all just under rejoin_m is often noise.
        let in_place = complete && d_max_m <= p.rejoin_m;
        self.in_place_since = in_place.then(|| self.in_place_since.unwrap_or(t_s));
        let settled = self
            .in_place_since
            .is_some_and(|at| t_s - at >= p.rejoin_settle_s);
        if settled || t_s - since >= p.rejoin_max_s {
            *self = Rejoin::default();
            return 1.0;
        }
        // Progress counts once every FP has its robot (until then the distances are not all in).
        match self.best {
            _ if !complete => {}
            Some((d, _)) if d_max_m > d - p.rejoin_progress_m => {}
            _ => self.best = Some((d_max_m, t_s)),
        }
        let since_best = self.best.map_or(0.0, |(_, at)| t_s - at);
        self.stalled |= since_best >= p.rejoin_stall_s;
        if self.holding() {
            // Standing, not creeping: a formation creeping on moves every FP with it, towards
            // the wreck.
            p.rejoin_min_speed
        } else {
            speed_factor(lag_max_m, p)
        }
    }

    /// Whether the FL is holding the formation for every follower away from its FP (rejoining
    /// after an FL failure, not stalled).
    pub fn holding(&self) -> bool {
        self.since_s.is_some() && self.hold && !self.stalled
    }

    /// The FPs changed (a morph): distances from the old ones say nothing of progress to the
    /// new ones, which is measured afresh.
    pub fn restart_progress(&mut self) {
        self.best = None;
        self.stalled = false;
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
    fn outside_a_rejoin_a_follower_far_behind_slows_the_leader() {
        let d = Params::default();
        assert_eq!(keep_up_factor(0.0, &d), 1.0);
        assert_eq!(keep_up_factor(0.4, &d), 1.0);
        // 0.45 m: half way through the 0.1 m span, the FL at half speed; from 0.5 m at a
        // quarter, never stopped.
        assert!((keep_up_factor(0.45, &d) - 0.5).abs() < 1e-12);
        assert_eq!(keep_up_factor(0.5, &d), 0.25);
        assert_eq!(keep_up_factor(3.0, &d), 0.25);
        assert_eq!(keep_up_factor(f64::NAN, &d), 1.0);
    }

    const FOLLOWER: Option<Rebuilt> = Some(Rebuilt::Follower);
    const LEADER: Option<Rebuilt> = Some(Rebuilt::Leader);

    #[test]
    fn after_a_follower_failed_it_slows_for_lags_until_everyone_is_back() {
        let p = Params::default();
        let mut r = Rejoin::default();
        assert_eq!(r.update(0.0, None, true, 0.5, 0.5, &p), 1.0, "no rebuild");
        assert_eq!(
            r.update(1.0, FOLLOWER, false, 0.0, 0.0, &p),
            1.0,
            "FPs open, no lag"
        );
        assert_eq!(r.since_s, Some(1.0));
        assert!(!r.holding());
        assert_eq!(
            r.update(2.0, None, true, 0.30, 0.30, &p),
            0.0,
            "one lags: wait"
        );
        // Far from its FP but ahead of it: the formation need not wait.
        assert_eq!(r.update(3.0, None, true, 0.30, 0.0, &p), 1.0);
        // A lag of 0.10 m: half speed (0.05 m over rejoin_m, of a 0.1 m span).
        assert!((r.update(3.5, None, true, 0.30, 0.10, &p) - 0.5).abs() < 1e-12);
        // Everyone within rejoin_m: over once that has lasted rejoin_settle_s (0.5 s).
        assert_eq!(r.update(4.0, None, true, 0.04, 0.04, &p), 1.0);
        assert!(r.since_s.is_some());
        assert_eq!(r.update(4.49, None, true, 0.04, 0.04, &p), 1.0);
        assert!(r.since_s.is_some());
        assert_eq!(r.update(4.5, None, true, 0.04, 0.04, &p), 1.0);
        assert_eq!(r.since_s, None);
        assert_eq!(
            r.update(5.0, None, true, 0.3, 0.3, &p),
            1.0,
            "over until the next"
        );
    }

    #[test]
    fn one_step_in_place_is_not_settled() {
        let p = Params::default();
        let mut r = Rejoin::default();
        r.update(0.0, LEADER, true, 0.3, 0.0, &p);
        r.update(1.0, None, true, 0.04, 0.0, &p);
        // Out again before rejoin_settle_s: the clock starts over.
        assert_eq!(r.update(1.2, None, true, 0.06, 0.0, &p), 0.0);
        assert_eq!(r.update(1.3, None, true, 0.04, 0.0, &p), 0.0);
        assert_eq!(r.update(1.7, None, true, 0.04, 0.0, &p), 0.0);
        assert!(r.holding());
        assert_eq!(r.update(1.8, None, true, 0.04, 0.0, &p), 1.0);
        assert_eq!(r.since_s, None);
    }

    #[test]
    fn after_the_fl_failed_it_stands_while_the_farthest_gets_closer() {
        let p = Params::default();
        let mut r = Rejoin::default();
        assert_eq!(r.update(10.0, LEADER, false, 0.0, 0.0, &p), 0.0);
        assert!(r.holding());
        // Far from its FP, though ahead of it; then only just beyond rejoin_m: still standing.
        assert_eq!(r.update(10.5, None, true, 0.40, 0.0, &p), 0.0);
        assert_eq!(r.update(11.0, None, true, 0.35, 0.0, &p), 0.0);
        // Closer by less than rejoin_progress_m (0.01 m) since 11 s.
        assert_eq!(r.update(12.0, None, true, 0.345, 0.0, &p), 0.0);
        assert_eq!(r.update(13.9, None, true, 0.342, 0.0, &p), 0.0);
        assert!(r.holding());
        // rejoin_stall_s (3 s) after the last progress: stalled, only lags hold it now.
        assert_eq!(r.update(14.0, None, true, 0.342, 0.0, &p), 1.0);
        assert!(r.stalled && !r.holding());
        assert_eq!(r.update(15.0, None, true, 0.3, 0.3, &p), 0.0);
        // A morph hands out new FPs: progress to them is measured afresh.
        r.restart_progress();
        assert!(r.holding());
        assert_eq!(r.update(16.0, None, true, 0.3, 0.0, &p), 0.0);
        // The next rebuild starts afresh, after a follower failure without holding.
        assert_eq!(r.update(17.0, FOLLOWER, true, 0.3, 0.0, &p), 1.0);
        assert!(!r.holding());
    }

    #[test]
    fn progress_counts_only_once_every_fp_has_its_robot() {
        let p = Params::default();
        let mut r = Rejoin::default();
        // Until the FPs are all taken (no distances from some), no stall is measured.
        r.update(10.0, LEADER, false, 0.0, 0.0, &p);
        assert_eq!(r.update(14.0, None, false, 0.0, 0.0, &p), 0.0);
        assert!(r.holding());
        assert_eq!(r.update(14.5, None, true, 0.3, 0.0, &p), 0.0);
        assert_eq!(r.update(17.4, None, true, 0.3, 0.0, &p), 0.0);
        assert_eq!(r.update(17.5, None, true, 0.3, 0.0, &p), 1.0);
    }

    #[test]
    fn gives_up_waiting_after_rejoin_max_s() {
        let p = Params::default();
        let mut r = Rejoin::default();
        r.update(10.0, FOLLOWER, true, 0.5, 0.5, &p);
        assert_eq!(r.update(29.9, None, true, 0.5, 0.5, &p), 0.0);
        assert_eq!(r.update(30.0, None, true, 0.5, 0.5, &p), 1.0);
        assert_eq!(r.since_s, None);
    }
}
