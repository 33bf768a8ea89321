//! Service names and the one opener per service, so that every process asks iceoryx2 for the
//! same limits (it rejects a mismatch). All names live under `swarm/<run-id>/`.

use crate::msg::agent_to_agent::{Bids, Flags};
use crate::msg::agent_to_launcher::Status;
use crate::msg::agent_to_world::Cmd;
use crate::msg::launcher_to_world::Control;
use crate::msg::tracker_to_agent::Markers;
use crate::msg::world_to_agent::Scan;
use crate::msg::world_to_observers::Truth;
use core::fmt;
use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::prelude::{
    ipc, CallbackProgression, LogLevel, NodeName, Path, PortFactory, PortName, SemanticString,
    ServiceName, ZeroCopySend,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};

/// The iceoryx2 service flavour of every process: inter-process, shared memory.
pub type Svc = ipc::Service;
pub type PubSub<T> = publish_subscribe::PortFactory<Svc, T, ()>;
pub type Event = event::PortFactory<Svc>;

/// Observers of `world/truth` beyond the tracker: the launcher and a spare (bench, tools).
const OBSERVERS: usize = 3;
/// Processes that are not agents: world-sim, tracker, launcher, a spare.
const NON_AGENTS: usize = 4;
/// Steps the launcher may fall behind world-sim before world-sim waits for it.
pub const TRUTH_BUFFER: usize = 64;
/// Most agents sending flags at one step, from 65 to [`FLAG_GROUP_SMALLER_BEYOND`] agents
/// (see [`Run::flag_turns`]).
pub const FLAG_GROUP: usize = 16;
/// Beyond this many agents groups of [`FLAG_GROUP_BEYOND`] send flags at a step.
pub const FLAG_GROUP_SMALLER_BEYOND: usize = 128;
/// Most agents sending flags at one step beyond [`FLAG_GROUP_SMALLER_BEYOND`] agents.
pub const FLAG_GROUP_BEYOND: usize = 8;
/// Most agents on one flags service (see [`Run::flags`]): two turns' at 256 agents.
pub const FLAG_SERVICE_SIZE: usize = 32;
/// Most agents on one bids service (see [`Run::bids`]).
pub const BID_GROUP: usize = 64;
/// A flags publisher's name is this and its robot's index ([`Run::flags_publisher_name`]).
const FLAGS_PUBLISHER_PREFIX: &str = "agent-";
/// Connections of departed publishers a subscriber drains (at least its borrowed samples,
/// 2, which ours never keep across a receive).
const EXPIRED_CONNECTIONS: usize = 2;
/// The largest event id of our events: they all notify with the default, 0.
const EVENT_ID_MAX: usize = 1;
/// Steps between two wake-ups of the launcher: it takes in every step's truth, but a wake-up
/// costs more than the rest of its step, and with few robots on one CPU it is the world's.
pub const OBSERVER_WAKE_STEPS: u64 = 16;
const _: () = assert!(OBSERVER_WAKE_STEPS as usize * 2 <= TRUTH_BUFFER);

/// What went wrong opening a service or a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OpenError {
    /// The run id makes an invalid iceoryx2 name.
    BadName(String),
    /// iceoryx2 refused to create the node.
    Node(String),
    /// iceoryx2 refused to open or create the service.
    Service { name: String, reason: String },
    /// iceoryx2 refused to create a port (publisher, subscriber, notifier, listener) or to send.
    Port(String),
}

/// Turns any iceoryx2 port error into an [`OpenError::Port`]: `builder.create().port()?`.
pub trait PortResult<T> {
    fn port(self) -> Result<T, OpenError>;
}

impl<T, E: core::fmt::Debug> PortResult<T> for Result<T, E> {
    fn port(self) -> Result<T, OpenError> {
        self.map_err(|e| OpenError::Port(format!("{e:?}")))
    }
}

impl fmt::Display for OpenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OpenError::BadName(n) => write!(f, "invalid service or node name `{n}`"),
            OpenError::Node(r) => write!(f, "cannot create an iceoryx2 node: {r}"),
            OpenError::Service { name, reason } => {
                write!(f, "cannot open service `{name}`: {reason}")
            }
            OpenError::Port(reason) => write!(f, "cannot create an iceoryx2 port: {reason}"),
        }
    }
}

impl std::error::Error for OpenError {}

/// Keeps iceoryx2 to errors (it warns on stderr when it finds no config file), unless the
/// user asks for more with `IOX2_LOG_LEVEL`.
pub fn quiet_iceoryx2() {
    iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
}

/// Creates this process's node, named `<run-id>/<role>` so that a run's nodes can be found.
pub fn create_node(run_id: &str, role: &str) -> Result<Node<Svc>, OpenError> {
    // Quiet before the first look at the config, which warns when it finds no file.
    quiet_iceoryx2();
    node_with(run_id, role, &config())
}

/// Where iceoryx2 keeps its files (nodes, services' static configs, a tag file for every
/// service and port a node opens, event sockets) unless a config file says otherwise: in
/// memory. iceoryx2's default is `/tmp/iceoryx2/`, on many machines (this one) a disk: with
/// 256 agents that is 25,000 files created and removed on the disk a run, most of the start.
const ROOT_PATH: &[u8] = b"/dev/shm/swarm-iceoryx2/";

/// iceoryx2's configuration with our limits: every process of ours, and the tests, use it.
pub fn config() -> Config {
    adopt_global_config();
    let mut config = Config::global_config().clone();
    let default_root = iceoryx2::config::Global::default();
    if config.global.root_path() == default_root.root_path() && shm_usable() {
        if let Ok(p) = Path::new(ROOT_PATH) {
            config.global.set_root_path(&p);
        }
    }
    // A subscriber keeps this many connections of departed publishers to drain them (iceoryx2:
    // 128, about 3.6 KB each on the heap beside each active one: 450 KB a subscriber; at 256
    // agents an agent has 34 subscribers, and 8 each were 0.65 MB of its memory more than 2).
    // Publishers depart here when an agent fails; should more than 2 of one service depart
    // with samples unread, those of the last to depart are dropped: a failed robot's last flags.
    config
        .defaults
        .publish_subscribe
        .subscriber_expired_connection_buffer = EXPIRED_CONNECTIONS;
    config
}

/// Makes our root path iceoryx2's global config, once per process and before anything reads
/// it, unless a config file of iceoryx2's own is there to be loaded (its root then stands).
/// iceoryx2 cleans up a dead node whose details are gone (one that died while it was being
/// created or removed) with the global config rather than the node's: with iceoryx2's default
/// root it looked for our nodes in `/tmp/iceoryx2/` and left them in our root for good. The
/// global config can only be set from a file: ours is written to the temporary directory,
/// loaded and removed.
fn adopt_global_config() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if iceoryx2_config_files().iter().any(|f| f.exists()) || !shm_usable() {
            return;
        }
        let mut ours = Config::default();
        let Ok(root) = Path::new(ROOT_PATH) else {
            return;
        };
        ours.global.set_root_path(&root);
        let Ok(text) = toml::to_string(&ours) else {
            return;
        };
        let file = std::env::temp_dir().join(format!("swarm-iceoryx2-{}.toml", std::process::id()));
        if std::fs::write(&file, text).is_ok() {
            use std::os::unix::ffi::OsStrExt;
            if let Ok(f) = iceoryx2::prelude::FilePath::new(file.as_os_str().as_bytes()) {
                let _ = Config::setup_global_config_from_file(&f);
            }
            let _ = std::fs::remove_file(&file);
        }
    });
}

/// The config files iceoryx2 would load, in its order: the project's, the user's, the system's.
fn iceoryx2_config_files() -> Vec<std::path::PathBuf> {
    use std::os::unix::ffi::OsStrExt;
    let dir = |b: &[u8]| std::path::PathBuf::from(std::ffi::OsStr::from_bytes(b));
    // `iceoryx2/iceoryx2.toml`, below the user's and the system's config directories.
    let file = dir(Config::default_user_config_file_path().as_bytes());
    let user = iceoryx2_bb_posix::user::User::from_self()
        .ok()
        .and_then(|u| {
            u.details()
                .map(|d| dir(d.config_dir().as_bytes()).join(&file))
        });
    let system =
        dir(iceoryx2_bb_posix::system_configuration::GLOBAL_CONFIG_PATH.as_bytes()).join(&file);
    [
        Some(dir(Config::default_config_file_path().as_bytes())),
        user,
        Some(system),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// Whether our root path can be used: `/dev/shm` is a directory we may write to.
fn shm_usable() -> bool {
    std::fs::metadata("/dev/shm").is_ok_and(|m| m.is_dir() && !m.permissions().readonly())
}

/// Creates agent `robot`'s node. Unlike the other processes', it does not look for dead nodes
/// when it is created, when it opens a service or when it ends: iceoryx2 does that by reading
/// every node's (at creation) or every attached node's (at each open) details, so with N
/// agents each agent read about 8 N of them as it started (at 256 agents most of a 40 s start).
/// The launcher cleans up dead nodes before a run's services exist and after they are gone,
/// and no agent's services are shared with an earlier run (their names hold the run id).
pub fn create_agent_node(run_id: &str, robot: usize) -> Result<Node<Svc>, OpenError> {
    quiet_iceoryx2();
    let mut config = config();
    config.global.service.cleanup_dead_nodes_on_open = false;
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    node_with(run_id, &format!("agent-{robot}"), &config)
}

fn node_with(run_id: &str, role: &str, config: &Config) -> Result<Node<Svc>, OpenError> {
    // iceoryx2 installs its SIGINT/SIGTERM handler on the first ask: ask before the node exists,
    // or a signal that arrives before the process first looks would kill it with the node held.
    let _ = crate::process::termination_requested();
    let name = format!("{run_id}/{role}");
    let node_name = NodeName::new(&name).map_err(|_| OpenError::BadName(name.clone()))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .create::<Svc>()
        .map_err(|e| OpenError::Node(format!("{e:?}")))
}

/// The names and limits of one run's services.
#[derive(Clone, Debug)]
pub struct Run {
    /// The run id; every service is `swarm/<run_id>/...`.
    pub run_id: String,
    /// Most agents the run holds (`Scenario::capacity`).
    pub agents: usize,
}

impl Run {
    pub fn new(run_id: impl Into<String>, agents: usize) -> Self {
        Self {
            run_id: run_id.into(),
            agents,
        }
    }

    /// The full name of a service of this run.
    pub fn name(&self, suffix: &str) -> String {
        format!("swarm/{}/{suffix}", self.run_id)
    }

    fn service_name(&self, suffix: &str) -> Result<ServiceName, OpenError> {
        let n = self.name(suffix);
        ServiceName::new(&n).map_err(|_| OpenError::BadName(n))
    }

    fn max_nodes(&self) -> usize {
        self.agents + NON_AGENTS
    }

    #[allow(clippy::too_many_arguments)]
    fn pubsub<T: ZeroCopySend + core::fmt::Debug + 'static>(
        &self,
        node: &Node<Svc>,
        suffix: &str,
        publishers: usize,
        subscribers: usize,
        buffer: usize,
        safe_overflow: bool,
    ) -> Result<PubSub<T>, OpenError> {
        let name = self.service_name(suffix)?;
        node.service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(publishers)
            .max_subscribers(subscribers)
            .max_nodes(self.max_nodes())
            .subscriber_max_buffer_size(buffer)
            .subscriber_max_borrowed_samples(2)
            .history_size(0)
            .enable_safe_overflow(safe_overflow)
            .open_or_create()
            .map_err(|e| OpenError::Service {
                name: self.name(suffix),
                reason: format!("{e:?}"),
            })
    }

    fn event(
        &self,
        node: &Node<Svc>,
        suffix: &str,
        notifiers: usize,
        listeners: usize,
    ) -> Result<Event, OpenError> {
        let name = self.service_name(suffix)?;
        node.service_builder(&name)
            .event()
            // Every wait looks at every event id's counter (iceoryx2's default: 256 of them,
            // 2 us a wait); ours notify only with the default id, 0.
            .event_id_max_value(EVENT_ID_MAX)
            .max_notifiers(notifiers)
            .max_listeners(listeners)
            .max_nodes(self.max_nodes())
            .open_or_create()
            .map_err(|e| OpenError::Service {
                name: self.name(suffix),
                reason: format!("{e:?}"),
            })
    }

    /// `world/truth`: every robot's true state each step; world-sim waits rather than drop one.
    pub fn truth(&self, node: &Node<Svc>) -> Result<PubSub<Truth>, OpenError> {
        self.pubsub(node, "world/truth", 1, 1 + OBSERVERS, TRUTH_BUFFER, false)
    }

    /// Event beside `world/truth` for the launcher (and a spare observer): world-sim notifies
    /// it every [`OBSERVER_WAKE_STEPS`] steps, and at every step an observer acts on (a
    /// robot killed or added, the end).
    pub fn truth_event(&self, node: &Node<Svc>) -> Result<Event, OpenError> {
        self.event(node, "world/truth", 1, OBSERVERS)
    }

    /// Event `tracker/wake`: wakes the tracker with every `world/truth`.
    pub fn tracker_wake(&self, node: &Node<Svc>) -> Result<Event, OpenError> {
        self.event(node, "tracker/wake", 1, 1)
    }

    /// `robot/<i>/scan`: the laser scan of robot i.
    pub fn scan(&self, node: &Node<Svc>, robot: usize) -> Result<PubSub<Scan>, OpenError> {
        self.pubsub(node, &format!("robot/{robot}/scan"), 1, 2, 4, true)
    }

    /// Event `robot/<i>/wake`: wakes agent i when its scan or the tracker's markers arrive.
    pub fn wake(&self, node: &Node<Svc>, robot: usize) -> Result<Event, OpenError> {
        self.event(node, &format!("robot/{robot}/wake"), 3, 1)
    }

    /// `robot/<i>/cmd`: agent i's velocity command.
    pub fn cmd(&self, node: &Node<Svc>, robot: usize) -> Result<PubSub<Cmd>, OpenError> {
        self.pubsub(node, &format!("robot/{robot}/cmd"), 1, 2, 8, true)
    }

    /// Event `world/cmd`: an agent has sent its command; wakes world-sim.
    pub fn cmd_event(&self, node: &Node<Svc>) -> Result<Event, OpenError> {
        self.event(node, "world/cmd", self.agents + 1, 2)
    }

    /// `tracker/markers`: the camera's detections as delivered at each step.
    pub fn markers(&self, node: &Node<Svc>) -> Result<PubSub<Markers>, OpenError> {
        self.pubsub(node, "tracker/markers", 1, self.agents + 1, 4, true)
    }

    /// Services the bids go on: one for each [`BID_GROUP`] robots.
    pub fn bid_groups(&self) -> usize {
        self.agents.div_ceil(BID_GROUP).max(1)
    }

    /// The bids service of robot `robot`.
    pub fn bid_group_of(&self, robot: usize) -> usize {
        robot / BID_GROUP
    }

    /// `swarm/bids/<group>`: FP-assignment bids of the robots of group `group`
    /// ([`Run::bid_group_of`]); every agent subscribes to every group's. In a round every
    /// unassigned robot bids, and iceoryx2's receive looks through a service's publishers from
    /// the first for each sample: P bids on one service cost about P^2 / 2 looks. With all 256
    /// on one service that was 3 ms an agent-step and kept a realtime election from ending.
    /// With 64 a service it costs no more than with 16 (256 agents: as many missed deadlines
    /// in realtime, lockstep steps no slower): what is dear is the first look at each
    /// publisher a step, a line in memory another CPU wrote, not the looks again after it.
    /// Each service costs every agent memory of its own: its dynamic config, and the departed
    /// publishers' slots of its subscriber. 4 services of 64 instead of 16 of 16 (and 8 flags
    /// services instead of 16) took 1.5 MB off an agent at 256 agents.
    pub fn bids(&self, node: &Node<Svc>, group: usize) -> Result<PubSub<Bids>, OpenError> {
        self.pubsub(
            node,
            &format!("swarm/bids/{group}"),
            BID_GROUP.min(self.agents),
            self.agents + 1,
            4,
            true,
        )
    }

    /// Steps between an agent's flags: 1 up to 64 agents; beyond, groups of at most
    /// [`FLAG_GROUP`] take turns (8 turns at 128 agents), beyond 128 agents groups of
    /// [`FLAG_GROUP_BEYOND`] (32 turns at 256). Every agent takes in every other's
    /// flags, and iceoryx2's receive looks through a service's publishers from the first for
    /// each sample: draining P flags costs about P^2 / 2 looks (0.4 us a flag at 64 agents,
    /// 1.2 us at 256). Taking them all every step at 256 agents was 0.3 ms an agent-step,
    /// more than two cores have in a 20 ms step. Turns of 16 instead of 32 at 256 agents
    /// halve each step's flags, sent (to 257 subscribers each) and taken in: in realtime at
    /// 50 Hz, 1,828-3,526 missed deadlines in 20 s against 2,268-5,696 (four runs each, in
    /// turn), 8-974 of them after the assignment against 427-2,871. Beyond 128 agents groups
    /// of 8 (32 turns at 256) halve them again: six pairs of 8 s runs at 256 agents missed
    /// 76-1,192 against 217-1,851, and the agents' user CPU after the election at 25 Hz was
    /// 0.51 against 0.55-0.63. A robot's flags then come every 32 steps (0.64 s), so the
    /// heartbeat is sized from the turns (`AgentConfig::heartbeat_loss_steps`).
    pub fn flag_turns(&self) -> usize {
        match self.agents {
            0..=64 => 1,
            n if n <= FLAG_GROUP_SMALLER_BEYOND => n.div_ceil(FLAG_GROUP),
            n => n.div_ceil(FLAG_GROUP_BEYOND),
        }
    }

    /// The turn of robot `robot`: it sends its flags at the steps `k` with
    /// `k % flag_turns() == turn`.
    pub fn flag_turn_of(&self, robot: usize) -> usize {
        let n = self.flag_turns();
        (n - robot % n) % n
    }

    /// Robots taking a turn, at most.
    fn flag_turn_size(&self) -> usize {
        self.agents.div_ceil(self.flag_turns()).max(1)
    }

    /// Flags services of one turn: one for every [`FLAG_SERVICE_SIZE`] of its robots.
    fn flag_services_a_turn(&self) -> usize {
        self.flag_turn_size().div_ceil(FLAG_SERVICE_SIZE)
    }

    /// Turns that share a flags service: as many as fit in [`FLAG_SERVICE_SIZE`] publishers
    /// (2 at 256 agents), since each service costs every agent memory (see [`Run::bids`]).
    fn flag_turns_a_service(&self) -> usize {
        (FLAG_SERVICE_SIZE / self.flag_turn_size()).max(1)
    }

    /// Most publishers on one flags service: its turns' robots.
    fn flag_service_publishers(&self) -> usize {
        let turns = self.flag_turns_a_service().min(self.flag_turns());
        (self.flag_turn_size() * turns).min(FLAG_SERVICE_SIZE)
    }

    /// The flags services of turn `turn`, the ones to look at for the flags sent at a step
    /// of that turn.
    pub fn flag_services_of_turn(&self, turn: usize) -> core::ops::Range<usize> {
        let (g, shared) = (self.flag_services_a_turn(), self.flag_turns_a_service());
        let first = turn / shared * g;
        first..first + g
    }

    /// Every flags service, `0..flag_services()`.
    pub fn flag_services(&self) -> usize {
        self.flag_turns().div_ceil(self.flag_turns_a_service()) * self.flag_services_a_turn()
    }

    /// The flags service robot `robot` sends on: one of its turn's.
    pub fn flag_service_of(&self, robot: usize) -> usize {
        // The robots of a turn are every flag_turns()-th: robot / flag_turns() numbers them.
        let within = robot / self.flag_turns() / FLAG_SERVICE_SIZE;
        self.flag_services_of_turn(self.flag_turn_of(robot)).start + within
    }

    /// `swarm/flags/<service>`: the broadcast flags and heartbeats of the agents
    /// [`Run::flag_service_of`] puts there; every agent subscribes to every one. A turn's
    /// senders are spread over services of at most [`FLAG_SERVICE_SIZE`]: a receive looks
    /// through a service's publishers from the first for each sample, so draining P flags
    /// from one service costs about P^2 / 2 looks (64 agents on one: a fifth of their time;
    /// 32 cost no more than 2 of 16, and each service costs memory, see [`Run::bids`]).
    pub fn flags(&self, node: &Node<Svc>, service: usize) -> Result<PubSub<Flags>, OpenError> {
        self.pubsub(
            node,
            &format!("swarm/flags/{service}"),
            self.flag_service_publishers(),
            self.agents + 1,
            4,
            true,
        )
    }

    /// Robot `robot`'s flags publisher's name, `agent-<robot>`: by it an agent tells which
    /// robots' agents are still on a flags service ([`flag_senders`]).
    pub fn flags_publisher_name(robot: usize) -> PortName {
        PortName::new(&format!("{FLAGS_PUBLISHER_PREFIX}{robot}"))
            .expect("a short ASCII name is a port name")
    }

    /// `world/control`: the launcher tells world-sim that the events of a step are done (it
    /// notifies on `world/cmd`).
    pub fn control(&self, node: &Node<Svc>) -> Result<PubSub<Control>, OpenError> {
        self.pubsub(node, "world/control", 1, 2, 8, true)
    }

    /// `agent/<i>/status`: telemetry to the launcher.
    pub fn status(&self, node: &Node<Svc>, robot: usize) -> Result<PubSub<Status>, OpenError> {
        self.pubsub(
            node,
            &format!("agent/{robot}/status"),
            1,
            2,
            4 * TRUTH_BUFFER,
            true,
        )
    }
}

/// The robots whose flags publishers are on `service` now, appended to `into`. iceoryx2
/// removes a dead process's ports from a service once its node is cleaned up (the launcher
/// does it at once in realtime, after it kills an agent or one exits): a robot missing here
/// that was heard before has no agent any more.
pub fn flag_senders(service: &PubSub<Flags>, into: &mut Vec<usize>) {
    service.dynamic_config().list_publishers(|p| {
        if let Some(r) = p
            .publisher_name
            .as_str()
            .strip_prefix(FLAGS_PUBLISHER_PREFIX)
            .and_then(|n| n.parse().ok())
        {
            into.push(r);
        }
        CallbackProgression::Continue
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iceoryx2_keeps_our_files_in_memory_unless_configured_otherwise() {
        let ours = config();
        let default_root = iceoryx2::config::Global::default();
        if !iceoryx2_config_files().iter().any(|f| f.exists()) && shm_usable() {
            // No config file of iceoryx2's own (as on a fresh machine): ours is the global one,
            // which iceoryx2 cleans a dead node without its details with.
            assert_eq!(ours.global.root_path().as_bytes(), ROOT_PATH);
            assert_eq!(
                Config::global_config().global.root_path().as_bytes(),
                ROOT_PATH
            );
        } else if Config::global_config().global.root_path() == default_root.root_path() {
            // A config file of iceoryx2's own that sets no root path.
            assert_eq!(ours.global.root_path().as_bytes(), ROOT_PATH);
        } else {
            assert_eq!(
                ours.global.root_path(),
                Config::global_config().global.root_path()
            );
        }
        // Our limits are kept beside it.
        assert_eq!(
            ours.defaults
                .publish_subscribe
                .subscriber_expired_connection_buffer,
            EXPIRED_CONNECTIONS
        );
    }

    #[test]
    fn bids_go_on_a_service_for_every_64_robots() {
        assert_eq!(Run::new("t", 3).bid_groups(), 1);
        assert_eq!(Run::new("t", 64).bid_groups(), 1);
        assert_eq!(Run::new("t", 65).bid_groups(), 2);
        let run = Run::new("t", 256);
        assert_eq!(run.bid_groups(), 4);
        assert_eq!(run.bid_group_of(63), 0);
        assert_eq!(run.bid_group_of(64), 1);
        assert_eq!(run.bid_group_of(255), 3);
        for g in 0..4 {
            assert_eq!(
                (0..256).filter(|&r| run.bid_group_of(r) == g).count(),
                BID_GROUP
            );
        }
    }

    #[test]
    fn flags_take_turns_beyond_64_agents_as_many_each_step() {
        assert_eq!(Run::new("t", 3).flag_turns(), 1);
        assert_eq!(Run::new("t", 64).flag_turns(), 1);
        assert_eq!(Run::new("t", 65).flag_turns(), 5);
        let run = Run::new("t", 128);
        assert_eq!(run.flag_turns(), 8);
        // Robot 1 sends at steps 7, 15, 23 (turn 7); robot 8 at 0, 8, 16.
        assert_eq!((run.flag_turn_of(1), run.flag_turn_of(8)), (7, 0));
        // Beyond 128 agents groups of 8: 17 turns at 129, 32 at 256.
        assert_eq!(Run::new("t", 129).flag_turns(), 17);
        let run = Run::new("t", 256);
        assert_eq!(run.flag_turns(), 32);
        // Robot 1 sends at steps 31, 63, 95 (turn 31); robot 32 at 0, 32, 64.
        assert_eq!(run.flag_turn_of(1), 31);
        assert_eq!(run.flag_turn_of(32), 0);
        assert_eq!(run.flag_turn_of(6), 26);
        // Each turn has a thirty-second of the robots.
        for t in 0..32 {
            let n = (0..256).filter(|&r| run.flag_turn_of(r) == t).count();
            assert_eq!(n, 8);
        }
        // 65 agents: turn 0 has robots 0, 5, .. 60; turn 1 robots 4, 9, .. 64; turn 4 robots
        // 1, 6, .. 61.
        let run = Run::new("t", 65);
        let sizes: Vec<usize> = (0..5)
            .map(|t| (0..65).filter(|&r| run.flag_turn_of(r) == t).count())
            .collect();
        assert_eq!(sizes, vec![13; 5]);
        assert!((0..10).all(|r| Run::new("t", 10).flag_turn_of(r) == 0));
    }

    #[test]
    fn a_turns_senders_are_spread_over_services_of_32() {
        for (agents, services) in [
            (3, 1),
            (32, 1),
            (33, 2),
            (64, 2),
            (65, 3),
            (128, 4),
            (129, 5),
            (256, 8),
        ] {
            let run = Run::new("t", agents);
            assert_eq!(run.flag_services(), services, "{agents} agents");
            let mut members = vec![0; services];
            for r in 0..agents {
                let s = run.flag_service_of(r);
                assert!(run.flag_services_of_turn(run.flag_turn_of(r)).contains(&s));
                members[s] += 1;
            }
            assert!(members
                .iter()
                .all(|&m| (1..=run.flag_service_publishers()).contains(&m)));
            assert!(run.flag_service_publishers() <= FLAG_SERVICE_SIZE);
        }
        // 64 agents, one turn: robots 0-31 on service 0, 32-63 on 1.
        let run = Run::new("t", 64);
        assert_eq!(run.flag_service_of(31), 0);
        assert_eq!(run.flag_service_of(32), 1);
        assert_eq!(run.flag_service_of(63), 1);
        // 256 agents: turn 0 is robots 0, 32, 64, .. 224, and turn 1 robots 31, 63, .. 255;
        // turns 0-3 share service 0, 32 publishers; turn 31 (robots 1, 33, ..) on service 7.
        let run = Run::new("t", 256);
        assert_eq!(run.flag_service_publishers(), 32);
        assert_eq!(run.flag_services_of_turn(0), 0..1);
        assert_eq!(run.flag_services_of_turn(3), 0..1);
        assert_eq!(run.flag_services_of_turn(4), 1..2);
        assert_eq!(run.flag_service_of(0), 0);
        assert_eq!(run.flag_service_of(224), 0);
        assert_eq!(run.flag_service_of(255), 0);
        assert_eq!(run.flag_services_of_turn(31), 7..8);
        assert_eq!(run.flag_service_of(1), 7);
        // 128 agents: 8 turns of 16, two a service, 4 services.
        let run = Run::new("t", 128);
        assert_eq!(
            (run.flag_services(), run.flag_service_publishers()),
            (4, 32)
        );
        // 65 agents: five turns of 13, two a service, the last alone: 26 publishers at most.
        let run = Run::new("t", 65);
        assert_eq!(run.flag_service_publishers(), 26);
        assert_eq!(run.flag_services_of_turn(4), 2..3);
        // Up to 64 agents one turn, 33-64 robots on two services (as many as it needs).
        assert_eq!(Run::new("t", 10).flag_service_publishers(), 10);
        assert_eq!(Run::new("t", 64).flag_service_publishers(), 32);
    }
}
