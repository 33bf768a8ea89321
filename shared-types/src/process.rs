//! What every child process of a run (world-sim, tracker-emulator, robot-agent) is told on its
//! command line by the launcher, and the few things each of them does the same way.

use crate::scenario::{self, Scenario};
use clap::Parser;
use iceoryx2::port::listener::ListenerWaitError;
use std::path::PathBuf;

/// The command line of a child process. The launcher writes the resolved scenario (every
/// default and override applied) to a file and passes its path, so all processes agree.
#[derive(Parser, Debug, Clone)]
pub struct ChildArgs {
    /// Run id: every service of the run is named `swarm/<run-id>/...`.
    #[arg(long)]
    pub run_id: String,
    /// The resolved scenario file.
    #[arg(long)]
    pub scenario: PathBuf,
    /// Robot index (robot-agent only).
    #[arg(long)]
    pub robot: Option<usize>,
    /// world-sim only: write each step's sense-to-act time (from its first scan sent to the
    /// last command received, ns) to this file, one line a step (`swarm bench`).
    #[arg(long, hide = true)]
    pub step_times: Option<PathBuf>,
}

impl ChildArgs {
    /// Reads the scenario; a bad one ends the process with status 2 and one line on stderr.
    pub fn load_scenario(&self, who: &str) -> Scenario {
        scenario::load(&self.scenario, &[]).unwrap_or_else(|e| {
            eprintln!("{who}: {e}");
            std::process::exit(2)
        })
    }
}

/// Whether a wait on an event that ended with `result` means the process must stop. A signal
/// that interrupts the wait does not: a stop and continue (Ctrl-Z, then `fg`) interrupts it
/// too, and whether it was SIGINT or SIGTERM is for [`termination_requested`] to say.
pub fn wait_failed<T>(result: Result<T, ListenerWaitError>) -> bool {
    matches!(result, Err(e) if e != ListenerWaitError::InterruptSignal)
}

/// Catches SIGINT and SIGTERM from now on (see [`termination_requested`]), and lets Ctrl-Z
/// (SIGTSTP) stop the process as usual: iceoryx2's handler catches that one too, and a run
/// could not be suspended. Called first thing by every process.
pub fn catch_signals() {
    let _ = termination_requested();
    // SAFETY: sets a signal's disposition back to its default; no handler of ours runs.
    unsafe {
        libc::signal(libc::SIGTSTP, libc::SIG_DFL);
    }
}

/// True once SIGINT or SIGTERM has arrived (iceoryx2's node catches them, so the process
/// ends by returning from its loop rather than dying with its resources held).
pub fn termination_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}
