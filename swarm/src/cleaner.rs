//! Cleans up dead iceoryx2 nodes beside the launcher's loop, not in it.
//!
//! In realtime an agent takes a silent member for failed at the heartbeat only once that
//! member's ports have left its services, which iceoryx2 does when some process cleans up the
//! dead node. That looks through every shared-memory connection of the machine for each of
//! the dead node's ports: at 256 agents (some 400,000 of them) 13.6 s for one agent, during
//! which a launcher that did it in its loop took in no truth and world-sim, waiting for it,
//! stepped no more. So a thread of the launcher does it, with a node of its own.

use shared_types::services::create_node;
use std::sync::mpsc::{channel, Sender};
use std::thread::JoinHandle;

/// A worker that cleans up the dead nodes each time it is asked to.
pub struct Cleaner {
    asks: Option<Sender<()>>,
    worker: Option<JoinHandle<()>>,
}

impl Cleaner {
    /// Starts the worker, with the node `<run_id>/cleaner`.
    pub fn start(run_id: &str) -> Self {
        let (asks, asked) = channel::<()>();
        let run_id = run_id.to_string();
        let worker = std::thread::spawn(move || {
            let Ok(node) = create_node(&run_id, "cleaner") else {
                return; // then a dead agent is known by its silence alone
            };
            while asked.recv().is_ok() {
                // Asked several times while it cleaned: once more covers them all.
                while asked.try_recv().is_ok() {}
                node.try_cleanup_dead_nodes();
            }
        });
        Self {
            asks: Some(asks),
            worker: Some(worker),
        }
    }

    /// Asks for a clean-up of every dead node (an agent was killed or exited).
    pub fn ask(&self) {
        if let Some(a) = &self.asks {
            let _ = a.send(());
        }
    }

    /// Waits for the clean-up under way, if any, and ends the worker.
    pub fn finish(&mut self) {
        self.asks = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl Drop for Cleaner {
    fn drop(&mut self) {
        self.finish();
    }
}
