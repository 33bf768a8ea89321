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
    /// After the election, every follower FP at once, by distance to its ideal position from
    /// the FL, solved for the smallest largest distance (a rebuild after the FL failed; see
    /// [`Assignment::resolve`]).
    pub global: bool,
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

/// Sets `out[r]`, growing `out` with `false` as needed.
fn mark(out: &mut Vec<bool>, r: usize) {
    if r >= out.len() {
        out.resize(r + 1, false);
    }
    out[r] = true;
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
            global: false,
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
                // `from_fp` comes from another agent's flags: in realtime, with agents falling
                // behind, its view may hold more FPs than this one.
                for fp in 1..from_fp.min(left) {
                    a.robot_of_fp[fp] = keep(fp);
                    a.cost_of_fp[fp] = self.cost_of_fp.get(fp).copied().unwrap_or(0.0);
                }
                if a.robot_of_fp.iter().all(Option::is_some) {
                    a.phase = Phase::Done;
                }
                a
            }
            _ => Self {
                global: left <= MAX_GLOBAL_FPS + 1,
                ..Self::new(self.kind, self.spacing_m)
            },
        }
    }

    /// Total d_error of the assignment, m: the paper's measure for choosing a shape.
    pub fn total_cost_m(&self) -> f64 {
        self.cost_of_fp.iter().sum()
    }

    /// The FPs open for bids in this round: every unassigned FP whose LLs all have robots.
    ///
    /// The paper assigns the FPs one by one in their order. An FP opens here as soon as its
    /// LLs have robots, not only once every FP before it has one, and a round's FPs are
    /// resolved in order: the same result unless one robot is the cheapest both for an FP and
    /// for a later one that opened before it, and far fewer rounds in a lattice (256 robots:
    /// 48 rounds instead of 93; right-angled rows, 63 instead of 236). Up to 10 robots the
    /// rounds are the paper's.
    pub fn open_fps(&self) -> Vec<usize> {
        match self.phase {
            Phase::ElectLeader => vec![0],
            Phase::Done => vec![],
            // After the FL failed (`global`) every unassigned FP at once.
            Phase::Assigning => {
                let assigned = |fp: usize| self.robot_of_fp[fp].is_some();
                (0..self.shape.len())
                    .filter(|&fp| !assigned(fp))
                    .filter(|&fp| {
                        self.global || self.shape.fps[fp].lls.iter().all(|&l| assigned(l))
                    })
                    .collect()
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

    /// Marks in `out` (by robot index, grown as needed) every robot that has an FP here.
    pub fn mark_robots_with_fps(&self, out: &mut Vec<bool>) {
        // Grown once to the largest robot: grown as each larger one came, it reallocated
        // some eight times a call, and this runs several times an agent-step in an election.
        if let Some(&top) = self.robot_of_fp.iter().flatten().max() {
            if top >= out.len() {
                out.resize(top + 1, false);
            }
        }
        for &r in self.robot_of_fp.iter().flatten() {
            out[r] = true;
        }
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
                let global = self.global;
                *self = Self::with_leader(self.kind, self.spacing_m, robots.len(), fl);
                self.global = global;
                true
            }
            Phase::Assigning if self.global => self.resolve_global(bids),
            Phase::Assigning => {
                let mut any = false;
                // Which robots have an FP, by index: looking each bidder up in `robot_of_fp`
                // instead made assigning 64 robots 2.3 times slower (criterion).
                let mut taken: Vec<bool> = vec![];
                self.mark_robots_with_fps(&mut taken);
                let open = self.open_fps();
                // The bids for open FPs, by FP and otherwise in the order heard: looking
                // through every bid for each open FP made a round's resolve at 256 robots
                // twice as dear (20,000 instructions, callgrind).
                let mut is_open = vec![false; self.shape.len()];
                open.iter().for_each(|&fp| is_open[fp] = true);
                let mut heard: Vec<(usize, usize, f64)> = bids
                    .iter()
                    .filter(mine)
                    .filter(|b| is_open.get(b.fp).copied().unwrap_or(false))
                    .map(|b| (b.fp, b.robot, b.cost_m))
                    .collect();
                heard.sort_by_key(|h| h.0);
                for fp in open {
                    let from = heard.partition_point(|h| h.0 < fp);
                    let to = heard.partition_point(|h| h.0 <= fp);
                    let offers = || heard[from..to].iter().map(|h| (h.1, h.2));
                    let free = |r: usize| !taken.get(r).copied().unwrap_or(false);
                    let Some(winner) = lowest_bid(offers(), free) else {
                        continue;
                    };
                    mark(&mut taken, winner);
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

    /// Every open FP at once from bids for all of them: the assignment whose largest cost is
    /// smallest (the robot that has furthest to go decides how long the rebuild takes), found
    /// as the lowest cost threshold under which every open FP can have its own robot; under
    /// it, FPs in order take the cheapest robot that still leaves a full matching. Only robots
    /// that bid for every open FP take part; if they are too few, the round waits.
    fn resolve_global(&mut self, bids: &[Bid]) -> bool {
        let open = self.open_fps();
        let mut robots: Vec<usize> = bids
            .iter()
            .filter(|b| b.shape == self.kind && !self.robot_of_fp.contains(&Some(b.robot)))
            .map(|b| b.robot)
            .collect();
        robots.sort_unstable();
        robots.dedup();
        let cost = |r: usize, fp: usize| {
            bids.iter()
                .filter(|b| {
                    b.shape == self.kind && b.robot == r && b.fp == fp && !b.cost_m.is_nan()
                })
                .map(|b| b.cost_m)
                .next()
        };
        robots.retain(|&r| open.iter().all(|&fp| cost(r, fp).is_some()));
        if robots.len() < open.len() || open.is_empty() {
            self.stalled_rounds += 1;
            return false;
        }
        let c: Vec<Vec<f64>> = open
            .iter()
            .map(|&fp| {
                robots
                    .iter()
                    .map(|&r| cost(r, fp).unwrap_or(f64::INFINITY))
                    .collect()
            })
            .collect();
        let mut levels: Vec<f64> = c.iter().flatten().copied().collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        // The lowest threshold with a full matching (levels ascending; the top always works).
        let Some(&t) = levels
            .iter()
            .find(|&&t| full_matching(&c, t, &[]).is_some())
        else {
            self.stalled_rounds += 1;
            return false;
        };
        let mut fixed: Vec<(usize, usize)> = vec![];
        for i in 0..open.len() {
            let mut order: Vec<usize> = (0..robots.len()).filter(|&j| c[i][j] <= t).collect();
            order.sort_by(|&a, &b| c[i][a].total_cmp(&c[i][b]).then(robots[a].cmp(&robots[b])));
            let pick = order.into_iter().find(|&j| {
                let mut trial = fixed.clone();
                trial.push((i, j));
                full_matching(&c, t, &trial).is_some()
            });
            let Some(j) = pick else { return false };
            fixed.push((i, j));
        }
        for (i, j) in fixed {
            self.robot_of_fp[open[i]] = Some(robots[j]);
            self.cost_of_fp[open[i]] = c[i][j];
        }
        self.phase = Phase::Done;
        true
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

/// At most this many follower FPs are assigned at once after a leader failure (a bid carries
/// at most 32 entries); more go FP by FP as usual.
const MAX_GLOBAL_FPS: usize = 24;

/// A matching of every row of `c` to its own column with cost at most `t`, the pairs `fixed`
/// (row, column) given; the column of each row, if there is one. Augmenting paths: the rows
/// are few (at most [`MAX_GLOBAL_FPS`]).
fn full_matching(c: &[Vec<f64>], t: f64, fixed: &[(usize, usize)]) -> Option<Vec<usize>> {
    let rows = c.len();
    let cols = c.first().map_or(0, Vec::len);
    let mut col_of_row: Vec<Option<usize>> = vec![None; rows];
    let mut row_of_col: Vec<Option<usize>> = vec![None; cols];
    for &(i, j) in fixed {
        if c[i][j] > t || row_of_col[j].is_some() {
            return None;
        }
        col_of_row[i] = Some(j);
        row_of_col[j] = Some(i);
    }
    fn augment(
        i: usize,
        c: &[Vec<f64>],
        t: f64,
        seen: &mut [bool],
        col_of_row: &mut [Option<usize>],
        row_of_col: &mut [Option<usize>],
        locked: &[bool],
    ) -> bool {
        for j in 0..seen.len() {
            if c[i][j] > t || seen[j] {
                continue;
            }
            seen[j] = true;
            let free = match row_of_col[j] {
                None => true,
                Some(k) => !locked[k] && augment(k, c, t, seen, col_of_row, row_of_col, locked),
            };
            if free {
                col_of_row[i] = Some(j);
                row_of_col[j] = Some(i);
                return true;
            }
        }
        false
    }
    let mut locked = vec![false; rows];
    for &(i, _) in fixed {
        locked[i] = true;
    }
    for i in 0..rows {
        if col_of_row[i].is_some() {
            continue;
        }
        let mut seen = vec![false; cols];
        if !augment(
            i,
            c,
            t,
            &mut seen,
            &mut col_of_row,
            &mut row_of_col,
            &locked,
        ) {
            return None;
        }
    }
    col_of_row.into_iter().collect()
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
        // Equilateral of 6: FP1 first; then FP2 (LLs 0, 1); then FP3, FP4 (LLs 1, 2), while
        // FP5 (LLs 2, 4) waits for FP4.
        let mut a = elected(6, 0);
        a.resolve(&[bid(1, 1, 0.0)]);
        assert_eq!(a.open_fps(), vec![2]);
        a.resolve(&[bid(2, 2, 0.0)]);
        assert_eq!(a.shape.fps[5].lls, vec![2, 4]);
        assert_eq!(a.open_fps(), vec![3, 4]);
    }

    #[test]
    fn up_to_ten_robots_the_fps_open_in_the_papers_order() {
        // Each round every open FP is taken: the open FPs are always the next ones in order.
        for kind in ShapeKind::ALL {
            for n in 2..=10 {
                let mut a = Assignment::with_leader(kind, 0.36, n, 0);
                while a.phase != Phase::Done {
                    let open = a.open_fps();
                    let next = a.robot_of_fp.iter().position(Option::is_none).unwrap();
                    assert_eq!(
                        open,
                        (next..next + open.len()).collect::<Vec<_>>(),
                        "{kind:?} {n}"
                    );
                    let bids: Vec<Bid> = open
                        .iter()
                        .map(|&fp| Bid {
                            shape: kind,
                            ..bid(fp, fp, 0.0)
                        })
                        .collect();
                    assert!(a.resolve(&bids));
                }
            }
        }
        // From 11 robots on, not: FP10 (LLs 6, 7) opens beside FP8, before FP9 (LLs 5, 8).
        let mut a = Assignment::with_leader(ShapeKind::Equilateral, 0.36, 11, 0);
        for fp in 1..8 {
            a.robot_of_fp[fp] = Some(fp);
        }
        assert_eq!(a.open_fps(), vec![8, 10]);
    }

    #[test]
    fn a_fp_opens_once_its_leaders_are_assigned_whatever_comes_before_it() {
        // Equilateral of 12, rows 0 | 1 2 | 3 4 5 | 6 7 8 9 | 10 11. FPs 0-7 taken: FP8 (LLs
        // 4, 5) and FP10, FP11 (LLs 6, 7) are open; FP9 (LLs 5, 8) waits for FP8. In the
        // paper's one-by-one order FP10 and FP11 would wait for FP9 too.
        let mut a = elected(12, 0);
        for fp in 1..8 {
            a.robot_of_fp[fp] = Some(fp);
        }
        assert_eq!(a.shape.fps[9].lls, vec![5, 8]);
        assert_eq!(a.shape.fps[10].lls, vec![6, 7]);
        assert_eq!(a.open_fps(), vec![8, 10, 11]);
        // Resolved in FP order; an FP without a bid stays open and does not hold up the next.
        // Robot 8 is the cheapest for FP10 and FP11: FP10, the earlier, takes it.
        assert!(a.resolve(&[bid(8, 10, 0.1), bid(8, 11, 0.05), bid(9, 11, 0.2)]));
        assert_eq!(a.robot_of_fp[8], None);
        assert_eq!(a.robot_of_fp[10], Some(8));
        assert_eq!(a.robot_of_fp[11], Some(9));
        assert_eq!(a.open_fps(), vec![8]);
    }

    #[test]
    fn after_a_leader_failure_the_largest_distance_is_made_smallest() {
        // Robots 1-4 left, robot 1 elected; costs (m) of robots 2, 3, 4 for FPs 1, 2, 3.
        // FP by FP, the cheapest first, would give FP 1 to 3 (0.05), FP 2 to 4 (0.05) and leave
        // FP 3 to robot 2 at 0.9 m; the smallest largest distance is 0.62 m (2 to FP 2 at
        // 0.41, 4 to FP 3 at 0.62, 3 to FP 1 at 0.05).
        let mut a = elected(5, 0);
        a.robot_of_fp = (0..5).map(Some).collect();
        a.phase = Phase::Done;
        let mut r = a.rebuilt(0, &[1, 2, 3, 4]);
        assert!(r.global);
        let fl: Vec<Bid> = [(1, 2.7), (2, 2.78), (3, 3.0), (4, 3.1)]
            .iter()
            .map(|&(robot, c)| bid(robot, 0, c))
            .collect();
        assert!(r.resolve(&fl));
        assert_eq!(r.leader(), Some(1));
        assert!(r.global, "kept through the election");
        assert_eq!(r.open_fps(), vec![1, 2, 3], "every follower FP at once");
        let costs = [
            (2, [0.65, 0.41, 0.90]),
            (3, [0.05, 0.50, 0.70]),
            (4, [0.42, 0.05, 0.62]),
        ];
        let bids: Vec<Bid> = costs
            .iter()
            .flat_map(|&(robot, c)| (0..3).map(move |k| bid(robot, k + 1, c[k])))
            .collect();
        assert!(r.resolve(&bids));
        assert_eq!(r.phase, Phase::Done);
        assert_eq!(r.robot_of_fp, vec![Some(1), Some(3), Some(2), Some(4)]);
        let worst = r.cost_of_fp.iter().copied().fold(0.0, f64::max);
        assert!((worst - 0.62).abs() < 1e-12);
        // A robot that did not bid for every FP waits for the next round.
        let mut r2 = a.rebuilt(0, &[1, 2, 3, 4]);
        r2.resolve(&fl);
        assert!(!r2.resolve(&bids[..8]));
        assert_eq!(r2.phase, Phase::Assigning);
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
        // A request from beyond this view's FPs (another agent's view, with more members):
        // the FPs this view has are kept, the rest open; no index out of range.
        let r = a.rebuilt(7, &[0, 1, 2, 3, 4, 5, 6, 7]);
        assert_eq!(r.shape.len(), 8);
        assert_eq!(
            r.robot_of_fp[..6],
            [Some(0), Some(1), Some(2), Some(3), Some(4), None]
        );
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
