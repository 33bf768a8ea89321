//! Payloads, one module per direction of travel. Every payload is `#[repr(C)]`, fixed-size and
//! `ZeroCopySend`; a size assertion next to each keeps the layout from drifting.

pub mod agent_to_agent;
pub mod agent_to_launcher;
pub mod agent_to_world;
pub mod launcher_to_world;
pub mod tracker_to_agent;
pub mod world_to_agent;
pub mod world_to_observers;

/// The step stamp of a message that announces a process is ready, before step 0.
pub const READY_STEP: u64 = u64::MAX;
