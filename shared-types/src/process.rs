//! What every child process of a run (world-sim, tracker-emulator, robot-agent) is told on its
//! command line by the launcher, and the few things each of them does the same way.

use crate::scenario::{self, Scenario};
use crate::services::Svc;
use clap::Parser;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// Waits on `listener` for a notification for at most `timeout`. iceoryx2 sets the timeout as
/// a socket's receive timeout in whole microseconds, and a receive timeout of 0 means for
/// ever: a wait of under 1 us (a deadline a few hundred ns away) blocked world-sim in realtime,
/// whose agents do not notify it, for good. Below 1 us this only looks.
pub fn wait_at_most(listener: &Listener<Svc>, timeout: Duration) -> Result<u64, ListenerWaitError> {
    if timeout < Duration::from_micros(1) {
        listener.try_wait(|_| {})
    } else {
        listener.timed_wait(|_| {}, timeout)
    }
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

/// Set once SIGINT or SIGTERM has been seen: iceoryx2 forgets a signal once it has said so.
static TERMINATION_SEEN: AtomicBool = AtomicBool::new(false);

/// True once SIGINT or SIGTERM has arrived (iceoryx2's node catches them, so the process
/// ends by returning from its loop rather than dying with its resources held), and from then
/// on. iceoryx2 answers yes only once: a signal taken in by one look (creating a node looks,
/// and the launcher's cleaner does in a thread of its own) was lost to the loop that was to
/// end on it, and a launcher sent SIGTERM as it started ran on to its end.
pub fn termination_requested() -> bool {
    if TERMINATION_SEEN.load(Ordering::Relaxed) {
        return true;
    }
    let now = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    if now {
        TERMINATION_SEEN.store(true, Ordering::Relaxed);
    }
    now
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::{create_node, Run};
    use std::sync::mpsc::channel;

    #[test]
    fn a_wait_of_under_a_microsecond_returns() {
        use iceoryx2::prelude::{MessagingPattern, ServiceName};
        use iceoryx2::service::Service;
        let run = Run::new(format!("t{}-short-wait", std::process::id()), 1);
        let name = run.name("tracker/wake");
        // With a watchdog: the wait it guards against blocks for ever.
        let (done, finished) = channel();
        std::thread::spawn(move || {
            {
                let node = create_node(&run.run_id, "waiter").expect("node");
                let event = run.tracker_wake(&node).expect("event");
                let listener = event.listener_builder().create().expect("listener");
                for ns in [0, 1, 500, 999, 1_000, 20_000] {
                    let _ = wait_at_most(&listener, Duration::from_nanos(ns));
                }
            }
            // Told only once the ports, the service and the node are gone: the test process
            // may end as soon as it hears, and a thread ended in its drops left the service's
            // files in /dev/shm behind.
            let _ = done.send(());
        });
        assert!(
            finished.recv_timeout(Duration::from_secs(60)).is_ok(),
            "a wait of under 1 us blocked"
        );
        let name = ServiceName::new(&name).expect("a service name");
        let config = crate::services::config();
        assert_eq!(
            crate::services::Svc::does_exist(&name, &config, MessagingPattern::Event).ok(),
            Some(false),
            "the test's service is left behind"
        );
    }
}
