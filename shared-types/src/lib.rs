//! Plain data shared by every process of a swarm run.
//!
//! - [`scenario`]: the scenario file (contract of `DESIGN.md`), its defaults, overrides and
//!   validation;
//! - [`params`]: the paper's Table I and the other constants of the algorithm;
//! - [`units`]: the one place where the paper's mm and degrees become SI;
//! - [`geometry`]: obstacles as segments and circles, poses, angle wrapping;
//! - [`shape`]: formation shapes and the geometry of a formation position (FP);
//! - [`msg`]: the `#[repr(C)]` payloads, one module per direction of travel;
//! - [`services`]: service names and the one opener per service.
//! - [`noise`]: one seeded random stream per noise source.
//! - [`process`]: what every child process of a run is told on its command line.

pub mod geometry;
pub mod msg;
pub mod noise;
pub mod params;
pub mod process;
pub mod scenario;
pub mod services;
pub mod shape;
pub mod units;

/// Most robots a run can hold (agents started plus agents spawned). Sizes the fixed payloads.
pub const MAX_ROBOTS: usize = 256;
/// Most laser beams in one scan. Sizes the scan payload.
pub const MAX_BEAMS: usize = 360;
