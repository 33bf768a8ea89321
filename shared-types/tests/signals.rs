//! A SIGTERM is not lost to whoever looks first. A binary of its own: it sends itself the
//! signal, which any other test in the same process would then see.

use shared_types::process::{catch_signals, termination_requested};
use shared_types::services::create_node;

#[test]
fn a_termination_once_seen_stays_requested() {
    catch_signals();
    assert!(!termination_requested(), "no signal yet");
    // SAFETY: sends this process SIGTERM, which iceoryx2's handler (installed above) catches.
    assert_eq!(unsafe { libc::raise(libc::SIGTERM) }, 0);
    // Creating a node looks for the signal too, as the launcher's cleaner does in its thread.
    let id = format!("signals-{}", std::process::id());
    let node = create_node(&id, "first-look").expect("create a node");
    assert!(termination_requested(), "taken in by the node's look");
    assert!(
        termination_requested(),
        "and still requested after a second look"
    );
    drop(node);
}
