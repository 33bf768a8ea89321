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
//! - [`leader`]: the formation leader's waypoint following;
//! - [`agent`]: one control step, tying them together.

pub mod adapter;
pub mod agent;
pub mod angular;
pub mod assignment;
pub mod config;
pub mod cost;
pub mod leader;
pub mod perception;
pub mod velocity;
