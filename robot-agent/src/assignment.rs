//! The decentralised FP assignment (Section II-A), replicated in every agent.
//!
//! There is no coordinator: in each round every unassigned robot bids its cost for the FPs
//! open in that round, every agent hears every bid, and every agent resolves the round with
//! the same pure function over the same bids, so all reach the same result.
//!
//! - Round 0 elects the formation leader (FL): every robot bids its distance to the destination
//!   for FP 0; the lowest wins. The number of bidders is the number of robots in the formation,
//!   which fixes the shape's size.
//! - Each later round opens the FPs whose LLs are all assigned, taken in order and stopping at
//!   the first that is not (so the result is the paper's one-FP-at-a-time order, only faster).
//!   The FPs are resolved in order; each goes to the lowest bid among robots still unassigned,
//!   ties to the lower robot index. A FP that nobody could bid for (no LL in sight) stays open.
//!
//! The result is an adjacency matrix (who follows whom) and a parameter matrix (the
//! constraints), as in the paper's references [2-3].

use glam::DVec2;
use nalgebra::DMatrix;
use shared_types::shape::{Shape, ShapeKind};

/// A bid as heard from another agent (or from this one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bid {
    pub robot: usize,
    pub shape: ShapeKind,
    pub fp: usize,
    /// d_error, m; for FP 0 the distance to the destination.
    pub cost_m: f64,
}

/// Where the assignment is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Waiting for the bids for FP 0.
    ElectLeader,
    /// FPs left to assign.
    Assigning,
    /// Every FP has its robot.
    Done,
}

/// One assignment of robots to the FPs of a shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    pub kind: ShapeKind,
    /// Distance constraint l_cstr(0) at full scale, m.
    pub spacing_m: f64,
    /// The shape for the robots of the formation (empty until the FL is elected).
    pub shape: Shape,
    /// The robot at each FP.
    pub robot_of_fp: Vec<Option<usize>>,
    /// The winning bid of each FP, m (0 for the FL's).
    pub cost_of_fp: Vec<f64>,
    pub phase: Phase,
    /// Rounds in a row in which nothing could be assigned.
    pub stalled_rounds: u32,
}

/// The lowest bid (ties to the lower robot index) among robots that `eligible` allows;
/// NaN costs never win.
pub fn lowest_bid(
    bids: impl IntoIterator<Item = (usize, f64)>,
    eligible: impl Fn(usize) -> bool,
) -> Option<usize> {
    bids.into_iter()
        .filter(|&(r, c)| !c.is_nan() && eligible(r))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(r, _)| r)
}

impl Assignment {
    /// A new assignment, starting with the leader election.
    pub fn new(kind: ShapeKind, spacing_m: f64) -> Self {
        Self {
            kind,
            spacing_m,
            shape: Shape::new(kind, 0, spacing_m),
            robot_of_fp: vec![],
            cost_of_fp: vec![],
            phase: Phase::ElectLeader,
            stalled_rounds: 0,
        }
    }

    /// A new assignment of `robots` robots to `kind` that keeps `fl` as the FL (morphing and
    /// rebuilding never change the leader).
    pub fn with_leader(kind: ShapeKind, spacing_m: f64, robots: usize, fl: usize) -> Self {
        let mut a = Self::new(kind, spacing_m);
        a.shape = Shape::new(kind, robots, spacing_m);
        a.robot_of_fp = vec![None; robots];
        a.cost_of_fp = vec![0.0; robots];
        a.robot_of_fp[0] = Some(fl);
        a.phase = if robots <= 1 {
            Phase::Done
        } else {
            Phase::Assigning
        };
        a
    }

    /// The assignment to rebuild for the robots `members` after one failed or joined (Section
    /// IV): the last shape for them, FPs before `from_fp` kept as they are, the rest open for
    /// bids again; from FP 0 (the FL failed) a new leader election first.
    pub fn rebuilt(&self, from_fp: usize, members: &[usize]) -> Self {
        let left = members.len();
        let keep = |fp: usize| {
            self.robot_of_fp
                .get(fp)
                .copied()
                .flatten()
                .filter(|r| members.contains(r))
        };
        match (from_fp, keep(0)) {
            (1.., Some(fl)) => {
                let mut a = Self::with_leader(self.kind, self.spacing_m, left, fl);
                for fp in 1..from_fp.min(left) {
                    a.robot_of_fp[fp] = keep(fp);
                    a.cost_of_fp[fp] = self.cost_of_fp[fp];
                }
                if a.robot_of_fp.iter().all(Option::is_some) {
                    a.phase = Phase::Done;
                }
                a
            }
            _ => Self::new(self.kind, self.spacing_m),
        }
    }

    /// Total d_error of the assignment, m: the paper's measure for choosing a shape.
    pub fn total_cost_m(&self) -> f64 {
        self.cost_of_fp.iter().sum()
    }

    /// The FPs open for bids in this round.
    pub fn open_fps(&self) -> Vec<usize> {
        match self.phase {
            Phase::ElectLeader => vec![0],
            Phase::Done => vec![],
            Phase::Assigning => {
                let assigned = |fp: usize| self.robot_of_fp[fp].is_some();
                let mut open = Vec::new();
                for fp in 0..self.shape.len() {
                    if assigned(fp) {
                        continue;
                    }
                    if self.shape.fps[fp].lls.iter().all(|&l| assigned(l)) {
                        open.push(fp);
                    } else {
                        break;
                    }
                }
                open
            }
        }
    }

    /// The FP of `robot`, if it has one.
    pub fn fp_of(&self, robot: usize) -> Option<usize> {
        self.robot_of_fp.iter().position(|&r| r == Some(robot))
    }

    /// The FL, once elected.
    pub fn leader(&self) -> Option<usize> {
        self.robot_of_fp.first().copied().flatten()
    }

    /// The LLs of `fp` that have robots: (robot, the FP's offset from it at full scale).
    pub fn lls_of(&self, fp: usize) -> Vec<(usize, DVec2)> {
        let Some(spec) = self.shape.fps.get(fp) else {
            return vec![];
        };
        spec.lls
            .iter()
            .zip(&spec.offsets_m)
            .filter_map(|(&l, &o)| self.robot_of_fp[l].map(|r| (r, o)))
            .collect()
    }

    /// Resolves the current round from the bids heard for it. Bids for other shapes or for FPs
    /// not open are ignored. Returns true if anything was assigned.
    pub fn resolve(&mut self, bids: &[Bid]) -> bool {
        let mine = |b: &&Bid| b.shape == self.kind;
        match self.phase {
            Phase::Done => false,
            Phase::ElectLeader => {
                let fl_bids: Vec<(usize, f64)> = bids
                    .iter()
                    .filter(mine)
                    .filter(|b| b.fp == 0)
                    .map(|b| (b.robot, b.cost_m))
                    .collect();
                let Some(fl) = lowest_bid(fl_bids.iter().copied(), |_| true) else {
                    return false;
                };
                let mut robots: Vec<usize> = fl_bids.iter().map(|b| b.0).collect();
                robots.sort_unstable();
                robots.dedup();
                *self = Self::with_leader(self.kind, self.spacing_m, robots.len(), fl);
                true
            }
            Phase::Assigning => {
                let mut any = false;
                for fp in self.open_fps() {
                    let taken = |r: usize| self.robot_of_fp.contains(&Some(r));
                    let offers = || {
                        bids.iter()
                            .filter(mine)
                            .filter(|b| b.fp == fp)
                            .map(|b| (b.robot, b.cost_m))
                    };
                    let Some(winner) = lowest_bid(offers(), |r| !taken(r)) else {
                        break;
                    };
                    self.robot_of_fp[fp] = Some(winner);
                    self.cost_of_fp[fp] = offers().find(|o| o.0 == winner).map_or(0.0, |o| o.1);
                    any = true;
                }
                self.stalled_rounds = if any { 0 } else { self.stalled_rounds + 1 };
                if self.robot_of_fp.iter().all(Option::is_some) {
                    self.phase = Phase::Done;
                }
                any
            }
        }
    }

    /// Robots in the formation, indexed by robot number up to `robots`: `A[(i, j)] = 1` when
    /// robot i follows robot j.
    pub fn adjacency(&self, robots: usize) -> DMatrix<u8> {
        let mut a = DMatrix::zeros(robots, robots);
        for (fp, r) in self.robot_of_fp.iter().enumerate() {
            let Some(i) = *r else { continue };
            for (j, _) in self.lls_of(fp) {
                if i < robots && j < robots {
                    a[(i, j)] = 1;
                }
            }
        }
        a
    }

    /// The distance constraints at full scale: `P[(i, j)]` = l_cstr of robot i to its LL j, m.
    pub fn parameters(&self, robots: usize) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(robots, robots);
        for (fp, r) in self.robot_of_fp.iter().enumerate() {
            let Some(i) = *r else { continue };
            for (j, o) in self.lls_of(fp) {
                if i < robots && j < robots {
                    p[(i, j)] = o.length();
                }
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bid(robot: usize, fp: usize, cost_m: f64) -> Bid {
        Bid {
            robot,
            shape: ShapeKind::Equilateral,
            fp,
            cost_m,
        }
    }

    fn elected(n: usize, fl: usize) -> Assignment {
        let mut a = Assignment::new(ShapeKind::Equilateral, 0.36);
        let bids: Vec<Bid> = (0..n)
            .map(|r| bid(r, 0, if r == fl { 1.0 } else { 2.0 + r as f64 }))
            .collect();
        assert!(a.resolve(&bids));
        a
    }

    #[test]
    fn the_robot_nearest_the_destination_leads() {
        let a = elected(3, 2);
        assert_eq!(a.leader(), Some(2));
        assert_eq!(a.shape.len(), 3);
        assert_eq!(a.phase, Phase::Assigning);
        assert_eq!(a.open_fps(), vec![1], "FP2 needs FP1 as a LL");
    }

    #[test]
    fn each_fp_goes_to_the_lowest_bid() {
        let mut a = elected(3, 0);
        // Hand-computed costs: robot 1 is 0.02 m from FP1, robot 2 is 0.30 m.
        a.resolve(&[bid(1, 1, 0.02), bid(2, 1, 0.30)]);
        assert_eq!(a.robot_of_fp, vec![Some(0), Some(1), None]);
        assert_eq!(a.open_fps(), vec![2]);
        // The assigned robot's bid is ignored even if lower.
        a.resolve(&[bid(1, 2, 0.0), bid(2, 2, 0.5)]);
        assert_eq!(a.robot_of_fp, vec![Some(0), Some(1), Some(2)]);
        assert_eq!(a.phase, Phase::Done);
        assert_eq!(a.fp_of(2), Some(2));
    }

    #[test]
    fn ties_go_to_the_lower_robot_index() {
        let mut a = elected(3, 0);
        a.resolve(&[bid(2, 1, 0.1), bid(1, 1, 0.1)]);
        assert_eq!(a.robot_of_fp[1], Some(1));
        assert_eq!(
            lowest_bid([(5, 1.0), (3, 1.0), (4, 1.0)], |_| true),
            Some(3)
        );
    }

    #[test]
    fn a_fp_nobody_can_bid_for_stays_open() {
        let mut a = elected(3, 0);
        // Robot 2 cannot see the FL (out of range): it does not bid; robot 1 does not either.
        assert!(!a.resolve(&[]));
        assert_eq!(a.open_fps(), vec![1]);
        // One LL out of range: robot 2 bids with the LL it sees, and wins.
        a.resolve(&[bid(2, 1, 0.2)]);
        assert_eq!(a.robot_of_fp[1], Some(2));
    }

    #[test]
    fn nan_bids_never_win() {
        let mut a = elected(3, 0);
        a.resolve(&[bid(1, 1, f64::NAN), bid(2, 1, 0.4)]);
        assert_eq!(a.robot_of_fp[1], Some(2));
    }

    #[test]
    fn several_fps_per_round_when_their_leaders_are_assigned() {
        // Line of 4 after FP1: FP2 needs FP1, FP3 needs FP2: one per round.
        let mut line = Assignment::new(ShapeKind::Line, 0.36);
        line.resolve(
            &(0..4)
                .map(|r| Bid {
                    shape: ShapeKind::Line,
                    ..bid(r, 0, r as f64)
                })
                .collect::<Vec<_>>(),
        );
        assert_eq!(line.open_fps(), vec![1]);
        // Equilateral of 6: FP1 first; then FP2 (LLs 0, 1); then FP3, FP4 (LLs in rows 0-1) and
        // FP5 (LLs 2, 4) must wait for FP4.
        let mut a = elected(6, 0);
        a.resolve(&[bid(1, 1, 0.0)]);
        assert_eq!(a.open_fps(), vec![2]);
        a.resolve(&[bid(2, 2, 0.0)]);
        let open = a.open_fps();
        assert_eq!(open[0], 3);
        assert!(!open.contains(&5) || a.shape.fps[5].lls.iter().all(|&l| l < 3));
    }

    #[test]
    fn rebuilding_keeps_the_fps_before_the_failed_one() {
        // Five robots, robot r at FP r; robot 2 fails: FPs 0 and 1 stay, 2 and 3 are open.
        let mut a = elected(5, 0);
        a.robot_of_fp = (0..5).map(Some).collect();
        a.cost_of_fp = vec![0.0, 0.1, 0.2, 0.3, 0.4];
        a.phase = Phase::Done;
        let r = a.rebuilt(2, &[0, 1, 3, 4]);
        assert_eq!(r.shape.len(), 4);
        assert_eq!(r.robot_of_fp, vec![Some(0), Some(1), None, None]);
        assert_eq!(r.phase, Phase::Assigning);
        assert_eq!(r.open_fps()[0], 2);
        // The FL fails: a new election among those left.
        let r = a.rebuilt(0, &[1, 2, 3, 4]);
        assert_eq!(r.phase, Phase::ElectLeader);
        // The last FP's robot fails: nothing to reassign.
        let r = a.rebuilt(4, &[0, 1, 2, 3]);
        assert_eq!(r.phase, Phase::Done);
        assert_eq!(r.robot_of_fp, vec![Some(0), Some(1), Some(2), Some(3)]);
        // Robot 5 joins next to robot 3: FPs 0-2 stay, 3-5 open for the six.
        let r = a.rebuilt(3, &[0, 1, 2, 3, 4, 5]);
        assert_eq!(r.shape.len(), 6);
        assert_eq!(r.robot_of_fp[..4], [Some(0), Some(1), Some(2), None]);
        assert_eq!(r.open_fps()[0], 3);
    }

    #[test]
    fn matrices_describe_the_graph() {
        let mut a = elected(3, 0);
        a.resolve(&[bid(2, 1, 0.0)]);
        a.resolve(&[bid(1, 2, 0.0)]);
        let adj = a.adjacency(3);
        // Robot 2 holds FP1 (follows the FL, robot 0); robot 1 holds FP2 (follows 0 and 2).
        assert_eq!(adj[(2, 0)], 1);
        assert_eq!(adj[(1, 0)], 1);
        assert_eq!(adj[(1, 2)], 1);
        assert_eq!(adj.sum(), 3, "2n - 3 edges: minimally rigid");
        let p = a.parameters(3);
        assert!((p[(1, 2)] - 0.36).abs() < 1e-12);
    }
}
