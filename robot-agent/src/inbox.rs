//! The flags an agent has heard: each robot's newest, as the step that uses them may see them.
//!
//! An agent's step k hears only flags sent before step k began (a faster agent's flags of
//! step k wait for step k + 1: in lockstep every agent then sees the same), and of each robot
//! only its newest, if no older than [`FlagInbox::window_steps`]. Kept incrementally: with
//! hundreds of agents, sorting out the last steps' thousands of flags again at every step cost
//! more than the agent's step.

use shared_types::msg::agent_to_agent::Flags;

/// Each robot's newest flags, and those not to be heard yet.
#[derive(Debug, Clone)]
pub struct FlagInbox {
    /// Steps a robot's newest flags count for (its heartbeat is older than that: not heard).
    pub window_steps: u64,
    robots: usize,
    /// Flags of the step under way or later, held back until a later step.
    early: Vec<Flags>,
    /// Each robot's newest flags, in robot order, kept in place as flags come (at 256 agents
    /// a step takes in 32 and hears 256: building the list afresh each step copied them all).
    heard: Vec<Flags>,
}

impl FlagInbox {
    /// An inbox for robots `0..robots`; flags of other robots are dropped.
    pub fn new(robots: usize, window_steps: u64) -> Self {
        Self {
            window_steps,
            robots,
            early: Vec::new(),
            heard: Vec::with_capacity(robots),
        }
    }

    /// Takes in flags `f`, received while step `k` is about to be taken.
    pub fn take(&mut self, f: Flags, k: u64) {
        if f.step < k {
            self.keep(f);
        } else {
            self.early.push(f);
        }
    }

    fn keep(&mut self, f: Flags) {
        let r = f.robot as usize;
        if r >= self.robots {
            return;
        }
        // In robot order robot r is at index r when every robot before it is heard (a swarm
        // that lost none), else before it: look there first. With a binary search over all
        // of them, taking flags in was 7% of a 256-agent realtime run's CPU: 8 probes a flag,
        // on as many cache lines, cold at each step of an agent among hundreds.
        let found = match self.heard.get(r) {
            Some(h) if h.robot == f.robot => Ok(r),
            // The robot at index r is beyond r: robot r, if heard, is before it.
            _ => self.heard[..r.min(self.heard.len())].binary_search_by_key(&f.robot, |h| h.robot),
        };
        match found {
            Ok(i) if self.heard[i].step < f.step => self.heard[i] = f,
            Ok(_) => {}
            Err(i) => self.heard.insert(i, f),
        }
    }

    /// What step `k` hears: each robot's newest flags sent before step `k` and within the
    /// window, in robot order.
    pub fn heard(&mut self, k: u64) -> &[Flags] {
        let mut i = 0;
        while i < self.early.len() {
            if self.early[i].step < k {
                let f = self.early.swap_remove(i);
                self.keep(f);
            } else {
                i += 1;
            }
        }
        let window = self.window_steps;
        // A robot's newest flags out of the window are gone for good: its older ones, should
        // they still come, are further out.
        self.heard.retain(|f| f.step + window >= k);
        &self.heard
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags(robot: u16, step: u64) -> Flags {
        Flags {
            robot,
            step,
            ..Flags::default()
        }
    }

    fn steps_and_robots(h: &[Flags]) -> Vec<(u16, u64)> {
        h.iter().map(|f| (f.robot, f.step)).collect()
    }

    proptest::proptest! {
        /// Against a plain model: of each robot, its newest flags taken so far and sent before
        /// the step, if within the window, in robot order, whatever order they come in, whoever
        /// is missing, and with some sent at the step under way.
        #[test]
        fn the_inbox_hears_what_a_plain_model_would(
            sent in proptest::collection::vec((0u16..12, 0u64..40), 0..120),
        ) {
            let (robots, window) = (10, 6);
            let mut inbox = FlagInbox::new(robots, window);
            let mut taken: Vec<(u16, u64)> = vec![];
            // Step k takes in what was sent at k - 2 to k, in the order given.
            for k in 1..45u64 {
                for &(robot, step) in sent.iter().filter(|(_, s)| *s + 2 >= k && *s <= k) {
                    inbox.take(flags(robot, step), k);
                    taken.push((robot, step));
                }
                let want: Vec<(u16, u64)> = (0..robots as u16)
                    .filter_map(|r| {
                        let newest = taken.iter().filter(|t| t.0 == r && t.1 < k).map(|t| t.1).max()?;
                        (newest + window >= k).then_some((r, newest))
                    })
                    .collect();
                proptest::prop_assert_eq!(steps_and_robots(inbox.heard(k)), want, "step {}", k);
            }
        }
    }

    #[test]
    fn each_robot_is_heard_by_its_newest_flags_in_robot_order() {
        let mut inbox = FlagInbox::new(3, 16);
        inbox.take(flags(2, 4), 10);
        inbox.take(flags(0, 8), 10);
        inbox.take(flags(2, 9), 10);
        inbox.take(flags(2, 7), 10); // older, late: does not replace step 9
        assert_eq!(steps_and_robots(inbox.heard(10)), vec![(0, 8), (2, 9)]);
    }

    #[test]
    fn flags_of_the_step_under_way_wait_for_the_next() {
        let mut inbox = FlagInbox::new(2, 16);
        inbox.take(flags(0, 9), 10);
        inbox.take(flags(0, 10), 10);
        inbox.take(flags(1, 11), 10);
        assert_eq!(steps_and_robots(inbox.heard(10)), vec![(0, 9)]);
        assert_eq!(steps_and_robots(inbox.heard(11)), vec![(0, 10)]);
        assert_eq!(steps_and_robots(inbox.heard(12)), vec![(0, 10), (1, 11)]);
    }

    #[test]
    fn a_robot_silent_beyond_the_window_is_not_heard_and_strangers_are_dropped() {
        let mut inbox = FlagInbox::new(2, 16);
        inbox.take(flags(0, 10), 11);
        inbox.take(flags(7, 10), 11);
        assert_eq!(inbox.heard(26).len(), 1); // 10 + 16 >= 26
        assert!(inbox.heard(27).is_empty());
    }

    #[test]
    fn a_robot_that_falls_silent_drops_out_while_the_others_stay_and_comes_back_when_heard() {
        let mut inbox = FlagInbox::new(3, 4);
        inbox.take(flags(1, 0), 1);
        for k in 1..=12 {
            inbox.take(flags(0, k - 1), k);
            inbox.take(flags(2, k - 1), k);
            let robots: Vec<u16> = inbox.heard(k).iter().map(|f| f.robot).collect();
            // Robot 1's flags of step 0 are heard up to step 4.
            let want: Vec<u16> = if k <= 4 { vec![0, 1, 2] } else { vec![0, 2] };
            assert_eq!(robots, want, "step {k}");
        }
        inbox.take(flags(1, 12), 13);
        assert_eq!(
            steps_and_robots(inbox.heard(13)),
            vec![(0, 11), (1, 12), (2, 11)]
        );
    }
}
