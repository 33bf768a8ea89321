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

/// Realtime: world-sim takes the first steps as in lockstep, waiting for every command (each
/// agent notifies `world/cmd`), and starts the clock after them. In its first steps an agent
/// touches its shared memory for the first time (with 256 agents half a second a step), which
/// no step of dt could hold. From then on world-sim steps on the clock, and the agents do not
/// notify it: it takes the commands in when the step ends.
pub const REALTIME_WARMUP_STEPS: u64 = 2;

/// Whether world-sim waits for every command of `step` (and each agent notifies it): in
/// lockstep always, in realtime during the warm-up.
pub fn world_waits_for_commands(lockstep: bool, step: u64) -> bool {
    lockstep || step < REALTIME_WARMUP_STEPS
}
