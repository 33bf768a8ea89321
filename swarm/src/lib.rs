//! The swarm launcher: runs scenarios as separate processes over iceoryx2, measures them from
//! `world/truth` and the agents' status, and writes the reports.

pub mod app;
pub mod bench;
pub mod cleaner;
pub mod cli;
pub mod launch;
pub mod metrics;
pub mod report;
pub mod run;
pub mod summary;
pub mod svg;
pub mod sweep;
pub mod sweep_svg;
pub mod sweep_table;
