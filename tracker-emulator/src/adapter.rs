//! The tracker process: wakes on each `world/truth`, shows it to the [`Camera`], publishes what
//! the camera delivered as of that step on `tracker/markers`, and wakes the agents that may be
//! waiting for it.

use crate::camera::{Camera, Frame};
use shared_types::geometry::Pose;
use shared_types::msg::tracker_to_agent::{Marker, Markers};
use shared_types::msg::world_to_observers::{Truth, SLOT_EMPTY};
use shared_types::process::{termination_requested, wait_failed, ChildArgs};
use shared_types::scenario::Mode;
use shared_types::services::{create_node, OpenError, PortResult, Run};
use std::time::Duration;

/// How long to wait for world-sim before checking for a stop request again.
const POLL: Duration = Duration::from_millis(200);

/// Runs the tracker until the run ends, world-sim's truth says `end`, or SIGINT/SIGTERM.
pub fn run(args: &ChildArgs) -> Result<(), OpenError> {
    let scenario = args.load_scenario("tracker-emulator");
    let run = Run::new(&args.run_id, scenario.capacity());
    let node = create_node(&args.run_id, "tracker")?;
    // Listening before subscribing: world-sim starts once the truth has its subscribers.
    let wake = run
        .tracker_wake(&node)?
        .listener_builder()
        .create()
        .port()?;
    let truth = run.truth(&node)?.subscriber_builder().create().port()?;
    let markers = run.markers(&node)?.publisher_builder().create().port()?;
    let wakes = (0..run.agents)
        .map(|i| run.wake(&node, i)?.notifier_builder().create().port())
        .collect::<Result<Vec<_>, _>>()?;

    let lockstep = scenario.mode == Mode::Lockstep;
    let mut camera = Camera::new(scenario.tracker.clone(), scenario.seed);
    let mut poses: Vec<Option<Pose>> = Vec::with_capacity(run.agents);
    loop {
        if termination_requested() {
            return Ok(());
        }
        if wait_failed(wake.timed_wait(|_| {}, POLL)) {
            return Ok(());
        }
        while let Ok(Some(sample)) = truth.receive() {
            let t: &Truth = &sample;
            if t.end != 0 {
                return Ok(());
            }
            let n = (t.count as usize).min(t.robots.len());
            poses.clear();
            poses.extend(
                t.robots[..n]
                    .iter()
                    .map(|r| (r.slot != SLOT_EMPTY).then(|| Pose::new(r.x_m, r.y_m, r.yaw_rad))),
            );
            let frame = camera.observe(t.t_s, &poses);
            let Ok(out) = markers.loan_uninit() else {
                continue;
            };
            let mut out = out.write_payload(Markers::default());
            fill_markers(out.payload_mut(), t.step, n, frame);
            if out.send().is_err() {
                continue;
            }
            // In lockstep an agent needs the markers of step k - 1 only once the scan of step k
            // is out, which comes after the truth of step k. If that truth is not here yet, no
            // agent can be waiting for these markers: they will be there when it looks, and
            // waking every agent for them would only take the cores from the step. In realtime
            // an agent steps on its scan with the newest markers there are, and waits only
            // for those of the first step (a warm-up step, which world-sim waits for).
            let late = t.step == 0 || (lockstep && truth.has_samples().unwrap_or(true));
            if late {
                for w in wakes.iter().take(n) {
                    let _ = w.notify();
                }
            }
        }
    }
}

/// `m` (all markers invalid) as the delivery of step `step` for `n` robots: the detections of
/// `frame`, or none (capture time NaN) while no frame has been delivered.
pub fn fill_markers(m: &mut Markers, step: u64, n: usize, frame: Option<&Frame>) {
    m.step = step;
    m.count = n as u32;
    let Some(f) = frame else {
        m.capture_t_s = f64::NAN;
        return;
    };
    m.capture_t_s = f.capture_t_s;
    for (slot, det) in m.markers.iter_mut().zip(&f.markers) {
        if let Some(p) = det {
            *slot = Marker {
                x_m: p.x,
                y_m: p.y,
                yaw_rad: p.yaw,
                valid: 1,
                _pad: [0; 7],
            };
        }
    }
}
