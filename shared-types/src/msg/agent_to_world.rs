//! `robot/<i>/cmd`: agent i to world-sim.

use iceoryx2::prelude::ZeroCopySend;

/// The velocity command answering the scan of step `step`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Cmd {
    /// The step answered, or [`super::READY_STEP`] for the agent's hello.
    pub step: u64,
    pub robot: u32,
    pub _pad: u32,
    /// Forward speed, m/s.
    pub v_mps: f64,
    /// Turn rate, rad/s, counter-clockwise.
    pub omega_radps: f64,
}

const _: () = assert!(core::mem::size_of::<Cmd>() == 32);
