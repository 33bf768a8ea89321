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
    newest: Vec<Option<Flags>>,
    /// Flags of the step under way or later, held back until a later step.
    early: Vec<Flags>,
    heard: Vec<Flags>,
}

impl FlagInbox {
    /// An inbox for robots `0..robots`; flags of other robots are dropped.
    pub fn new(robots: usize, window_steps: u64) -> Self {
        Self {
            window_steps,
            newest: vec![None; robots],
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
        if let Some(n) = self.newest.get_mut(f.robot as usize) {
            if n.is_none_or(|n| n.step < f.step) {
                *n = Some(f);
            }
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
        self.heard.clear();
        self.heard.extend(
            self.newest
                .iter()
                .flatten()
                .filter(|f| f.step + window >= k)
                .copied(),
        );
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
}
