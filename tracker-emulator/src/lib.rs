//! The overhead camera that reads the robots' BCH markers, as pure code ([`camera`]), and the
//! iceoryx2 adapter that feeds it ([`adapter`]).

pub mod adapter;
pub mod camera;
