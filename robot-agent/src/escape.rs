//! Escaping local minima (Section III-E).
//!
//! A robot is trapped when its speed stays below V_trap for T_trap while it is away from its FP
//! (beyond R_dzone) with an obstacle within R_avoid: a robot waiting at its FP, or turning in
//! place towards it, or waiting for another robot to get out of its way, is not. (The paper's condition is only the speed; without the other two a
//! formation standing at its destination would "escape".) The robot then searches for a
//! heading theta_escape from the centre of its front arc outwards, one beam to the left and one
//! to the right at a time, for one where every object within R_avoid is beyond theta_side;
//! turns to it and drives for T_escape, then resumes the VC. The paper drives at "the magnitude
//! of its last v_final", which for a robot that is trapped by definition is about zero; we
//! drive at V_lock, the formation speed of the paper's experiments.

use crate::perception::Object;
use shared_types::geometry::wrap_angle;
use shared_types::params::Params;
use std::collections::VecDeque;

/// The escape state of one robot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Escape {
    /// (t_s, v_final) over the last T_trap while away from the FP with an obstacle near.
    recent: VecDeque<(f64, f64)>,
    /// While escaping: the heading to hold (world frame, rad), speed (m/s) and end time (s).
    pub active: Option<EscapeRun>,
}

/// An escape under way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EscapeRun {
    pub heading_rad: f64,
    pub speed_mps: f64,
    pub until_s: f64,
}

/// The first open heading from the centre of the front arc outwards: a body-frame bearing at
/// which every obstacle within R_avoid is more than 90 deg away, or failing that more than
/// theta_side (the paper's criterion) and along which
/// `path_open` says the way is clear (the paper's "an angle that offers an open path": in a
/// pocket, the wall at its end may lie just beyond R_avoid); `None` if there is none.
pub fn escape_bearing(
    objects: &[Object],
    path_open: &dyn Fn(f64) -> bool,
    resolution_rad: f64,
    p: &Params,
) -> Option<f64> {
    let near: Vec<&Object> = objects
        .iter()
        .filter(|o| !o.is_robot && o.distance_m <= p.r_avoid_m)
        .collect();
    let steps = (core::f64::consts::PI / resolution_rad.max(1e-3)).ceil() as usize;
    let search = |beyond: f64| {
        let open = |b: f64| {
            near.iter()
                .all(|o| wrap_angle(o.bearing_rad - b).abs() > beyond)
                && path_open(b)
        };
        (0..=steps)
            .flat_map(|k| [k as f64 * resolution_rad, -(k as f64) * resolution_rad])
            .find(|&b| open(b))
            .map(wrap_angle)
    };
    // First a heading that leads away from every near obstacle (beyond 90 deg); a robot pressed
    // against a wall that left it at just over theta_side would still close on it.
    search(p.theta_side_rad.max(core::f64::consts::FRAC_PI_2)).or_else(|| search(p.theta_side_rad))
}

impl Escape {
    /// Updates the trap timer and starts or ends an escape. `v_final_mps` is the speed the
    /// avoidance left, `away` whether the robot is beyond R_dzone of its FP, `straying`
    /// whether it is about to lose sight of its LLs: an escape ends there, before T_escape
    /// (the paper wants T_escape "short enough so that it does not stray from the
    /// formation", and no one time is, for every layout). Returns the escape under way, if any.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        t_s: f64,
        yaw_rad: f64,
        v_final_mps: f64,
        (away, straying): (bool, bool),
        objects: &[Object],
        path_open: &dyn Fn(f64) -> bool,
        resolution_rad: f64,
        p: &Params,
    ) -> Option<EscapeRun> {
        if let Some(run) = self.active {
            if t_s < run.until_s && !straying {
                return Some(run);
            }
            self.active = None;
            self.recent.clear();
        }
        let blocked = objects
            .iter()
            .any(|o| !o.is_robot && o.distance_m <= p.r_avoid_m);
        if !away || !blocked {
            self.recent.clear();
            return None;
        }
        self.recent.push_back((t_s, v_final_mps));
        while self
            .recent
            .front()
            .is_some_and(|&(t, _)| t_s - t > p.t_trap_s)
        {
            self.recent.pop_front();
        }
        let span = self.recent.front().map_or(0.0, |&(t, _)| t_s - t);
        let mean = self.recent.iter().map(|&(_, v)| v).sum::<f64>() / self.recent.len() as f64;
        if span < p.t_trap_s - 1e-9 || mean.abs() >= p.v_trap_mps {
            return None;
        }
        let bearing = escape_bearing(objects, path_open, resolution_rad, p)?;
        let run = EscapeRun {
            heading_rad: wrap_angle(yaw_rad + bearing),
            speed_mps: p.v_lock_mps,
            until_s: t_s + p.t_escape_s,
        };
        self.active = Some(run);
        Some(run)
    }
}

/// The command while escaping: turn to the escape heading, driving forwards as the robot comes
/// to face it, (m/s, rad/s).
pub fn escape_cmd(run: &EscapeRun, yaw_rad: f64, k_omega: f64) -> (f64, f64) {
    let err = wrap_angle(run.heading_rad - yaw_rad);
    // Turn in place until within 30 deg of it, then drive, more and more as it lines up.
    let v = if err.abs() < core::f64::consts::FRAC_PI_6 {
        run.speed_mps * err.cos()
    } else {
        0.0
    };
    (v, k_omega * err)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::units::deg;

    const ANY: fn(f64) -> bool = |_| true;

    fn obj(bearing_deg: f64, d_m: f64) -> Object {
        Object::obstacle_at(bearing_deg, d_m)
    }

    /// [`Escape::update`] with every escape path open and 1 deg beams.
    fn step(
        e: &mut Escape,
        t_s: f64,
        yaw_rad: f64,
        v_mps: f64,
        away_straying: (bool, bool),
        objects: &[Object],
        p: &Params,
    ) -> Option<EscapeRun> {
        e.update(
            t_s,
            yaw_rad,
            v_mps,
            away_straying,
            objects,
            &ANY,
            deg(1.0),
            p,
        )
    }

    #[test]
    fn searches_outwards_from_the_front() {
        let p = Params::default();
        let res = deg(1.0);
        // Nothing near: straight ahead.
        assert_eq!(escape_bearing(&[], &ANY, res, &p), Some(0.0));
        // A wall dead ahead: the first bearing leading away from it, left first: 91 deg.
        let b = escape_bearing(&[obj(0.0, 0.05)], &ANY, res, &p).unwrap();
        assert!((b - deg(91.0)).abs() < 1e-9, "{}", b.to_degrees());
        // Walls ahead and to the left (a corner): right, away from the wall ahead.
        let b = escape_bearing(&[obj(0.0, 0.05), obj(80.0, 0.05)], &ANY, res, &p).unwrap();
        assert!((b - deg(-91.0)).abs() < 1e-9, "{}", b.to_degrees());
        // Walls ahead, left and right but open behind-left: nothing is 90 deg from all three
        // within reach of the path, so the paper's theta_side decides: 61 deg past the right.
        let three = [obj(0.0, 0.05), obj(95.0, 0.05), obj(-95.0, 0.05)];
        let b = escape_bearing(&three, &ANY, res, &p).unwrap();
        assert!(b.abs() > deg(155.0), "{}", b.to_degrees());
        // A pocket whose end wall is beyond R_avoid: ahead is no open path, so out backwards
        // (the first bearing past 60 deg from both side walls and with a clear path).
        let sides = [obj(90.0, 0.07), obj(-90.0, 0.07)];
        let behind = |b: f64| b.abs() > deg(150.0);
        let b = escape_bearing(&sides, &behind, res, &p).unwrap();
        assert!((b.abs() - deg(151.0)).abs() < 1e-9, "{}", b.to_degrees());
        // Boxed in on four sides: no way out.
        let boxed = [
            obj(0.0, 0.05),
            obj(90.0, 0.05),
            obj(180.0, 0.05),
            obj(-90.0, 0.05),
        ];
        assert_eq!(escape_bearing(&boxed, &ANY, res, &p), None);
    }

    /// Jittering +-0.02 m/s in front of `wall` from t = 0 gets nowhere: trapped after T_trap
    /// (1.5 s), not before.
    fn until_trapped(e: &mut Escape, wall: &[Object], p: &Params) -> EscapeRun {
        let mut run = None;
        for k in 0..=75 {
            let v = if k % 2 == 0 { 0.02 } else { -0.02 };
            run = step(e, k as f64 * 0.02, 0.0, v, (true, false), wall, p);
            if k < 75 {
                assert!(run.is_none(), "not before T_trap (k = {k})");
            }
        }
        run.expect("trapped after 1.5 s")
    }

    #[test]
    fn trapped_only_after_t_trap_slow_away_from_the_fp() {
        let p = Params::default();
        let wall = [obj(0.0, 0.03)];
        let mut e = Escape::default();
        let run = until_trapped(&mut e, &wall, &p);
        assert!((run.heading_rad - deg(91.0)).abs() < 1e-9);
        assert_eq!(run.speed_mps, 0.07);
        assert!((run.until_s - 11.5).abs() < 1e-9);
        // It holds until T_escape has passed.
        assert_eq!(
            step(&mut e, 5.0, 1.0, 0.07, (true, false), &[], &p),
            Some(run)
        );
        assert_eq!(step(&mut e, 11.5, 1.0, 0.07, (true, false), &[], &p), None);
    }

    #[test]
    fn an_escape_ends_early_when_the_robot_strays_from_its_lls() {
        let p = Params::default();
        let wall = [obj(0.0, 0.03)];
        let mut e = Escape::default();
        let run = until_trapped(&mut e, &wall, &p);
        assert_eq!(
            step(&mut e, 3.0, 1.0, 0.07, (true, false), &[], &p),
            Some(run)
        );
        // 8.5 s before T_escape is over, its LLs near the edge of R_scan: the VC again.
        assert_eq!(step(&mut e, 3.02, 1.0, 0.07, (true, true), &[], &p), None);
        assert_eq!(e.active, None);
        // Trapped again only after another T_trap, not at once.
        for k in 0..75 {
            let t = 3.04 + k as f64 * 0.02;
            assert!(step(&mut e, t, 0.0, 0.0, (true, false), &wall, &p).is_none());
        }
    }

    #[test]
    fn not_trapped_at_the_fp_or_in_the_open_or_moving() {
        let p = Params::default();
        let wall = [obj(0.0, 0.03)];
        let mut e = Escape::default();
        for k in 0..200 {
            let t = k as f64 * 0.02;
            assert!(step(&mut e, t, 0.0, 0.0, (false, false), &wall, &p).is_none());
            assert!(step(&mut e, t, 0.0, 0.0, (true, false), &[], &p).is_none());
        }
        // Moving on beside a wall is not trapped.
        let mut e = Escape::default();
        for k in 0..200 {
            assert!(step(&mut e, k as f64 * 0.02, 0.0, 0.03, (true, false), &wall, &p).is_none());
        }
    }

    #[test]
    fn escape_command_turns_then_drives() {
        let run = EscapeRun {
            heading_rad: deg(90.0),
            speed_mps: 0.05,
            until_s: 10.0,
        };
        let (v, w) = escape_cmd(&run, 0.0, 1.5);
        assert!(v.abs() < 1e-12 && (w - 1.5 * deg(90.0)).abs() < 1e-12);
        let (v, w) = escape_cmd(&run, deg(90.0), 1.5);
        assert!((v - 0.05).abs() < 1e-12 && w.abs() < 1e-12);
    }
}
