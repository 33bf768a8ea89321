//! The formation as every agent holds it: the assignment in use, the scale of its constraints,
//! and the morph evaluations. Replicated, not coordinated: every agent advances it with the
//! same bids and flags, so every agent holds the same formation.

use crate::assignment::{Assignment, Bid, Phase};
use crate::morphing::choose;
use crate::round::{Answers, RoundId, Rounds};
use crate::scaling::next_scale;
use shared_types::params::Params;
use shared_types::shape::ShapeKind;

/// The leader election waits at most this many rounds for every robot to bid.
pub const ELECTION_PATIENCE_ROUNDS: u32 = 25;
/// A candidate shape that has had this many rounds with nothing assigned is given up.
const STALL_ROUNDS: u32 = 5;

/// What the formation heard from every agent's newest flags.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Heard {
    /// Some robot sees an obstacle within R_scan (scaling).
    pub obstacle_in_scan: bool,
    /// Some robot sees an obstacle within R_avoid (consider morphing).
    pub obstacle_in_avoid: bool,
    /// Some robot asks for a rebuild, in this epoch.
    pub rebuild: Option<Request>,
    /// The FL holds the formation while it re-forms after a rebuild: no morph evaluation
    /// (the robots are away from their FPs on purpose, and the costs of the shapes would
    /// measure that rather than the obstacle).
    pub held: bool,
}

/// A request for a rebuild (Section IV), as a flag carries it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Request {
    /// The FP to rebuild from.
    pub from_fp: usize,
    /// The robot that failed, or that joins.
    pub robot: usize,
    pub joins: bool,
    /// The epoch the request is about.
    pub epoch: u32,
}

/// Something that happened to the formation in a step.
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// Every FP of the assignment in use has its robot.
    Assigned,
    /// The formation took another shape.
    Morphed { from: ShapeKind, to: ShapeKind },
    /// The formation is rebuilt from `from_fp` on: `robot` failed, or joined.
    Rebuilt {
        from_fp: usize,
        robot: usize,
        joined: bool,
    },
}

/// Reruns of the assignment for several shapes, to choose one.
#[derive(Clone, Debug, PartialEq)]
struct Evaluation {
    candidates: Vec<Assignment>,
    /// Back to the starting shape once clear of obstacles: no hysteresis.
    regenerate: bool,
}

impl Evaluation {
    fn finished(&self) -> bool {
        self.candidates
            .iter()
            .all(|c| c.phase == Phase::Done || c.stalled_rounds >= STALL_ROUNDS)
    }
}

/// The replicated formation state.
#[derive(Clone, Debug, PartialEq)]
pub struct Formation {
    /// Counts the assignment processes started; bids carry it.
    pub epoch: u32,
    /// The assignment in use.
    pub current: Assignment,
    pub start_shape: ShapeKind,
    /// What morphing may choose from.
    pub shapes: Vec<ShapeKind>,
    /// Scale of the constraints (`min_scale` to 1).
    pub scale: f64,
    pub min_scale: f64,
    pub last_morph_s: Option<f64>,
    evaluation: Option<Evaluation>,
    rounds: Rounds,
    /// Robots the leader election waits for, and the rounds it has waited.
    expected_robots: usize,
    election_rounds: u32,
    /// Robots known to have failed (they stay in the world as obstacles).
    pub failed: Vec<usize>,
    /// The robots of the formation (the first election's bidders, less those that failed, and
    /// those that joined), in order.
    pub members: Vec<usize>,
    /// Whether every FP has had its robot once: the formation has set off, and a rebuild
    /// does not stop it again.
    pub set_off: bool,
    /// Rebuilds so far, and the last one: the FP it started from, the robot that failed or
    /// joined.
    pub rebuilds: u32,
    pub last_rebuild: Option<Request>,
}

impl Formation {
    pub fn new(
        start_shape: ShapeKind,
        shapes: Vec<ShapeKind>,
        spacing_m: f64,
        min_scale: f64,
        round_timeout_steps: u64,
    ) -> Self {
        Self {
            epoch: 0,
            current: Assignment::new(start_shape, spacing_m),
            start_shape,
            shapes,
            scale: 1.0,
            min_scale,
            last_morph_s: None,
            evaluation: None,
            rounds: Rounds::new(round_timeout_steps),
            expected_robots: 0,
            election_rounds: 0,
            failed: vec![],
            members: vec![],
            set_off: false,
            rebuilds: 0,
            last_rebuild: None,
        }
    }

    /// Whether a round opened at this step: the agent answers it, if it is one of
    /// [`Formation::answering`], with its bids for [`Formation::bidding`].
    pub fn round_opened_at(&self, step: u64) -> bool {
        self.rounds.opened_at(step)
    }

    /// The open round, if one is.
    pub fn open_round(&self) -> Option<RoundId> {
        self.rounds.open_number().map(|round| RoundId {
            epoch: self.epoch,
            round,
        })
    }

    /// The open round, else the next: answers to earlier rounds are of no use any more.
    pub fn round_id(&self) -> RoundId {
        RoundId {
            epoch: self.epoch,
            round: self.rounds.current_number(),
        }
    }

    /// Whether a round is open (between rounds only an agent ahead of this one sends bids).
    pub fn round_open(&self) -> bool {
        self.rounds.is_open()
    }

    /// Opens a round at `step`, whatever the phase (tests that set the assignment by hand).
    #[cfg(test)]
    pub(crate) fn open_round_for_test(&mut self, step: u64) {
        self.rounds.open(step);
    }

    #[cfg(test)]
    pub(crate) fn close_round_for_test(&mut self) {
        self.rounds.close();
    }

    /// The robots that answer the open round: those without an FP in an assignment that
    /// takes bids (in the first election every robot of the run, from 0), ascending.
    pub fn answering(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.members.len().max(self.expected_robots));
        let mut taken = vec![];
        for a in self.bidding() {
            if a.phase == Phase::ElectLeader {
                match self.members.is_empty() {
                    true => out.extend(0..self.expected_robots),
                    false => out.extend_from_slice(&self.members),
                }
                continue;
            }
            // A mask, not a sorted list to search: this runs every step of an open round.
            taken.clear();
            a.mark_robots_with_fps(&mut taken);
            let free = |m: &&usize| !taken.get(**m).copied().unwrap_or(false);
            out.extend(self.members.iter().filter(free));
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Which robots have an FP in an assignment that takes bids, by robot index (a robot
    /// beyond the end has none): a pass ([`Answers::passed`]) holds while none it names has.
    pub fn has_fp(&self) -> Vec<bool> {
        let mut out = vec![];
        for a in self.bidding() {
            a.mark_robots_with_fps(&mut out);
        }
        out
    }

    /// Whether the open round may be answered by a pass: every assignment that takes bids
    /// goes FP by FP from the LLs in sight (not the election of the FL, where every robot
    /// bids, nor the global assignment after the FL failed, bid from the FL's marker).
    pub fn takes_passes(&self) -> bool {
        let bidding = self.bidding();
        !bidding.is_empty()
            && bidding
                .iter()
                .all(|a| a.phase == Phase::Assigning && !a.global)
    }

    /// The assignments that take bids in the open round.
    pub fn bidding(&self) -> Vec<&Assignment> {
        let mut out = vec![];
        if self.current.phase != Phase::Done {
            out.push(&self.current);
        }
        if let Some(e) = &self.evaluation {
            out.extend(e.candidates.iter().filter(|c| c.phase != Phase::Done));
        }
        out
    }

    /// Whether a morph evaluation is under way.
    pub fn evaluating(&self) -> bool {
        self.evaluation.is_some()
    }

    /// One step: scale, resolve the round if it is due, finish or start an evaluation, open
    /// the next round. `answers` gives what was heard in a round.
    pub fn step(
        &mut self,
        step: u64,
        t_s: f64,
        dt_s: f64,
        heard: Heard,
        answers: &dyn Fn(RoundId) -> Answers,
        p: &Params,
    ) -> Vec<Change> {
        let mut changes = vec![];
        // A request from an earlier epoch is about an assignment no longer in use.
        let request = heard.rebuild.filter(|r| r.epoch == self.epoch);
        if let Some(change) = request.and_then(|r| self.rebuild(r)) {
            changes.push(change);
        }
        self.scale = next_scale(self.scale, heard.obstacle_in_scan, p, dt_s, self.min_scale);

        let id = self.round_id();
        let mut heard_in_round: Option<Answers> = None;
        let due = self.rounds.due(step, || {
            let a = answers(id);
            let all = if self.takes_passes() {
                a.all_of_or_passed(&self.answering(), &self.has_fp())
            } else {
                a.all_of(&self.answering())
            };
            heard_in_round = Some(a);
            all
        });
        if due {
            let heard_bids = heard_in_round.unwrap_or_else(|| answers(id)).bids;
            if self.current.phase == Phase::ElectLeader && !self.election_complete(&heard_bids) {
                // Wait (a while) for every robot of the run to bid, so that a robot whose
                // marker was missing at the first round is not left out of the formation.
                self.election_rounds += 1;
            } else if self.current.phase != Phase::Done {
                let electing = self.current.phase == Phase::ElectLeader;
                self.current.resolve(&heard_bids);
                if electing && self.members.is_empty() {
                    self.members = bidders(&heard_bids, self.current.kind);
                }
                if self.current.phase == Phase::Done {
                    self.set_off = true;
                    changes.push(Change::Assigned);
                }
            }
            if let Some(e) = &mut self.evaluation {
                for c in e.candidates.iter_mut() {
                    c.resolve(&heard_bids);
                }
            }
            self.rounds.close();
        }

        if self.evaluation.as_ref().is_some_and(Evaluation::finished) {
            let e = self.evaluation.take().expect("checked");
            if let Some(change) = self.decide(e, t_s, p) {
                changes.push(change);
            }
        }

        if self.evaluation.is_none() && self.current.phase == Phase::Done {
            self.maybe_evaluate(heard);
        }
        if !self.rounds.is_open()
            && (self.current.phase != Phase::Done || self.evaluation.is_some())
        {
            self.rounds.open(step);
        }
        changes
    }

    /// Section IV: a member failed, or a new robot joins; rebuild the last shape for the
    /// members from the request's FP on: a failed robot's own FP (the FP its rebuild had
    /// reached if it had none), a newcomer's nearest neighbour's (never the FL's); from the
    /// election if the FL failed. Every agent does it at the same step, on the same request.
    fn rebuild(&mut self, r: Request) -> Option<Change> {
        let from_fp = if r.joins {
            if !self.set_off || self.members.contains(&r.robot) || self.failed.contains(&r.robot) {
                return None;
            }
            self.members.push(r.robot);
            self.members.sort_unstable();
            r.from_fp.max(1)
        } else {
            if !self.members.contains(&r.robot) {
                return None;
            }
            self.members.retain(|&m| m != r.robot);
            self.failed.push(r.robot);
            self.current.fp_of(r.robot).unwrap_or(r.from_fp)
        };
        self.current = self.current.rebuilt(from_fp, &self.members);
        self.expected_robots = self.members.len();
        self.election_rounds = 0;
        self.evaluation = None;
        self.epoch += 1;
        self.rounds.restart();
        self.rebuilds += 1;
        self.last_rebuild = Some(Request { from_fp, ..r });
        Some(Change::Rebuilt {
            from_fp,
            robot: r.robot,
            joined: r.joins,
        })
    }

    /// A newcomer takes on the formation the others hold, as their flags tell it: the shape,
    /// the robot at every FP (FP 0 first), the epoch and the scale. It is then in step with
    /// them and can ask to join.
    pub fn adopt(&mut self, kind: ShapeKind, robot_of_fp: Vec<usize>, epoch: u32, scale: f64) {
        let Some(&fl) = robot_of_fp.first() else {
            return;
        };
        let mut a = Assignment::with_leader(kind, self.current.spacing_m, robot_of_fp.len(), fl);
        a.robot_of_fp = robot_of_fp.iter().map(|&r| Some(r)).collect();
        a.phase = Phase::Done;
        self.members = robot_of_fp;
        self.members.sort_unstable();
        self.expected_robots = self.members.len();
        self.current = a;
        self.epoch = epoch;
        self.scale = scale.clamp(self.min_scale, 1.0);
        self.set_off = true;
        self.evaluation = None;
        self.rounds.restart();
    }

    fn election_complete(&self, bids: &[Bid]) -> bool {
        bidders(bids, self.current.kind).len() >= self.expected_robots
            || self.election_rounds >= ELECTION_PATIENCE_ROUNDS
    }

    /// Sets how many robots the leader election waits for (at most
    /// [`ELECTION_PATIENCE_ROUNDS`] rounds).
    pub fn expecting(mut self, robots: usize) -> Self {
        self.expected_robots = robots;
        self
    }

    /// Closes rounds only at the steps of turn `turn` of `turns` (see
    /// [`crate::config::AgentConfig::round_turns`]).
    pub fn taking_turns(mut self, turns: u64, turn: u64) -> Self {
        self.rounds = self.rounds.taking_turns(turns, turn);
        self
    }

    /// Whether to take in the answers heard at `step` (see [`Rounds::takes_answers_at`]).
    pub fn takes_answers_at(&self, step: u64, last_look: Option<u64>) -> bool {
        self.rounds.takes_answers_at(step, last_look)
    }

    fn maybe_evaluate(&mut self, heard: Heard) {
        let Some(fl) = self.current.leader() else {
            return;
        };
        if heard.held {
            return;
        }
        let n = self.current.shape.len();
        let spacing = self.current.spacing_m;
        let (kinds, regenerate) = if heard.obstacle_in_avoid {
            (self.shapes.clone(), false)
        } else if !heard.obstacle_in_scan && self.current.kind != self.start_shape {
            (vec![self.start_shape], true)
        } else {
            return;
        };
        self.epoch += 1;
        self.rounds.restart();
        let candidates = kinds
            .into_iter()
            .map(|k| Assignment::with_leader(k, spacing, n, fl))
            .collect();
        self.evaluation = Some(Evaluation {
            candidates,
            regenerate,
        });
    }

    fn decide(&mut self, e: Evaluation, t_s: f64, p: &Params) -> Option<Change> {
        let done = |c: &&Assignment| c.phase == Phase::Done;
        let pick = if e.regenerate {
            let timer_ok = self.last_morph_s.is_none_or(|m| t_s - m >= p.t_morph_s);
            e.candidates
                .iter()
                .find(done)
                .filter(|_| timer_ok)
                .map(|c| c.kind)
        } else {
            let totals: Vec<(ShapeKind, f64)> = e
                .candidates
                .iter()
                .filter(done)
                .map(|c| (c.kind, c.total_cost_m()))
                .collect();
            choose(self.current.kind, &totals, t_s, self.last_morph_s, p)
        }?;
        let next = e.candidates.into_iter().find(|c| c.kind == pick)?;
        let from = self.current.kind;
        self.current = next;
        self.last_morph_s = Some(t_s);
        Some(Change::Morphed { from, to: pick })
    }
}

/// The robots that bid for FP 0 of `kind`, in order.
fn bidders(bids: &[Bid], kind: ShapeKind) -> Vec<usize> {
    let mut out: Vec<usize> = bids
        .iter()
        .filter(|b| b.fp == 0 && b.shape == kind)
        .map(|b| b.robot)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ShapeKind::*;

    const P: fn() -> Params = Params::default;

    fn no_bids(_: RoundId) -> Answers {
        Answers::default()
    }

    /// A formation of 3 with robot 0 leading, in `shape`, assigned.
    fn assigned(shape: ShapeKind) -> Formation {
        let mut f = Formation::new(shape, vec![Line, Equilateral, Right], 0.36, 0.611, 1);
        f.current = Assignment::with_leader(shape, 0.36, 3, 0);
        f.current.robot_of_fp = vec![Some(0), Some(1), Some(2)];
        f.current.phase = Phase::Done;
        f
    }

    #[test]
    fn an_obstacle_within_r_avoid_starts_an_evaluation_of_every_shape() {
        let mut f = assigned(Equilateral);
        let heard = Heard {
            obstacle_in_scan: true,
            obstacle_in_avoid: true,
            ..Heard::default()
        };
        f.step(10, 0.2, 0.02, heard, &no_bids, &P());
        assert!(f.evaluating());
        assert_eq!(f.epoch, 1);
        assert!(f.round_opened_at(10));
        let kinds: Vec<ShapeKind> = f.bidding().iter().map(|a| a.kind).collect();
        assert_eq!(kinds, vec![Line, Equilateral, Right]);
    }

    #[test]
    fn no_evaluation_starts_while_the_fl_holds_the_formation() {
        let mut f = assigned(Line);
        let held = Heard {
            obstacle_in_scan: true,
            obstacle_in_avoid: true,
            held: true,
            ..Heard::default()
        };
        f.step(10, 0.2, 0.02, held, &no_bids, &P());
        assert!(!f.evaluating());
        assert_eq!(f.epoch, 0);
        // Nor the regeneration to the starting shape (Line is not it).
        let mut f = assigned(Line);
        f.start_shape = Equilateral;
        let clear = Heard {
            held: true,
            ..Heard::default()
        };
        f.step(10, 0.2, 0.02, clear, &no_bids, &P());
        assert!(!f.evaluating());
        // Once it lets go, the obstacle starts one.
        f.step(
            20,
            0.4,
            0.02,
            Heard {
                held: false,
                ..held
            },
            &no_bids,
            &P(),
        );
        assert!(f.evaluating());
    }

    #[test]
    fn morphs_to_the_clearly_cheaper_shape_and_back_when_clear() {
        let mut f = assigned(Equilateral);
        let heard = Heard {
            obstacle_in_scan: true,
            obstacle_in_avoid: true,
            ..Heard::default()
        };
        f.step(10, 0.2, 0.02, heard, &no_bids, &P());
        // Line: 0.02 + 0.03; equilateral 0.2 + 0.3; right 0.2 + 0.2, for FP1 then FP2.
        let cost = |k: ShapeKind, fp: usize| match (k, fp) {
            (Line, 1) => 0.02,
            (Line, _) => 0.03,
            (Equilateral, 1) => 0.2,
            (Equilateral, _) => 0.3,
            (_, _) => 0.2,
        };
        let round = |fp: usize| {
            move |_: RoundId| -> Answers {
                let robot = fp; // robot 1 takes FP1, robot 2 FP2
                [Line, Equilateral, Right]
                    .into_iter()
                    .map(|shape| Bid {
                        robot,
                        shape,
                        fp,
                        cost_m: cost(shape, fp),
                    })
                    .collect()
            }
        };
        f.step(11, 0.22, 0.02, heard, &round(1), &P());
        let changes = f.step(12, 0.24, 0.02, heard, &round(2), &P());
        assert_eq!(
            changes,
            vec![Change::Morphed {
                from: Equilateral,
                to: Line
            }]
        );
        assert_eq!(f.current.kind, Line);
        assert!((f.current.total_cost_m() - 0.05).abs() < 1e-12);
        // Clear of obstacles: back to the starting shape once the morph timer allows.
        let clear = Heard::default();
        f.step(13, 0.26, 0.02, clear, &no_bids, &P());
        assert!(f.evaluating(), "regeneration starts");
        f.step(
            14,
            0.28,
            0.02,
            clear,
            &|_| -> Answers {
                Answers::from(vec![Bid {
                    robot: 1,
                    shape: Equilateral,
                    fp: 1,
                    cost_m: 0.3,
                }])
            },
            &P(),
        );
        let early = f.step(
            15,
            0.30,
            0.02,
            clear,
            &|_| -> Answers {
                Answers::from(vec![Bid {
                    robot: 2,
                    shape: Equilateral,
                    fp: 2,
                    cost_m: 0.3,
                }])
            },
            &P(),
        );
        assert!(early.is_empty(), "within T_morph of the last morph");
        assert_eq!(f.current.kind, Line);
        // A later evaluation succeeds.
        let mut t = 0.32;
        for k in 16..60 {
            let bids = |_: RoundId| {
                Answers::from(vec![
                    Bid {
                        robot: 1,
                        shape: Equilateral,
                        fp: 1,
                        cost_m: 0.3,
                    },
                    Bid {
                        robot: 2,
                        shape: Equilateral,
                        fp: 2,
                        cost_m: 0.3,
                    },
                ])
            };
            if !f.step(k, t, 0.02, clear, &bids, &P()).is_empty() {
                break;
            }
            t += 0.02;
        }
        assert_eq!(f.current.kind, Equilateral);
        assert!(t - 0.24 >= 0.5 - 1e-9);
    }

    #[test]
    fn scale_shrinks_while_obstacles_are_seen_and_grows_back() {
        let mut f = assigned(Line);
        for k in 0..2000 {
            f.step(
                k,
                k as f64 * 0.02,
                0.02,
                Heard {
                    obstacle_in_scan: true,
                    obstacle_in_avoid: false,
                    ..Heard::default()
                },
                &no_bids,
                &P(),
            );
        }
        assert!((f.scale - 0.611).abs() < 1e-9);
        for k in 2000..4000 {
            f.step(k, k as f64 * 0.02, 0.02, Heard::default(), &no_bids, &P());
        }
        assert_eq!(f.scale, 1.0);
    }

    #[test]
    fn a_shape_nobody_can_bid_for_is_given_up() {
        let mut f = assigned(Equilateral);
        let heard = Heard {
            obstacle_in_scan: true,
            obstacle_in_avoid: true,
            ..Heard::default()
        };
        for k in 10..30 {
            f.step(k, k as f64 * 0.02, 0.02, heard, &no_bids, &P());
        }
        // Evaluations come and go; without bids nothing changes.
        assert_eq!(f.current.kind, Equilateral);
        assert!(
            f.epoch >= 2,
            "a stalled evaluation ends and a new one starts"
        );
    }
}

#[cfg(test)]
mod transition_tests {
    use super::*;
    use crate::morphing::{connected_to_leader, transition_matrix};
    use proptest::prelude::*;

    proptest! {
        /// Whatever the bids, at every step of a morph the assignment in use connects every
        /// robot to the FL, the FL keeps FP 0, and the transition moves each robot to one FP.
        #[test]
        fn no_robot_is_ever_disconnected_from_the_leader(
            n in 3usize..9,
            start in 0u8..3,
            costs in proptest::collection::vec(0.0f64..1.0, 400),
        ) {
            let kind = ShapeKind::from_code(start).unwrap();
            let mut f = Formation::new(kind, ShapeKind::ALL.to_vec(), 0.36, 0.611, 1);
            f.current = Assignment::with_leader(kind, 0.36, n, 0);
            for fp in 1..n {
                f.current.robot_of_fp[fp] = Some(fp);
            }
            f.current.phase = Phase::Done;
            let members: Vec<usize> = (0..n).collect();
            let heard = Heard { obstacle_in_scan: true, obstacle_in_avoid: true, ..Heard::default() };
            let mut c = costs.iter().cycle();
            for step in 0..40u64 {
                // Every robot bids a random cost for every open FP of every candidate.
                let open: Vec<(ShapeKind, usize)> = f.bidding().iter().flat_map(|a| a.open_fps().into_iter().map(move |fp| (a.kind, fp))).collect();
                let bids: Vec<Bid> = open.iter().flat_map(|&(shape, fp)| (1..n).map(move |robot| (shape, fp, robot))).map(|(shape, fp, robot)| Bid { robot, shape, fp, cost_m: *c.next().unwrap() }).collect();
                let before = f.current.clone();
                let changes = f.step(step, step as f64 * 0.5, 0.02, heard, &|_| bids.clone().into(), &Params::default());
                prop_assert!(connected_to_leader(&f.current.adjacency(n), 0, &members));
                prop_assert_eq!(f.current.leader(), Some(0));
                if !changes.is_empty() {
                    let t = transition_matrix(&before.robot_of_fp, &f.current.robot_of_fp);
                    prop_assert_eq!(t.sum() as usize, n, "every robot moves to exactly one FP");
                }
            }
        }
    }
}

#[cfg(test)]
mod rebuild_tests {
    use super::*;

    #[test]
    fn a_rebuild_request_rebuilds_once_from_that_fp() {
        let mut f = line_of_four();
        let heard = Heard {
            rebuild: Some(Request {
                from_fp: 2,
                robot: 2,
                joins: false,
                epoch: 0,
            }),
            ..Heard::default()
        };
        let changes = hearing(&mut f, 100, heard);
        assert_eq!(
            changes,
            vec![Change::Rebuilt {
                from_fp: 2,
                robot: 2,
                joined: false
            }]
        );
        assert_eq!(f.failed, vec![2]);
        assert_eq!(f.members, vec![0, 1, 3]);
        assert_eq!(f.current.shape.len(), 3);
        assert_eq!(f.current.robot_of_fp, vec![Some(0), Some(1), None]);
        // Robot 3 takes FP2 in the next round.
        let bids = |_: RoundId| {
            Answers::from(vec![Bid {
                robot: 3,
                shape: ShapeKind::Line,
                fp: 2,
                cost_m: 0.36,
            }])
        };
        f.step(101, 2.02, 0.02, Heard::default(), &bids, &Params::default());
        assert_eq!(f.current.robot_of_fp, vec![Some(0), Some(1), Some(3)]);
        assert_eq!(f.current.phase, Phase::Done);
        // A late copy of the request (robot 2 is failed already) changes nothing.
        let late = Heard {
            rebuild: heard.rebuild.map(|r| Request { epoch: 1, ..r }),
            ..heard
        };
        assert!(hearing(&mut f, 102, late).is_empty());
    }

    /// Step `k` of 0.02 s hearing `heard` and no answers.
    fn hearing(f: &mut Formation, k: u64, heard: Heard) -> Vec<Change> {
        let none = |_| Answers::default();
        f.step(k, k as f64 * 0.02, 0.02, heard, &none, &Params::default())
    }

    /// A formation of 4 in a line, robot r at FP r, set off.
    fn line_of_four() -> Formation {
        let mut f =
            Formation::new(ShapeKind::Line, vec![ShapeKind::Line], 0.36, 0.611, 1).expecting(4);
        f.current = Assignment::with_leader(ShapeKind::Line, 0.36, 4, 0);
        f.current.robot_of_fp = vec![Some(0), Some(1), Some(2), Some(3)];
        f.current.phase = Phase::Done;
        f.members = vec![0, 1, 2, 3];
        f.set_off = true;
        f
    }

    fn request(from_fp: usize, robot: usize, joins: bool, epoch: u32) -> Heard {
        Heard {
            rebuild: Some(Request {
                from_fp,
                robot,
                joins,
                epoch,
            }),
            ..Heard::default()
        }
    }

    #[test]
    fn a_second_failure_during_a_rebuild_shrinks_it_again() {
        // Robots 1 and 2 fail together: the rebuild for robot 1 opens FPs 1-2 of a line of 3;
        // robot 2, silent and without a FP, is then dropped from FP 1 on: a line of 2.
        let mut f = line_of_four();
        hearing(&mut f, 100, request(1, 1, false, 0));
        assert_eq!(f.current.shape.len(), 3);
        let c = hearing(&mut f, 101, request(1, 2, false, 1));
        assert_eq!(c.len(), 1);
        assert_eq!(f.members, vec![0, 3]);
        assert_eq!(f.current.shape.len(), 2);
        assert_eq!(f.current.robot_of_fp, vec![Some(0), None]);
        assert_eq!(f.failed, vec![1, 2]);
    }

    #[test]
    fn a_newcomer_joins_from_its_neighbours_fp_never_the_fls() {
        let mut f = line_of_four();
        let c = hearing(&mut f, 100, request(2, 7, true, 0));
        assert_eq!(
            c,
            vec![Change::Rebuilt {
                from_fp: 2,
                robot: 7,
                joined: true
            }]
        );
        assert_eq!(f.members, vec![0, 1, 2, 3, 7]);
        assert_eq!(f.current.shape.len(), 5);
        assert_eq!(f.current.robot_of_fp[..3], [Some(0), Some(1), None]);
        // Next to the FL: the rebuild starts at FP 1, the FL keeps FP 0.
        let mut f = line_of_four();
        hearing(&mut f, 100, request(0, 7, true, 0));
        assert_eq!(f.current.leader(), Some(0));
        assert_eq!(f.current.robot_of_fp[1], None);
        // A member asking to join, or a join before the formation set off: nothing.
        let mut f = line_of_four();
        assert!(hearing(&mut f, 100, request(2, 3, true, 0)).is_empty());
        let mut f = line_of_four();
        f.set_off = false;
        assert!(hearing(&mut f, 100, request(2, 7, true, 0)).is_empty());
    }
}
