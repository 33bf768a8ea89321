//! `swarm/bids` and `swarm/flags/<turn>`: between agents. The only way an agent hears of the others.

use iceoryx2::prelude::ZeroCopySend;

/// Most bids one agent sends in one step.
pub const MAX_BID_ENTRIES: usize = 32;

/// One bid: the cost of robot `robot` (the sender) for FP `fp` of shape `shape`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct BidEntry {
    pub fp: u16,
    /// [`crate::shape::ShapeKind::code`].
    pub shape: u8,
    pub _pad: u8,
    /// d_error of eqs. (1)-(3), m (for the FL's FP: distance to the destination).
    pub cost_m: f32,
}

/// Most robots a pass ([`Bids::pass_rounds`]) names.
pub const MAX_PASS_NEIGHBOURS: usize = 48;

/// One agent's answer in round `round` of assignment epoch `epoch`: its bids, none if it has
/// nothing to bid (an answer all the same: a round closes once every robot expected to answer
/// has, so that every agent resolves it with the same bids).
///
/// An answer without a bid can be a pass: it also stands for the `pass_rounds - 1` rounds
/// after `round`, as long as none of the robots it names (`neighbours`: those its robot sees)
/// has an FP in an assignment that takes bids. So can a bid for the FL in the election (in
/// realtime): a pass for the rounds after it. A robot bids only for FPs whose LLs it sees,
/// and LLs are robots with FPs: until one of those it sees has one, it has nothing to bid and
/// sends nothing. Every agent tells from the same assignments whether a pass still holds.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Bids {
    pub epoch: u32,
    pub round: u32,
    pub robot: u16,
    pub count: u16,
    /// Rounds this answer stands for, from `round` (0 or 1: that round alone).
    pub pass_rounds: u16,
    pub neighbour_count: u16,
    pub entries: [BidEntry; MAX_BID_ENTRIES],
    pub neighbours: [u16; MAX_PASS_NEIGHBOURS],
}

impl Default for Bids {
    fn default() -> Self {
        Self {
            epoch: 0,
            round: 0,
            robot: 0,
            count: 0,
            pass_rounds: 0,
            neighbour_count: 0,
            entries: [BidEntry::default(); MAX_BID_ENTRIES],
            neighbours: [0; MAX_PASS_NEIGHBOURS],
        }
    }
}

impl Bids {
    pub fn entries(&self) -> &[BidEntry] {
        &self.entries[..(self.count as usize).min(MAX_BID_ENTRIES)]
    }
    /// The robots a pass names.
    pub fn neighbours(&self) -> &[u16] {
        &self.neighbours[..(self.neighbour_count as usize).min(MAX_PASS_NEIGHBOURS)]
    }
    /// The last round of its epoch this answer stands for.
    pub fn last_round(&self) -> u32 {
        self.round
            .saturating_add((self.pass_rounds as u32).saturating_sub(1))
    }
    /// This answer with only its used entries and neighbours read, the rest zero (as
    /// [`Bids::push`] leaves them): most answers of a round carry no bid, and the unused
    /// entries are most of the cache lines of a message that another CPU wrote.
    pub fn used_copy(&self) -> Self {
        let mut c = Bids {
            epoch: self.epoch,
            round: self.round,
            robot: self.robot,
            count: self.count,
            pass_rounds: self.pass_rounds,
            neighbour_count: self.neighbour_count,
            ..Bids::default()
        };
        let used = self.entries();
        c.entries[..used.len()].copy_from_slice(used);
        let near = self.neighbours();
        c.neighbours[..near.len()].copy_from_slice(near);
        c
    }
    /// Makes this answer a pass for `rounds` rounds naming `neighbours`; false (and no pass)
    /// if they are more than a message holds.
    pub fn set_pass(
        &mut self,
        rounds: u16,
        neighbours: impl ExactSizeIterator<Item = u16>,
    ) -> bool {
        if neighbours.len() > MAX_PASS_NEIGHBOURS {
            return false;
        }
        self.neighbour_count = 0;
        for n in neighbours {
            self.neighbours[self.neighbour_count as usize] = n;
            self.neighbour_count += 1;
        }
        self.pass_rounds = rounds;
        true
    }
    /// Adds a bid; false if the message is full.
    pub fn push(&mut self, e: BidEntry) -> bool {
        if (self.count as usize) < MAX_BID_ENTRIES {
            self.entries[self.count as usize] = e;
            self.count += 1;
            true
        } else {
            false
        }
    }
}

/// The sender is the formation leader; `heading_rad` and `speed_mps` are the formation's.
pub const FLAG_LEADER: u32 = 1 << 0;
/// The sender sees an obstacle within R_scan (formation scaling).
pub const FLAG_OBSTACLE_IN_SCAN: u32 = 1 << 1;
/// The sender sees an obstacle within R_avoid (consider morphing).
pub const FLAG_OBSTACLE_IN_AVOID: u32 = 1 << 2;
/// The sender asks for a rebuild from FP `rebuild_from_fp`: robot `rebuild_robot` failed.
pub const FLAG_REBUILD: u32 = 1 << 3;
/// The sender, robot `rebuild_robot`, is new and asks to join by a rebuild from FP
/// `rebuild_from_fp` (its nearest neighbour's).
pub const FLAG_JOIN: u32 = 1 << 4;
/// The sender is evaluating shapes for a morph (a newcomer waits until none is).
pub const FLAG_EVALUATING: u32 = 1 << 5;
/// With [`FLAG_LEADER`]: the FL holds the formation back while its robots re-form after a
/// rebuild; no morph evaluation starts meanwhile.
pub const FLAG_HOLDING: u32 = 1 << 6;

/// Broadcast by every agent every step; also its heartbeat.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Flags {
    pub step: u64,
    pub robot: u16,
    /// With [`FLAG_REBUILD`] or [`FLAG_JOIN`]: the robot that failed, or joins.
    pub rebuild_robot: u16,
    pub bits: u32,
    pub epoch: u32,
    pub rebuild_from_fp: u32,
    /// The sender's distance from its FP as it sees it, m (0 as the FL; negative without an
    /// FP).
    pub d_error_m: f32,
    /// How far its FP lies ahead of the sender along the formation's heading, m (0 if it is
    /// level or behind, as the FL, or without an FP).
    pub lag_m: f32,
    /// The sender's FP (`NONE` = u16::MAX without one), and the formation's shape code and
    /// scale as the sender holds them: what a newcomer learns the formation from.
    pub fp: u16,
    pub shape: u8,
    pub _pad: u8,
    pub scale: f32,
    /// With [`FLAG_LEADER`]: the formation's heading, rad, and speed, m/s.
    pub heading_rad: f64,
    pub speed_mps: f64,
}

const _: () = assert!(core::mem::size_of::<BidEntry>() == 8);
const _: () =
    assert!(core::mem::size_of::<Bids>() == 16 + 8 * MAX_BID_ENTRIES + 2 * MAX_PASS_NEIGHBOURS);
const _: () = assert!(core::mem::size_of::<Flags>() == 56);

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(fp: u16, cost_m: f32) -> BidEntry {
        BidEntry {
            fp,
            shape: 1,
            _pad: 0,
            cost_m,
        }
    }

    #[test]
    fn a_used_copy_of_an_answer_made_by_push_is_the_answer() {
        let mut b = Bids {
            epoch: 3,
            round: 7,
            robot: 200,
            ..Bids::default()
        };
        assert!(b.push(entry(4, 0.25)) && b.push(entry(9, 1.5)));
        assert_eq!(b.used_copy(), b);
        assert_eq!(Bids::default().used_copy(), Bids::default());
        let mut pass = Bids::default();
        assert!(pass.set_pass(16, [3u16, 250, 7].into_iter()));
        assert_eq!(pass.used_copy(), pass);
    }

    #[test]
    fn a_pass_stands_for_its_rounds_and_names_its_neighbours() {
        let mut b = Bids {
            round: 5,
            ..Bids::default()
        };
        assert_eq!(b.last_round(), 5, "an answer for its round alone");
        b.pass_rounds = 1;
        assert_eq!(b.last_round(), 5);
        assert!(b.set_pass(16, [4u16, 9].into_iter()));
        assert_eq!((b.last_round(), b.neighbours()), (20, &[4u16, 9][..]));
        // More robots than a message holds: no pass.
        let mut c = Bids::default();
        assert!(!c.set_pass(16, 0..MAX_PASS_NEIGHBOURS as u16 + 1));
        assert_eq!((c.pass_rounds, c.neighbours()), (0, &[][..]));
        assert!(c.set_pass(16, 0..MAX_PASS_NEIGHBOURS as u16));
        // A count beyond the message reads what it holds.
        c.neighbour_count = u16::MAX;
        assert_eq!(c.neighbours().len(), MAX_PASS_NEIGHBOURS);
        c.round = u32::MAX;
        assert_eq!(c.last_round(), u32::MAX);
    }

    #[test]
    fn a_used_copy_leaves_out_what_lies_beyond_the_count() {
        let mut b = Bids {
            count: 1,
            ..Bids::default()
        };
        b.entries[0] = entry(2, 0.5);
        b.entries[5] = entry(6, 9.0); // not an entry: count says 1
        let c = b.used_copy();
        assert_eq!(c.entries(), &[entry(2, 0.5)]);
        assert_eq!(c.entries[5], BidEntry::default());
        // A count beyond the message: every entry, as entries() reads them.
        b.count = u16::MAX;
        assert_eq!(b.used_copy().entries(), b.entries());
    }
}
