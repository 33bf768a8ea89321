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
use shared_types::process::wait_at_most;
use shared_types::services::{create_node, OpenError, PortResult, Run, Svc};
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
    Scan(Shm<Scan>),
    Raw(Shm<Raw>),
    Unix {
        sock: UnixDatagram,
        peer: PathBuf,
        own: PathBuf,
        msg: Box<Raw>,
    },
}

/// An end over iceoryx2: a publish-subscribe service each way, an event each way beside it,
/// and the message it sends, made once.
pub(super) struct Shm<T: Message> {
    tx: Publisher<Svc, T, ()>,
    rx: Subscriber<Svc, T, ()>,
    wake_tx: Notifier<Svc>,
    wake_rx: Listener<Svc>,
    wait: Wait,
    msg: Box<T>,
    _node: Node<Svc>,
}

/// A payload that carries the ping's sequence number.
pub(super) trait Message: ZeroCopySend + core::fmt::Debug + Copy + 'static {
    fn set_seq(&mut self, seq: u64);
    fn seq(&self) -> Option<u64>;
}

impl Message for Scan {
    fn set_seq(&mut self, seq: u64) {
        self.step = seq;
    }
    fn seq(&self) -> Option<u64> {
        Some(self.step)
    }
}

impl Message for Raw {
    fn set_seq(&mut self, seq: u64) {
        self[..8].copy_from_slice(&seq.to_le_bytes());
    }
    fn seq(&self) -> Option<u64> {
        seq_of(&self[..])
    }
}

impl<T: Message> Shm<T> {
    /// Sends `seq` with one copy of the message, straight into a loaned sample (as a socket
    /// makes one into the kernel; `send_copy` takes the payload by value, a copy through the
    /// stack more), and wakes a receiver that blocks.
    fn send(&mut self, seq: u64) -> bool {
        self.msg.set_seq(seq);
        let ok = match self.tx.loan_uninit() {
            Ok(sample) => sample.write_payload(*self.msg).send().is_ok(),
            Err(_) => false,
        };
        // One that polls needs no wake-up (nor its system call).
        if self.wait == Wait::Blocking {
            let _ = self.wake_tx.notify();
        }
        ok
    }

    /// The next message's sequence number if one is there; else waits (blocking, until
    /// `until`) or, polling, returns at once: the caller looks again (iceoryx2's events are
    /// sockets: looking at one would cost a system call).
    fn try_recv(&self, until: Instant) -> Option<u64> {
        if let Ok(Some(s)) = self.rx.receive() {
            return s.seq();
        }
        if self.wait == Wait::Blocking {
            let left = until.saturating_duration_since(Instant::now());
            let _ = wait_at_most(&self.wake_rx, left);
        }
        None
    }
}

/// The two services of a ping-pong end over our scan service, opened as a run opens them.
fn scan_end(id: &str, pinger: bool, wait: Wait) -> Result<Shm<Scan>, OpenError> {
    let (out, inn) = if pinger { (0, 1) } else { (1, 0) };
    let node = create_node(id, if pinger { "ping" } else { "echo" })?;
    let run = Run::new(id, 2);
    let mut msg = Box::new(Scan {
        beams: 360,
        ..Scan::default()
    });
    msg.ranges_m.iter_mut().for_each(|r| *r = 1.0);
    Ok(Shm {
        tx: run.scan(&node, out)?.publisher_builder().create().port()?,
        rx: run.scan(&node, inn)?.subscriber_builder().create().port()?,
        wake_tx: run.wake(&node, out)?.notifier_builder().create().port()?,
        wake_rx: run.wake(&node, inn)?.listener_builder().create().port()?,
        wait,
        msg,
        _node: node,
    })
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
        match t {
            Transport::ScanService => scan_end(id, pinger, wait)
                .map(End::Scan)
                .map_err(|e| e.to_string()),
            Transport::Iceoryx2Raw => {
                let (out, inn) = if pinger { (0, 1) } else { (1, 0) };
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
                Ok(End::Raw(Shm {
                    tx,
                    rx,
                    wake_tx,
                    wake_rx,
                    wait,
                    msg: Box::new([1; PAYLOAD_BYTES]),
                    _node: node,
                }))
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
            End::Scan(e) => e.send(seq),
            End::Raw(e) => e.send(seq),
            End::Unix {
                sock, peer, msg, ..
            } => {
                msg.set_seq(seq);
                sock.send_to(&msg[..], &*peer).is_ok()
            }
        }
    }

    /// The next message, waiting as `wait` says, for at most `limit`.
    fn recv(&mut self, wait: Wait, limit: Duration) -> Option<u64> {
        let until = Instant::now() + limit;
        loop {
            let got = match self {
                End::Scan(e) => e.try_recv(until),
                End::Raw(e) => e.try_recv(until),
                End::Unix { sock, .. } => {
                    let mut b = [0u8; PAYLOAD_BYTES];
                    if wait == Wait::Blocking {
                        let left = until.saturating_duration_since(Instant::now());
                        let _ = sock.set_read_timeout(Some(left.max(Duration::from_micros(1))));
                    }
                    sock.recv(&mut b).ok().and_then(|n| seq_of(&b[..n]))
                }
            };
            if got.is_some() {
                return got;
            }
            if Instant::now() >= until {
                return None;
            }
        }
    }
}

/// The sequence number at the head of a raw payload.
fn seq_of(b: &[u8]) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(..8)?.try_into().ok()?))
}

/// The last message: the echo ends.
pub(super) const END: u64 = u64::MAX;
/// Until the echo answers, the first ping is repeated this often.
const HELLO: Duration = Duration::from_millis(2);

/// The echo side (`swarm bench-echo`): sends every message back until the last.
pub fn echo(t: Transport, wait: Wait, id: &str) -> BenchResult<()> {
    let mut end = End::open(t, id, false, wait)?;
    let idle = Duration::from_secs(30);
    loop {
        let Some(seq) = end.recv(wait, idle) else {
            return Err("no ping for 30 s".into());
        };
        if seq == END {
            return Ok(());
        }
        end.send(seq);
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
