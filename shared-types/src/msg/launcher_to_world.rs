//! `world/control`: the launcher to world-sim.

use iceoryx2::prelude::ZeroCopySend;

/// The launcher has carried out the scenario's events (kills) due at step `step`; world-sim,
/// which holds that step until then in lockstep, may go on.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Control {
    pub step: u64,
}

const _: () = assert!(core::mem::size_of::<Control>() == 8);
