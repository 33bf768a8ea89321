//! One robot's controller, as pure code with time passed in, and the iceoryx2 adapter that
//! feeds it ([`adapter`]).
//!
//! One module per mechanism of the paper:
//! - [`perception`]: what the robot senses: its own pose, the robots in sight (relative
//!   distance and angle, line of sight checked against its own scan);
//! - [`cost`]: eqs. (1)-(3), the cost of a robot for a FP;
//! - [`assignment`]: the decentralised FP assignment by bids, replicated in every agent;
//! - [`velocity`]: the velocity controller, our well-defined form of eq. (4);
//! - [`angular`]: the angular-velocity controller, eqs. (5)-(7);
//! - [`avoidance`]: potential-field obstacle avoidance, eqs. (8)-(13);
//! - [`scaling`]: formation scaling, eqs. (14)-(15);
//! - [`morphing`]: choosing a shape, and the transition to it;
//! - [`wall_follow`]: wall following;
//! - [`escape`]: escaping local minima;
//! - [`leader`]: the formation leader's waypoint following;
//! - [`rejoin`]: the FL slowing down while robots rejoin after a rebuild (not in the paper);
//! - [`formation`]: the formation as every agent holds it (assignment, scale, morphs);
//! - [`round`]: the assignment's rounds, and when one closes (every answer in);
//! - [`join`]: a robot added to a running formation;
//! - [`agent`]: one control step, tying them together;
//! - [`inbox`]: the flags the agent has heard (each robot's newest), for the adapter.

pub mod adapter;
pub mod agent;
pub mod angular;
pub mod assignment;
pub mod avoidance;
pub mod config;
pub mod cost;
pub mod escape;
pub mod formation;
pub mod inbox;
pub mod join;
pub mod leader;
pub mod morphing;
pub mod perception;
pub mod rejoin;
pub mod round;
pub mod scaling;
pub mod velocity;
pub mod wall_follow;
