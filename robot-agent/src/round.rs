//! The rounds of the replicated assignment: which one is open, and when it closes.
//!
//! Every agent resolves a round with the same pure function, so every agent must resolve it
//! with the same bids. A round therefore closes once every robot expected to answer it has
//! answered (an answer may hold no bid), or when it has been open `timeout_steps`: in
//! lockstep 1 step, since every agent's answer is in by the next step; in realtime long
//! enough for an agent that lags behind the others (on an overloaded machine, several
//! steps) to answer. Rounds are numbered within their epoch rather than named by the step
//! they opened at, so agents that close a round at different steps still agree on it.

use crate::assignment::Bid;
use core::ops::Range;
use shared_types::msg::agent_to_agent::Bids;

/// Which round: its assignment epoch and its number within it (from 0). Ordered as they
/// happen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RoundId {
    pub epoch: u32,
    pub round: u32,
}

impl RoundId {
    /// Whether answer `b` may stand for this round or a later one (a pass stands for rounds
    /// after its own): those that cannot are of no use once this round is reached.
    pub fn may_be_answered_by(&self, b: &Bids) -> bool {
        (b.epoch, b.last_round()) >= (self.epoch, self.round)
    }
}

/// What an agent heard in one round.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Answers {
    pub bids: Vec<Bid>,
    /// The robots that answered, with bids or without, ascending, each once.
    pub from: Vec<usize>,
    /// Passes sent in an earlier round of the epoch that stand for this one too if they
    /// still hold (see [`Answers::passed`]): the robot, and the range of `pass_neighbours`
    /// holding the robots it names. By robot once [`Answers::add_passes`] is done.
    pub passes: Vec<(usize, Range<usize>)>,
    /// Robot indices as a pass carries them.
    pub pass_neighbours: Vec<u16>,
}

impl From<Vec<Bid>> for Answers {
    /// Bids alone: each bidder answered.
    fn from(bids: Vec<Bid>) -> Self {
        let mut from: Vec<usize> = bids.iter().map(|b| b.robot).collect();
        from.sort_unstable();
        from.dedup();
        Answers {
            bids,
            from,
            ..Answers::default()
        }
    }
}

impl FromIterator<Bid> for Answers {
    fn from_iter<I: IntoIterator<Item = Bid>>(bids: I) -> Self {
        Self::from(bids.into_iter().collect::<Vec<_>>())
    }
}

impl Answers {
    /// Whether every robot of `expected` (any order) answered.
    pub fn all_of(&self, expected: &[usize]) -> bool {
        expected.iter().all(|r| self.from.binary_search(r).is_ok())
    }

    /// Whether every robot of `expected` answered, or stands by a pass that holds.
    pub fn all_of_or_passed(&self, expected: &[usize], has_fp: &[bool]) -> bool {
        expected
            .iter()
            .all(|r| self.from.binary_search(r).is_ok() || self.passed(*r, has_fp))
    }

    /// Records passes, each a robot and the robots it names, keeping the passes by robot (a
    /// robot's in the order given). All at once: an election step decodes some 250 passes,
    /// naming 4,900 robots in all, and putting each in its place as it came moved 750 KB.
    pub fn add_passes<'a>(&mut self, passes: impl IntoIterator<Item = (usize, &'a [u16])>) {
        let passes: Vec<(usize, &[u16])> = passes.into_iter().collect();
        self.passes.reserve(passes.len());
        self.pass_neighbours
            .reserve(passes.iter().map(|p| p.1.len()).sum());
        for (robot, names) in passes {
            let start = self.pass_neighbours.len();
            self.pass_neighbours.extend_from_slice(names);
            self.passes.push((robot, start..self.pass_neighbours.len()));
        }
        self.passes.sort_by_key(|p| p.0);
    }

    /// Whether `robot` stands by a pass that holds, `has_fp` telling which robots have an FP
    /// (one beyond its end has none): a pass holds while none of the robots it names has.
    pub fn passed(&self, robot: usize, has_fp: &[bool]) -> bool {
        let from = self.passes.partition_point(|(r, _)| *r < robot);
        self.passes[from..]
            .iter()
            .take_while(|(r, _)| *r == robot)
            .any(|(_, names)| {
                self.pass_neighbours[names.clone()]
                    .iter()
                    .all(|&n| !has_fp.get(n as usize).copied().unwrap_or(false))
            })
    }
}

/// The round state of one epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rounds {
    /// The number the next round opened gets.
    next: u32,
    /// The open round: its number, and the step it opened at (its bids were sent then).
    open: Option<(u32, u64)>,
    /// Steps a round waits for answers at most (at least 1).
    timeout_steps: u64,
    /// The steps at which this agent may close a round: those `k` with
    /// `k % turn.0 == turn.1` (every step with one turn).
    turn: (u64, u64),
}

impl Rounds {
    pub fn new(timeout_steps: u64) -> Self {
        Self {
            next: 0,
            open: None,
            timeout_steps: timeout_steps.max(1),
            turn: (1, 0),
        }
    }

    /// These rounds, closed only at the steps of turn `turn` of `turns` (see
    /// [`crate::config::AgentConfig::round_turns`]).
    pub fn taking_turns(mut self, turns: u64, turn: u64) -> Self {
        let turns = turns.max(1);
        self.turn = (turns, turn % turns);
        self
    }

    /// Whether step `step` is one at which this agent may close a round.
    pub fn is_turn(&self, step: u64) -> bool {
        step % self.turn.0 == self.turn.1
    }

    /// Whether the answers heard are worth taking in at `step`, the last look having been at
    /// `last_look`: only with a round open (between rounds only an agent ahead sends them)
    /// and at a step of this agent's turn, or once a whole turn has gone by since the last
    /// look (an agent that missed its turn, the machine behind), so that no publisher's
    /// queue fills.
    pub fn takes_answers_at(&self, step: u64, last_look: Option<u64>) -> bool {
        self.open.is_some()
            && (self.is_turn(step) || last_look.is_none_or(|l| step >= l + self.turn.0))
    }

    /// A new epoch: no round open, numbers from 0 again.
    pub fn restart(&mut self) {
        self.next = 0;
        self.open = None;
    }

    /// Opens the next round at `step`.
    pub fn open(&mut self, step: u64) {
        self.open = Some((self.next, step));
        self.next += 1;
    }

    pub fn close(&mut self) {
        self.open = None;
    }

    pub fn is_open(&self) -> bool {
        self.open.is_some()
    }

    /// The open round's number.
    pub fn open_number(&self) -> Option<u32> {
        self.open.map(|(n, _)| n)
    }

    /// The open round's number, else the number the next will have: no answer below it
    /// is of use any more.
    pub fn current_number(&self) -> u32 {
        self.open.map_or(self.next, |(n, _)| n)
    }

    /// Whether a round opened at `step`.
    pub fn opened_at(&self, step: u64) -> bool {
        self.open.is_some_and(|(_, s)| s == step)
    }

    /// Whether the open round closes at `step`: it has waited its longest, or (from the step
    /// after it opened) `all_answered` says every answer is in. False with no round open, and
    /// at a step not of this agent's turn (`all_answered` is not asked then).
    pub fn due(&self, step: u64, all_answered: impl FnOnce() -> bool) -> bool {
        match self.open {
            None => false,
            Some(_) if !self.is_turn(step) => false,
            Some((_, opened)) if step >= opened + self.timeout_steps => true,
            Some((_, opened)) => step > opened && all_answered(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::shape::ShapeKind;

    #[test]
    fn rounds_are_numbered_within_an_epoch() {
        let mut r = Rounds::new(1);
        assert_eq!((r.current_number(), r.open_number()), (0, None));
        r.open(7);
        assert!(r.opened_at(7) && !r.opened_at(8));
        assert_eq!(r.open_number(), Some(0));
        r.close();
        assert_eq!(r.current_number(), 1);
        r.open(9);
        assert_eq!(r.open_number(), Some(1));
        r.restart();
        assert!(!r.is_open());
        assert_eq!(r.current_number(), 0);
    }

    #[test]
    fn a_round_closes_when_all_have_answered_or_at_its_timeout() {
        let mut r = Rounds::new(40);
        assert!(!r.due(0, || true), "no round open");
        r.open(10);
        assert!(!r.due(10, || true), "not at the step its own bids went out");
        assert!(r.due(11, || true));
        assert!(!r.due(49, || false));
        assert!(r.due(50, || false), "40 steps after it opened");
        // Lockstep: the next step, whoever answered.
        let mut l = Rounds::new(0);
        l.open(3);
        assert!(!l.due(3, || false));
        assert!(l.due(4, || false));
    }

    #[test]
    fn taking_turns_a_round_closes_only_at_the_steps_of_its_turn() {
        // Turn 1 of 4: steps 1, 5, 9, ...
        let mut r = Rounds::new(40).taking_turns(4, 1);
        assert!((0..12).filter(|&k| r.is_turn(k)).eq([1, 5, 9]));
        r.open(1);
        let mut asked = 0;
        for k in 2..5 {
            assert!(!r.due(k, || {
                asked += 1;
                true
            }));
        }
        assert_eq!(
            asked, 0,
            "every answer in, but not its turn: not even asked"
        );
        assert!(r.due(5, || true));
        // Its timeout, too, is seen at a step of its turn: opened at step 2 (a round may open
        // at any step: a rebuild heard), it times out at 42, and closes at 45.
        let mut t = Rounds::new(40).taking_turns(4, 1);
        t.open(2);
        assert!(!t.due(41, || false) && !t.due(42, || false) && t.due(45, || false));
        // One turn: every step, as without.
        let one = Rounds::new(40).taking_turns(1, 0);
        assert!((0..5).all(|k| one.is_turn(k)));
        assert_eq!(Rounds::new(40).taking_turns(0, 3), Rounds::new(40));
    }

    #[test]
    fn answers_are_taken_in_at_the_turn_or_once_a_turn_went_by() {
        let mut r = Rounds::new(40).taking_turns(4, 1);
        assert!(!r.takes_answers_at(1, None), "no round open");
        r.open(0);
        assert!(r.takes_answers_at(0, None), "never looked");
        assert!(r.takes_answers_at(5, Some(1)), "its turn");
        assert!(!r.takes_answers_at(6, Some(5)) && !r.takes_answers_at(8, Some(5)));
        // Turn 5 missed (the machine behind): at step 9 anyway, a whole turn after step 5.
        assert!(r.takes_answers_at(10, Some(5)) && !r.takes_answers_at(10, Some(7)));
    }

    #[test]
    fn answers_know_who_answered() {
        let bid = |robot| Bid {
            robot,
            shape: ShapeKind::Line,
            fp: 1,
            cost_m: 0.1,
        };
        let a = Answers::from(vec![bid(4), bid(2), bid(4)]);
        assert_eq!(a.from, vec![2, 4]);
        assert!(a.all_of(&[4, 2]));
        assert!(!a.all_of(&[2, 3]));
        assert!(a.all_of(&[]));
        assert!(RoundId { epoch: 1, round: 0 } > RoundId { epoch: 0, round: 9 });
    }

    #[test]
    fn a_pass_answers_until_a_robot_it_names_has_an_fp() {
        let mut a = Answers {
            from: vec![1],
            ..Answers::default()
        };
        a.add_passes([(3, &[2, 5][..]), (0, &[4][..])]);
        assert_eq!(a.passes.iter().map(|p| p.0).collect::<Vec<_>>(), [0, 3]);
        // Robots 0 (the FL) and 1 have FPs.
        let mut has_fp = vec![true, true, false, false, false, false];
        assert!(a.all_of_or_passed(&[1, 3], &has_fp));
        assert!(!a.all_of(&[1, 3]), "robot 3 sent nothing this round");
        assert!(!a.all_of_or_passed(&[1, 3, 4], &has_fp), "robot 4: nothing");
        has_fp[5] = true;
        assert!(!a.all_of_or_passed(&[1, 3], &has_fp), "robot 5 has an FP");
        // A second pass of robot 3's, naming a robot beyond what `has_fp` covers: it holds.
        a.add_passes([(3, &[40][..])]);
        assert!(a.passed(3, &has_fp));
        assert!(!a.passed(2, &has_fp) && !a.passed(9, &has_fp));
    }
}
