//! The control loop over Unix datagram sockets, as a user without shared memory would write it:
//! the run's messages sent as their bytes, a tag in front, one datagram each; every sender
//! that finds a queue full takes in its own while it waits, so that two agents sending to each
//! other never block each other (Linux queues 10 datagrams a socket by default).

use shared_types::msg::agent_to_agent::{Bids, Flags};
use shared_types::msg::agent_to_world::Cmd;
use shared_types::msg::tracker_to_agent::{Marker, Markers};
use shared_types::msg::world_to_agent::Scan;
use shared_types::process::termination_requested;
use std::collections::VecDeque;
use std::io::ErrorKind;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A message that travels as its bytes.
///
/// # Safety
/// Only for `#[repr(C)]` types of integers and floats with no implicit padding (their size
/// assertions in `shared-types` say so): every byte is initialised and any bytes are a value.
pub unsafe trait Plain: Copy + Default + 'static {}
// SAFETY: integers, floats and explicit `_pad` fields only, sizes asserted beside each type.
unsafe impl Plain for Scan {}
unsafe impl Plain for Markers {}
unsafe impl Plain for Cmd {}
unsafe impl Plain for Flags {}
unsafe impl Plain for Bids {}

/// `v`'s bytes.
pub fn bytes<T: Plain>(v: &T) -> &[u8] {
    // SAFETY: `Plain`: every byte of a T is initialised.
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), size_of::<T>()) }
}

/// A T from the first bytes of `b`, if there are enough.
pub fn read<T: Plain>(b: &[u8]) -> Option<T> {
    let mut v = T::default();
    (b.len() >= size_of::<T>()).then(|| {
        // SAFETY: `Plain`: any bytes are a T; the lengths were checked.
        unsafe {
            std::ptr::copy_nonoverlapping(b.as_ptr(), (&mut v as *mut T).cast(), size_of::<T>())
        };
        v
    })
}

/// What a datagram is: its first 8 bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Tag {
    /// World to agent: a [`Scan`], then the tracker's delivery, its first `count` markers.
    Step = 1,
    /// World to agent: the run is over.
    End = 2,
    /// Agent to world: a [`Cmd`] (a hello has step `READY_STEP`).
    Cmd = 3,
    /// Agent to agents: [`Flags`].
    Flags = 4,
    /// Agent to agents: [`Bids`].
    Bids = 5,
}

const HEAD: usize = 8;

/// The tag of datagram `b`, if it has one.
pub fn tag(b: &[u8]) -> Option<Tag> {
    let t = u64::from_le_bytes(b.get(..HEAD)?.try_into().ok()?);
    [Tag::Step, Tag::End, Tag::Cmd, Tag::Flags, Tag::Bids]
        .into_iter()
        .find(|x| *x as u64 == t)
}

/// Datagram `tag` carrying `v`, written into `out`.
pub fn encode<T: Plain>(tag: Tag, v: &T, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&(tag as u64).to_le_bytes());
    out.extend_from_slice(bytes(v));
}

/// The payload of datagram `b` as a T.
pub fn decode<T: Plain>(b: &[u8]) -> Option<T> {
    read(b.get(HEAD..)?)
}

/// The payload of datagram `b` as a T, if `b` is tagged `tag`.
pub fn decode_tagged<T: Plain>(b: &[u8], tag_: Tag) -> Option<T> {
    (tag(b) == Some(tag_)).then(|| decode(b)).flatten()
}

/// The bytes of [`Markers`] before its markers.
const MARKERS_HEAD: usize = size_of::<Markers>() - size_of::<[Marker; shared_types::MAX_ROBOTS]>();

/// A step's datagram: the scan and the first `m.count` markers (the rest of the message,
/// sized for the largest swarm, is not sent).
pub fn encode_step(scan: &Scan, m: &Markers, out: &mut Vec<u8>) {
    encode(Tag::Step, scan, out);
    let used = MARKERS_HEAD + size_of::<Marker>() * (m.count as usize).min(m.markers.len());
    out.extend_from_slice(&bytes(m)[..used]);
}

/// A step's scan, and its markers into `m` (`count` only those sent; the rest of `m` as it was).
pub fn decode_step(b: &[u8], m: &mut Markers) -> Option<Scan> {
    let scan = decode::<Scan>(b)?;
    let rest = &b[HEAD + size_of::<Scan>()..];
    // The markers' header, then each marker sent.
    if rest.len() < MARKERS_HEAD {
        return None;
    }
    let take = rest.len().min(size_of::<Markers>());
    // SAFETY: `Plain`: any bytes are Markers; at most its size is written.
    unsafe { std::ptr::copy_nonoverlapping(rest.as_ptr(), (m as *mut Markers).cast(), take) };
    let sent = (rest.len() - MARKERS_HEAD) / size_of::<Marker>();
    m.count = m.count.min(sent as u32);
    Some(scan)
}

/// Where a process of the loop in `dir` receives: `world` or `agent-<i>`.
pub fn path(dir: &Path, who: &str) -> PathBuf {
    dir.join(format!("{who}.sock"))
}

/// A process's own socket, bound at `path`, with what it took in while it waited to send.
pub struct Inbox {
    pub sock: UnixDatagram,
    path: PathBuf,
    backlog: VecDeque<Vec<u8>>,
    buf: Vec<u8>,
}

/// The largest datagram of the loop: a step's with every marker.
pub const MAX_DATAGRAM: usize = HEAD + size_of::<Scan>() + size_of::<Markers>();

impl Inbox {
    pub fn bind(path: PathBuf) -> Result<Self, String> {
        let _ = std::fs::remove_file(&path);
        let sock = UnixDatagram::bind(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        sock.set_nonblocking(true).map_err(|e| e.to_string())?;
        Ok(Self {
            sock,
            path,
            backlog: VecDeque::new(),
            buf: vec![0; MAX_DATAGRAM],
        })
    }

    /// A socket connected to `path` (so that a full queue there shows as not writable).
    pub fn connect(path: &Path) -> Result<UnixDatagram, String> {
        let s = UnixDatagram::unbound().map_err(|e| e.to_string())?;
        s.connect(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        s.set_nonblocking(true).map_err(|e| e.to_string())?;
        Ok(s)
    }

    /// Takes in every datagram waiting.
    fn drain(&mut self) {
        while let Ok(n) = self.sock.recv(&mut self.buf) {
            self.backlog.push_back(self.buf[..n].to_vec());
        }
    }

    /// Sends `b` on `to`; while its queue is full, takes in its own and waits for either (at
    /// most `limit`, or until SIGINT/SIGTERM). False if nobody is there any more (as an
    /// iceoryx2 publisher whose subscriber left).
    pub fn send(&mut self, to: &UnixDatagram, b: &[u8], limit: Duration) -> Result<bool, String> {
        let until = Instant::now() + limit;
        loop {
            match to.send(b) {
                Ok(_) => return Ok(true),
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => return Ok(false),
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    self.drain();
                    if termination_requested() {
                        return Err("interrupted".into());
                    }
                    if Instant::now() >= until {
                        return Err("a peer's queue stayed full".into());
                    }
                    poll(&[(&self.sock, libc::POLLIN), (to, libc::POLLOUT)], until);
                }
                Err(e) => return Err(e.to_string()),
            }
        }
    }

    /// The next datagram, waiting at most `limit` (or until SIGINT/SIGTERM); in this inbox's
    /// buffer, not a copy of its own.
    pub fn recv(&mut self, limit: Duration) -> Result<&[u8], String> {
        let until = Instant::now() + limit;
        loop {
            if let Some(b) = self.backlog.pop_front() {
                self.buf[..b.len()].copy_from_slice(&b);
                return Ok(&self.buf[..b.len()]);
            }
            match self.sock.recv(&mut self.buf) {
                Ok(n) => return Ok(&self.buf[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    if termination_requested() {
                        return Err("interrupted".into());
                    }
                    if Instant::now() >= until {
                        return Err(format!("nothing came for {} s", limit.as_secs()));
                    }
                    poll(&[(&self.sock, libc::POLLIN)], until);
                }
                Err(e) => return Err(e.to_string()),
            }
        }
    }
}

impl Drop for Inbox {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Waits until one of `fds` is ready for its events, or `until`.
fn poll(fds: &[(&UnixDatagram, libc::c_short)], until: Instant) {
    let mut p: Vec<libc::pollfd> = fds
        .iter()
        .map(|(s, ev)| libc::pollfd {
            fd: s.as_raw_fd(),
            events: *ev,
            revents: 0,
        })
        .collect();
    let ms = until
        .saturating_duration_since(Instant::now())
        .as_millis()
        .clamp(1, 1000) as libc::c_int;
    // SAFETY: `p` is a valid array of `p.len()` pollfds for the call's duration.
    let _ = unsafe { libc::poll(p.as_mut_ptr(), p.len() as libc::nfds_t, ms) };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_travels_with_only_the_markers_in_use() {
        let mut scan = Scan {
            step: 7,
            t_s: 0.14,
            beams: 360,
            ..Scan::default()
        };
        scan.ranges_m[359] = 2.5;
        let mut m = Markers {
            step: 6,
            count: 3,
            ..Markers::default()
        };
        m.markers[2].x_m = 1.25;
        m.markers[2].valid = 1;
        m.markers[3].x_m = 9.0; // beyond count: not sent
        let mut b = Vec::new();
        encode_step(&scan, &m, &mut b);
        assert_eq!(b.len(), 8 + (40 + 4 * 360) + 24 + 3 * 32);
        assert_eq!(tag(&b), Some(Tag::Step));
        let mut got = Markers::default();
        let s = decode_step(&b, &mut got).expect("decodes");
        assert_eq!((s.step, s.t_s, s.ranges_m[359]), (7, 0.14, 2.5));
        assert_eq!((got.step, got.count), (6, 3));
        assert_eq!((got.markers[2].x_m, got.markers[2].valid), (1.25, 1));
        assert_eq!(got.markers[3].x_m, 0.0);
    }

    #[test]
    fn short_or_unknown_datagrams_are_refused() {
        let mut b = Vec::new();
        encode(Tag::Cmd, &Cmd::default(), &mut b);
        assert!(decode::<Cmd>(&b).is_some());
        assert!(decode::<Cmd>(&b[..b.len() - 1]).is_none());
        assert_eq!(tag(&9u64.to_le_bytes()), None);
        assert_eq!(tag(&[1, 0]), None);
    }
}
