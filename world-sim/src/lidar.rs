//! The emulated 360 deg laser: true ranges by ray casting, then seeded Gaussian range noise.
//!
//! Beams follow `sensor_msgs/LaserScan`: beam i is at body angle `-pi + i * 2 pi / beams`, and
//! a beam with no return within `range_max_m` reads +inf.

use core::f64::consts::{PI, TAU};
use glam::DVec2;
use parry2d::math::Vector;
use parry2d::query::{Ray, RayCast};
use parry2d::shape::{Ball, Segment};
use rand_distr::{Distribution, Normal};
use shared_types::geometry::{Obstacles, Pose};
use shared_types::MAX_BEAMS;

/// The laser of every robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaserParams {
    /// Beams per scan, spread evenly over 360 deg.
    pub beams: usize,
    /// Longest range that returns, m.
    pub range_max_m: f64,
    /// Standard deviation of the Gaussian range noise, m.
    pub range_noise_sd_m: f64,
}

impl Default for LaserParams {
    /// 360 beams, 1.0 m, 0.002 m noise.
    fn default() -> Self {
        Self {
            beams: 360,
            range_max_m: 1.0,
            range_noise_sd_m: 0.002,
        }
    }
}

/// Body-frame angle of beam `i` of `beams`, rad: `-pi + i * 2 pi / beams`.
pub fn beam_angle(i: usize, beams: usize) -> f64 {
    -PI + i as f64 * TAU / beams as f64
}

/// Fills `out[..laser.beams]` with the true range of each beam of robot `me`, m, measured from
/// its centre (where the laser sits); +inf where nothing lies within `laser.range_max_m`.
///
/// What a beam can hit: every obstacle segment and circle, and every other robot `j` with
/// `present[j]`, as a disc of `robot_radius_m` at `poses[j]` (robots see and occlude each
/// other). The robot's own body is not seen. A `me` outside `poses` reads all +inf; a
/// missing `present[j]` counts as absent; only `out.len()` beams are written if it is short.
pub fn cast_scan(
    me: usize,
    poses: &[Pose],
    present: &[bool],
    robot_radius_m: f64,
    obstacles: &Obstacles,
    laser: &LaserParams,
    out: &mut [f32],
) {
    let n = laser.beams.min(out.len());
    let out = &mut out[..n];
    out.fill(f32::INFINITY);
    let Some(pose) = poses.get(me) else {
        return;
    };
    let scan = ScanFrame::new(*pose, laser);
    for s in &obstacles.segments {
        scan.segment(s.a, s.b, out);
    }
    for c in &obstacles.circles {
        scan.disc(c.center, c.radius_m, out);
    }
    for (j, other) in poses.iter().enumerate() {
        if j != me && present.get(j).copied().unwrap_or(false) {
            scan.disc(other.p(), robot_radius_m, out);
        }
    }
}

/// Adds N(0, `sd_m`) to every finite range of `ranges`, m. A range pushed beyond
/// `range_max_m` becomes +inf (the real sensor would see nothing there); none goes below 0.
/// +inf ranges draw nothing, so the stream only advances on returns; an sd of 0 or less
/// (or not finite) adds nothing.
pub fn add_noise(ranges: &mut [f32], sd_m: f64, range_max_m: f64, rng: &mut impl rand::Rng) {
    // No sd (or a negative or non-finite one): no noise, rather than a panic.
    let Some(normal) = (sd_m > 0.0).then(|| Normal::new(0.0, sd_m).ok()).flatten() else {
        return;
    };
    for r in ranges.iter_mut().filter(|r| r.is_finite()) {
        let noisy = (f64::from(*r) + normal.sample(rng)).max(0.0);
        *r = if noisy > range_max_m {
            f32::INFINITY
        } else {
            noisy as f32
        };
    }
}

/// Beams between two directions computed from their angle (the others by rotation).
const ANCHOR_BEAMS: usize = 32;

/// One scan's geometry: shapes are cast in a frame centred on the robot (world-aligned), so
/// parry's f32 keeps sub-micrometre precision however far the robot is from the origin.
struct ScanFrame {
    origin: DVec2,
    yaw: f64,
    range_max_m: f64,
    increment: f64,
    /// World-frame direction of each beam up to `MAX_BEAMS`: one table per scan, rather than
    /// a sine and cosine per beam per shape.
    dirs: [Vector; MAX_BEAMS],
}

impl ScanFrame {
    fn new(pose: Pose, laser: &LaserParams) -> Self {
        let increment = TAU / laser.beams.max(1) as f64;
        let mut dirs = [Vector::ZERO; MAX_BEAMS];
        // Beam i + 1 is beam i turned by one increment: a rotation a beam rather than a sine
        // and a cosine (a quarter of world-sim's time with few robots), taken afresh every
        // ANCHOR_BEAMS beams so that rounding cannot build up.
        let turn = DVec2::from_angle(increment);
        let mut d = DVec2::X;
        for (i, out) in dirs.iter_mut().enumerate().take(laser.beams) {
            d = if i % ANCHOR_BEAMS == 0 {
                DVec2::from_angle(pose.yaw - PI + i as f64 * increment)
            } else {
                turn.rotate(d)
            };
            *out = d.as_vec2();
        }
        Self {
            origin: pose.p(),
            yaw: pose.yaw,
            range_max_m: laser.range_max_m,
            increment,
            dirs,
        }
    }

    fn direction(yaw: f64, increment: f64, i: usize) -> Vector {
        DVec2::from_angle(yaw - PI + i as f64 * increment).as_vec2()
    }

    fn ray(&self, i: usize) -> Ray {
        let dir = match self.dirs.get(i) {
            Some(d) => *d,
            None => Self::direction(self.yaw, self.increment, i),
        };
        Ray::new(Vector::ZERO, dir)
    }

    /// Casts the beams that may hit the segment a-b (world frame, m).
    fn segment(&self, a: DVec2, b: DVec2, out: &mut [f32]) {
        let (a, b) = (a - self.origin, b - self.origin);
        let seg = shared_types::geometry::Segment { a, b };
        if seg.distance(DVec2::ZERO) > self.range_max_m {
            return;
        }
        // Seen from outside its line, a segment spans the short arc between its end points.
        let (ta, tb) = (a.y.atan2(a.x), b.y.atan2(b.x));
        let span = shared_types::geometry::wrap_angle(tb - ta);
        let window = if a.perp_dot(b).abs() < 1e-12 && a.dot(b) <= 0.0 {
            None // the laser sits on the segment: it may be seen anywhere
        } else {
            Some((ta + span / 2.0, span.abs() / 2.0))
        };
        let shape = Segment::new(a.as_vec2(), b.as_vec2());
        self.cast_window(window, out, |ray, max| shape.cast_local_ray(ray, max, true));
    }

    /// Casts the beams that may hit the disc of `radius_m` at `centre` (world frame, m).
    fn disc(&self, centre: DVec2, radius_m: f64, out: &mut [f32]) {
        let rel = centre - self.origin;
        let d = rel.length();
        if d - radius_m > self.range_max_m {
            return;
        }
        let window =
            (d > radius_m).then(|| (rel.y.atan2(rel.x), (radius_m / d).clamp(0.0, 1.0).asin()));
        // Casting from the disc's centre, that is the ray shifted by -rel.
        let ball = Ball::new(radius_m as f32);
        let shift = (-rel).as_vec2();
        self.cast_window(window, out, |ray, max| {
            ball.cast_local_ray(&ray.translate_by(shift), max, true)
        });
    }

    /// Casts every beam within `window` = (world bearing, half width), rad, or every beam for
    /// `None`, keeping the nearest return in `out`.
    fn cast_window(
        &self,
        window: Option<(f64, f64)>,
        out: &mut [f32],
        cast: impl Fn(&Ray, f32) -> Option<f32>,
    ) {
        let beams = out.len();
        if beams == 0 {
            return;
        }
        // One beam of margin either side absorbs the rounding of the bearings.
        let (first, count) = match window {
            Some((bearing, half)) => {
                let from = bearing - self.yaw + PI - half;
                let lo = (from / self.increment).floor() as i64 - 1;
                let hi = ((from + 2.0 * half) / self.increment).ceil() as i64 + 1;
                (lo, ((hi - lo + 1) as usize).min(beams))
            }
            None => (0, beams),
        };
        let max = self.range_max_m as f32;
        for k in first..first + count as i64 {
            let i = k.rem_euclid(beams as i64) as usize;
            if let Some(toi) = cast(&self.ray(i), max) {
                if toi <= max && toi < out[i] {
                    out[i] = toi;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
