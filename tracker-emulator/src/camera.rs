//! The camera's noise model: frames at `rate_hz`, Gaussian position and yaw noise, markers
//! that go missing, and a delivery delay, as the scenario's [`TrackerSpec`] sets them.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use shared_types::geometry::{wrap_angle, Pose};
use shared_types::noise::{stream, Source};
use shared_types::scenario::TrackerSpec;
use std::collections::VecDeque;

/// One frame: a detection (or `None`) per robot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// When the frame was captured, s.
    pub capture_t_s: f64,
    pub markers: Vec<Option<Pose>>,
}

/// The camera's state: its random streams, the next capture, frames not yet delivered.
pub struct Camera {
    params: TrackerSpec,
    next_frame: u64,
    pending: VecDeque<Frame>,
    delivered: Option<Frame>,
    position_rng: ChaCha8Rng,
    yaw_rng: ChaCha8Rng,
    dropout_rng: ChaCha8Rng,
}

/// Slack on frame times, s: a step stamped a hair early still takes its frame.
const EPS_S: f64 = 1e-6;

impl Camera {
    pub fn new(params: TrackerSpec, seed: u64) -> Self {
        Self {
            params,
            next_frame: 0,
            pending: VecDeque::new(),
            delivered: None,
            position_rng: stream(seed, Source::TrackerPosition),
            yaw_rng: stream(seed, Source::TrackerYaw),
            dropout_rng: stream(seed, Source::TrackerDropout),
        }
    }

    /// Shows the camera the true poses at time `t_s` (`None` for an empty slot); returns the
    /// newest frame delivered by then, if any has been.
    pub fn observe(&mut self, t_s: f64, truth: &[Option<Pose>]) -> Option<&Frame> {
        let capture_t = self.next_frame as f64 / self.params.rate_hz;
        if t_s + EPS_S >= capture_t {
            let frame = self.capture(t_s, truth);
            self.pending.push_back(frame);
            // One capture per observation; skip frames the steps are too coarse to see.
            self.next_frame = ((t_s + EPS_S) * self.params.rate_hz).floor() as u64 + 1;
        }
        while self
            .pending
            .front()
            .is_some_and(|f| f.capture_t_s + self.params.latency_s <= t_s + EPS_S)
        {
            self.delivered = self.pending.pop_front();
        }
        self.delivered.as_ref()
    }

    fn capture(&mut self, t_s: f64, truth: &[Option<Pose>]) -> Frame {
        let pos = Normal::new(0.0, self.params.position_noise_sd_m).expect("validated sd");
        let yaw = Normal::new(0.0, self.params.yaw_noise_sd_rad).expect("validated sd");
        let markers = truth
            .iter()
            .map(|p| {
                let p = (*p)?;
                // Draw every stream for every robot so one dropout does not shift the others.
                let dropped = self.dropout_rng.random::<f64>() < self.params.dropout_probability;
                let (nx, ny) = (
                    pos.sample(&mut self.position_rng),
                    pos.sample(&mut self.position_rng),
                );
                let nyaw = yaw.sample(&mut self.yaw_rng);
                (!dropped).then(|| Pose::new(p.x + nx, p.y + ny, wrap_angle(p.yaw + nyaw)))
            })
            .collect();
        Frame {
            capture_t_s: t_s,
            markers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(n: usize) -> Vec<Option<Pose>> {
        (0..n)
            .map(|i| Some(Pose::new(i as f64, 2.0, 0.5)))
            .collect()
    }

    #[test]
    fn noise_statistics_match_the_parameters() {
        let mut cam = Camera::new(TrackerSpec::default(), 3);
        let t = truth(4);
        let (mut ex, mut ex2, mut ey2, mut n) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..5000 {
            let f = cam.observe(k as f64 * 0.02, &t).unwrap().clone();
            for (i, m) in f.markers.iter().enumerate() {
                let m = m.unwrap();
                let (dx, dyaw) = (m.x - i as f64, m.yaw - 0.5);
                ex += dx;
                ex2 += dx * dx;
                ey2 += dyaw * dyaw;
                n += 1.0;
            }
        }
        let (mean, sd, yaw_sd) = (ex / n, (ex2 / n).sqrt(), (ey2 / n).sqrt());
        assert!(mean.abs() < 3.0 * 0.002 / n.sqrt(), "mean {mean}");
        assert!((sd - 0.002).abs() < 0.00005, "sd {sd}");
        assert!((yaw_sd - 0.01).abs() < 0.0003, "yaw sd {yaw_sd}");
    }

    #[test]
    fn same_seed_same_frames() {
        let run = |seed| {
            let mut cam = Camera::new(TrackerSpec::default(), seed);
            (0..10)
                .map(|k| cam.observe(k as f64 * 0.02, &truth(3)).unwrap().clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    #[test]
    fn dropouts_happen_at_the_set_rate() {
        let params = TrackerSpec {
            dropout_probability: 0.2,
            ..Default::default()
        };
        let mut cam = Camera::new(params, 1);
        let (mut missing, mut total) = (0, 0);
        for k in 0..2000 {
            let f = cam.observe(k as f64 * 0.02, &truth(5)).unwrap();
            missing += f.markers.iter().filter(|m| m.is_none()).count();
            total += f.markers.len();
        }
        let rate = missing as f64 / total as f64;
        assert!((rate - 0.2).abs() < 0.015, "rate {rate}");
    }

    #[test]
    fn latency_delays_delivery() {
        let params = TrackerSpec {
            latency_s: 0.05,
            position_noise_sd_m: 0.0,
            yaw_noise_sd_rad: 0.0,
            ..Default::default()
        };
        let mut cam = Camera::new(params, 1);
        let moving = |t: f64| vec![Some(Pose::new(t, 0.0, 0.0))];
        assert!(cam.observe(0.0, &moving(0.0)).is_none());
        assert!(cam.observe(0.02, &moving(0.02)).is_none());
        // At 0.06 s the newest frame at least 0.05 s old was captured at 0.0 s.
        let f = cam.observe(0.04, &moving(0.04)).cloned();
        assert!(f.is_none());
        let f = cam.observe(0.06, &moving(0.06)).unwrap();
        assert_eq!(f.capture_t_s, 0.0);
        let f = cam.observe(0.08, &moving(0.08)).unwrap();
        assert!((f.capture_t_s - 0.02).abs() < 1e-12);
    }

    #[test]
    fn slower_camera_holds_frames() {
        let params = TrackerSpec {
            rate_hz: 10.0,
            ..Default::default()
        };
        let mut cam = Camera::new(params, 1);
        let stamps: Vec<f64> = (0..11)
            .map(|k| cam.observe(k as f64 * 0.02, &truth(1)).unwrap().capture_t_s)
            .collect();
        // Frames at 0.0 and 0.1 s; steps in between see the last one.
        assert_eq!(stamps[4], 0.0);
        assert!((stamps[5] - 0.1).abs() < 1e-12);
        assert!((stamps[10] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn empty_slots_stay_empty() {
        let mut cam = Camera::new(TrackerSpec::default(), 1);
        let f = cam.observe(0.0, &[None, Some(Pose::default())]).unwrap();
        assert!(f.markers[0].is_none());
        assert!(f.markers[1].is_some());
    }
}
