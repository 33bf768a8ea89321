//! Dead iceoryx2 nodes are cleaned up, even one that died with its details gone.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::{CallbackProgression, Node, NodeState};
use shared_types::services::{config, create_node, Svc};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::Duration;
use swarm_tests::unique;

/// Set for the child that holds a node: the run id to name it by.
const HOLDER_ENV: &str = "SWARM_TEST_NODE_HOLDER_RUN_ID";

/// The child's part: creates a node, prints its id, and holds it until killed (blocked on
/// stdin, which the parent never writes).
#[test]
#[ignore = "the child process of a_dead_node_without_its_details_is_cleaned_up"]
fn node_holder() {
    let Ok(run_id) = std::env::var(HOLDER_ENV) else {
        return;
    };
    let node = create_node(&run_id, "holder").expect("the holder's node");
    println!("node-id {}", node.id().value());
    let _ = std::io::stdin().read_line(&mut String::new());
}

/// Whether a node with this id is listed, and whether its details are there.
fn listed(id: u128) -> Option<bool> {
    let mut found = None;
    let _ = Node::<Svc>::list(&config(), |n| {
        let (nid, details) = match &n {
            NodeState::Alive(v) => (v.id().value(), v.details().is_some()),
            NodeState::Dead(v) => (v.id().value(), v.details().is_some()),
            NodeState::Inaccessible(i) | NodeState::Undefined(i) => (i.value(), false),
        };
        if nid == id {
            found = Some(details);
        }
        CallbackProgression::Continue
    });
    found
}

/// A node whose process died after its details were removed (as when it is killed while its
/// node is being created or dropped) is cleaned up by the launcher's clean-up. iceoryx2 cleans
/// such a node with its global config: before that was made ours, it looked for the node under
/// iceoryx2's default root and left it in ours for good.
#[test]
fn a_dead_node_without_its_details_is_cleaned_up() {
    let (run_id, _) = unique("dead-node");
    let mut child = Command::new(std::env::current_exe().expect("test executable"))
        .args(["--exact", "node_holder", "--ignored", "--nocapture"])
        .env(HOLDER_ENV, &run_id)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the holder starts");
    let out = child.stdout.take().expect("piped");
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if let Some(id) = line.strip_prefix("node-id ") {
                let _ = tx.send(id.parse::<u128>().expect("a node id"));
                return;
            }
        }
    });
    // Watchdog: a holder that never says its node's id fails the test, not hangs it.
    let id = rx.recv_timeout(Duration::from_secs(60));
    let _ = child.kill();
    let _ = child.wait();
    let id = id.expect("the holder prints its node's id within a minute");

    // Its details go, as if it had died in the middle of creating or removing its node.
    let nodes = std::path::PathBuf::from(config().global.root_path().to_string()).join("nodes");
    std::fs::remove_dir_all(nodes.join(id.to_string())).expect("the node's details directory");
    assert_eq!(listed(id), Some(false), "a dead node without its details");

    create_node(&run_id, "cleaner")
        .expect("the cleaner's node")
        .try_cleanup_dead_nodes();
    assert_eq!(listed(id), None, "the dead node is cleaned up");
}
