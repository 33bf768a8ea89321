//! The pure core of world-sim: the world's state and one function per thing that happens to it.
//!
//! Nothing here touches a clock, a socket or a file: every function takes the state it needs
//! and cannot fail, so the process around it (lockstep or realtime) decides only *when* to call.
//!
//! - [`kinematics`]: differential-drive wheel limits and exact unicycle integration;
//! - [`contacts`]: keeping discs out of walls, pillars and each other;
//! - [`lidar`]: the emulated 360 deg laser (true ranges, then seeded Gaussian noise);
//! - [`adapter`]: the process around them, which owns the iceoryx2 ports;
//! - [`world`]: every robot's state and [`world::step`], which moves them all by one dt.
//!
//! SI units throughout; REP-103 frames (x forward, y left, yaw counter-clockwise, in (-pi, pi]).

pub mod adapter;
pub mod contacts;
pub mod kinematics;
pub mod lidar;
pub mod world;
