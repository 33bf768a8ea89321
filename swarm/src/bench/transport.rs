//! One-way latency of a scan-sized message between two processes: our scan service (the
//! opener world-sim and the agents use), raw iceoryx2 publish-subscribe with the same payload
//! and default settings, and a Unix datagram socket; each with busy polling and with blocking
//! waits. One way is half a ping-pong round trip; the echo is `swarm bench-echo`, a process of
//! its own.

use super::Percentiles;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared_types::msg::world_to_agent::Scan;
use shared_types::services::{create_node, PortResult, Run, Svc};
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The payload: a full 360-beam scan.
pub const PAYLOAD_BYTES: usize = core::mem::size_of::<Scan>();
type Raw = [u8; PAYLOAD_BYTES];

/// What carries the messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    /// `robot/<i>/scan` and `robot/<i>/wake`, opened as every process of a run opens them.
    #[value(name = "scan-service")]
    ScanService,
    /// A publish-subscribe service of the same payload with iceoryx2's defaults.
    #[value(name = "iceoryx2-raw")]
    Iceoryx2Raw,
    #[value(name = "unix-datagram")]
    UnixDatagram,
}

impl Transport {
    pub fn name(self) -> &'static str {
        match self {
            Transport::ScanService => "scan-service",
            Transport::Iceoryx2Raw => "iceoryx2-raw",
            Transport::UnixDatagram => "unix-datagram",
        }
    }
}

/// How a receiver waits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Wait {
    Polling,
    Blocking,
}

impl Wait {
    pub fn name(self) -> &'static str {
        match self {
            Wait::Polling => "polling",
            Wait::Blocking => "blocking",
        }
    }
}

/// A failure of the benchmark itself.
pub type BenchResult<T> = Result<T, String>;

/// One end of a ping-pong: sends on one channel, receives on the other.
pub(super) enum End {
    Scan {
        tx: Publisher<Svc, Scan, ()>,
        rx: Subscriber<Svc, Scan, ()>,
        msg: Box<Scan>,
        wake_tx: Notifier<Svc>,
        wake_rx: Listener<Svc>,
        wait: Wait,
        _node: Node<Svc>,
    },
    Raw {
        tx: Publisher<Svc, Raw, ()>,
        rx: Subscriber<Svc, Raw, ()>,
        msg: Box<Raw>,
        wake_tx: Notifier<Svc>,
        wake_rx: Listener<Svc>,
        wait: Wait,
        _node: Node<Svc>,
    },
    Unix {
        sock: UnixDatagram,
        peer: PathBuf,
        own: PathBuf,
        msg: Box<Raw>,
    },
}

impl Drop for End {
    fn drop(&mut self) {
        if let End::Unix { own, .. } = self {
            let _ = std::fs::remove_file(own);
        }
    }
}

fn sock_path(id: &str, which: &str) -> PathBuf {
    std::env::temp_dir().join(format!("swarm-bench-{id}-{which}.sock"))
}

impl End {
    /// `pinger`: the measuring end (sends on channel 0, receives on 1); the echo the other.
    pub(super) fn open(t: Transport, id: &str, pinger: bool, wait: Wait) -> BenchResult<Self> {
        let (out, inn) = if pinger { (0, 1) } else { (1, 0) };
        match t {
            Transport::ScanService => {
                let node = create_node(id, if pinger { "ping" } else { "echo" })
                    .map_err(|x| x.to_string())?;
                let run = Run::new(id, 2);
                let tx = run
                    .scan(&node, out)
                    .map_err(|x| x.to_string())?
                    .publisher_builder()
                    .create()
                    .port()
                    .map_err(|x| x.to_string())?;
                let rx = run
                    .scan(&node, inn)
                    .map_err(|x| x.to_string())?
                    .subscriber_builder()
                    .create()
                    .port()
                    .map_err(|x| x.to_string())?;
                let wake_tx = run
                    .wake(&node, out)
                    .map_err(|x| x.to_string())?
                    .notifier_builder()
                    .create()
                    .port()
                    .map_err(|x| x.to_string())?;
                let wake_rx = run
                    .wake(&node, inn)
                    .map_err(|x| x.to_string())?
                    .listener_builder()
                    .create()
                    .port()
                    .map_err(|x| x.to_string())?;
                let mut msg = Box::new(Scan {
                    beams: 360,
                    ..Scan::default()
                });
                msg.ranges_m.iter_mut().for_each(|r| *r = 1.0);
                Ok(End::Scan {
                    tx,
                    rx,
                    msg,
                    wake_tx,
                    wake_rx,
                    wait,
                    _node: node,
                })
            }
            Transport::Iceoryx2Raw => {
                let node = create_node(id, if pinger { "ping" } else { "echo" })
                    .map_err(|x| x.to_string())?;
                let name = |k: usize| {
                    ServiceName::new(&format!("swarm/{id}/raw/{k}")).map_err(|x| format!("{x:?}"))
                };
                let ps = |k: usize| {
                    node.service_builder(&name(k)?)
                        .publish_subscribe::<Raw>()
                        .open_or_create()
                        .map_err(|x| format!("{x:?}"))
                };
                let ev = |k: usize| {
                    node.service_builder(&name(k)?)
                        .event()
                        .open_or_create()
                        .map_err(|x| format!("{x:?}"))
                };
                let tx = ps(out)?
                    .publisher_builder()
                    .create()
                    .map_err(|x| format!("{x:?}"))?;
                let rx = ps(inn)?
                    .subscriber_builder()
                    .create()
                    .map_err(|x| format!("{x:?}"))?;
                let wake_tx = ev(out)?
                    .notifier_builder()
                    .create()
                    .map_err(|x| format!("{x:?}"))?;
                let wake_rx = ev(inn)?
                    .listener_builder()
                    .create()
                    .map_err(|x| format!("{x:?}"))?;
                Ok(End::Raw {
                    tx,
                    rx,
                    msg: Box::new([1; PAYLOAD_BYTES]),
                    wake_tx,
                    wake_rx,
                    wait,
                    _node: node,
                })
            }
            Transport::UnixDatagram => {
                let own = sock_path(id, if pinger { "ping" } else { "echo" });
                let peer = sock_path(id, if pinger { "echo" } else { "ping" });
                let _ = std::fs::remove_file(&own);
                let sock =
                    UnixDatagram::bind(&own).map_err(|x| format!("{}: {x}", own.display()))?;
                sock.set_nonblocking(wait == Wait::Polling)
                    .map_err(|x| x.to_string())?;
                Ok(End::Unix {
                    sock,
                    peer,
                    own,
                    msg: Box::new([1; PAYLOAD_BYTES]),
                })
            }
        }
    }

    /// Sends message `seq` (a whole scan-sized payload, made once: what is measured is the
    /// transport, one copy of it into the shared memory or the socket); false if it could not
    /// go.
    pub(super) fn send(&mut self, seq: u64) -> bool {
        match self {
            End::Scan {
                tx,
                wake_tx,
                wait,
                msg,
                ..
            } => {
                msg.step = seq;
                let ok = send_in_place(tx, msg);
                wake(wake_tx, *wait);
                ok
            }
            End::Raw {
                tx,
                wake_tx,
                wait,
                msg,
                ..
            } => {
                msg[..8].copy_from_slice(&seq.to_le_bytes());
                let ok = send_in_place(tx, msg);
                wake(wake_tx, *wait);
                ok
            }
            End::Unix {
                sock, peer, msg, ..
            } => {
                msg[..8].copy_from_slice(&seq.to_le_bytes());
                sock.send_to(&msg[..], &*peer).is_ok()
            }
        }
    }

    /// The next message, waiting as `wait` says, for at most `limit`.
    fn recv(&mut self, wait: Wait, limit: Duration) -> Option<u64> {
        let until = Instant::now() + limit;
        loop {
            match self {
                End::Scan { rx, wake_rx, .. } => {
                    if let Ok(Some(s)) = rx.receive() {
                        return Some(s.step);
                    }
                    wait_event(wake_rx, wait, until);
                }
                End::Raw { rx, wake_rx, .. } => {
                    if let Ok(Some(s)) = rx.receive() {
                        return seq_of(&s[..]);
                    }
                    wait_event(wake_rx, wait, until);
                }
                End::Unix { sock, .. } => {
                    let mut b = [0u8; PAYLOAD_BYTES];
                    if wait == Wait::Blocking {
                        let left = until.saturating_duration_since(Instant::now());
                        let _ = sock.set_read_timeout(Some(left.max(Duration::from_micros(1))));
                    }
                    if let Ok(n) = sock.recv(&mut b) {
                        if let Some(seq) = seq_of(&b[..n]) {
                            return Some(seq);
                        }
                    }
                }
            }
            if Instant::now() >= until {
                return None;
            }
        }
    }
}

/// Copies `msg` straight into a loaned sample and sends it: one copy, as a socket makes one
/// into the kernel (`send_copy` takes the payload by value, a copy through the stack more).
fn send_in_place<T: ZeroCopySend + core::fmt::Debug + Copy + 'static>(
    tx: &Publisher<Svc, T, ()>,
    msg: &T,
) -> bool {
    let Ok(sample) = tx.loan_uninit() else {
        return false;
    };
    sample.write_payload(*msg).send().is_ok()
}

/// The sequence number at the head of a raw payload.
fn seq_of(b: &[u8]) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(..8)?.try_into().ok()?))
}

/// Waits on `event` as `wait` says: blocking until `until`; when polling the caller just
/// looks again (iceoryx2's events are sockets: looking at one would cost a system call).
fn wait_event(event: &Listener<Svc>, wait: Wait, until: Instant) {
    if wait == Wait::Blocking {
        let _ = event.timed_wait(|_| {}, until.saturating_duration_since(Instant::now()));
    }
}

/// Wakes a receiver that blocks; one that polls needs no wake-up (nor its system call).
fn wake(event: &Notifier<Svc>, wait: Wait) {
    if wait == Wait::Blocking {
        let _ = event.notify();
    }
}

/// The last message: the echo ends.
pub(super) const END: u64 = u64::MAX;
/// Until the echo answers, the first ping is repeated this often.
const HELLO: Duration = Duration::from_millis(2);

/// The echo side (`swarm bench-echo`): sends every message back until the last; with
/// `peers` (`I/N`) it first takes in the flags the others sent and sends its own to them all.
pub fn echo(t: Transport, wait: Wait, id: &str, peers: Option<&str>) -> BenchResult<()> {
    let mut flags = peers.map(|p| Flags::open(id, p)).transpose()?;
    let mut end = End::open(t, id, false, wait)?;
    let idle = Duration::from_secs(30);
    loop {
        let Some(seq) = end.recv(wait, idle) else {
            return Err("no ping for 30 s".into());
        };
        if seq == END {
            return Ok(());
        }
        if let Some(f) = flags.as_mut() {
            f.exchange();
        }
        end.send(seq);
    }
}

/// The flags of a control loop over Unix datagram sockets: a socket of its own that the other
/// agents send their flags to, and theirs.
struct Flags {
    sock: UnixDatagram,
    own: PathBuf,
    others: Vec<PathBuf>,
}

/// The size of the agents' flags message.
const FLAGS_BYTES: usize = core::mem::size_of::<shared_types::msg::agent_to_agent::Flags>();

impl Flags {
    /// Agent `i` of `n` (`peers` = "I/N"), whose id is `<base>-<i>`.
    fn open(id: &str, peers: &str) -> BenchResult<Self> {
        let bad = || format!("--peers {peers}: expected I/N with I < N");
        let (i, n) = peers.split_once('/').ok_or_else(bad)?;
        let (i, n): (usize, usize) = (i.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
        let base = id
            .strip_suffix(&format!("-{i}"))
            .filter(|_| i < n)
            .ok_or_else(bad)?;
        let own = sock_path(id, "flags");
        let _ = std::fs::remove_file(&own);
        let sock = UnixDatagram::bind(&own).map_err(|x| format!("{}: {x}", own.display()))?;
        sock.set_nonblocking(true).map_err(|x| x.to_string())?;
        let others = (0..n)
            .filter(|&j| j != i)
            .map(|j| sock_path(&format!("{base}-{j}"), "flags"))
            .collect();
        Ok(Flags { sock, own, others })
    }

    /// Takes in what has come, then sends to every other agent (one that is not up yet misses
    /// it, as an iceoryx2 subscriber not yet connected would).
    fn exchange(&mut self) {
        let mut b = [0u8; FLAGS_BYTES];
        while self.sock.recv(&mut b).is_ok() {}
        let b = [1u8; FLAGS_BYTES];
        for o in &self.others {
            let _ = self.sock.send_to(&b, o);
        }
    }
}

impl Drop for Flags {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.own);
    }
}

impl End {
    /// Pings until the echo answers: until its ports are up, a ping may find nobody.
    pub(super) fn hello(&mut self, wait: Wait) -> BenchResult<()> {
        let started = Instant::now();
        loop {
            self.send(0);
            if self.recv(wait, HELLO) == Some(0) {
                return Ok(());
            }
            if started.elapsed() > Duration::from_secs(20) {
                return Err("the echo did not answer".into());
            }
        }
    }

    /// Waits for the answer to ping `k`, skipping late answers to earlier ones.
    pub(super) fn recv_seq(&mut self, k: u64, wait: Wait) -> BenchResult<()> {
        loop {
            match self.recv(wait, Duration::from_secs(5)) {
                Some(s) if s == k => return Ok(()),
                Some(_) => continue,
                None => return Err(format!("the answer to message {k} was lost")),
            }
        }
    }
}

/// One-way latency over `rounds` round trips, after a warm-up, ns.
pub fn measure(
    bin_dir: &std::path::Path,
    id: &str,
    t: Transport,
    wait: Wait,
    rounds: usize,
) -> BenchResult<Percentiles> {
    let mut end = End::open(t, id, true, wait)?;
    let args: Vec<String> = [
        "bench-echo",
        "--transport",
        t.name(),
        "--wait",
        wait.name(),
        "--id",
        id,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut child = crate::launch::spawn(bin_dir, "swarm", &args).map_err(|e| e.to_string())?;
    let result = (|| {
        end.hello(wait).map_err(|e| format!("{}: {e}", t.name()))?;
        let warm = rounds / 10;
        let mut ns = Vec::with_capacity(rounds);
        for k in 1..=(warm + rounds) as u64 {
            let t0 = Instant::now();
            end.send(k);
            end.recv_seq(k, wait)
                .map_err(|e| format!("{}: {e}", t.name()))?;
            if k as usize > warm {
                ns.push(t0.elapsed().as_nanos() as u64 / 2);
            }
        }
        Ok(Percentiles::of(&mut ns))
    })();
    end.send(END);
    let _ = crate::launch::wait_or_kill(&mut child, Duration::from_secs(5));
    result
}
