//! Planar geometry in the world frame (REP-103: x forward, y left, yaw counter-clockwise).

use glam::DVec2;
use serde::{Deserialize, Serialize};

/// Wraps an angle to (-pi, pi], rad.
pub fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    let mut w = rem_tau(a); // [0, 2pi)
    if w > PI {
        w -= TAU;
    }
    w
}

/// `a.rem_euclid(2 pi)`, bit for bit, rad in [0, 2 pi). Without the `fmod` call for |a| < 2 pi,
/// where `fmod` returns `a` itself: nearly every angle, and an agent of a 256-robot swarm wraps
/// some 300 a step (each marker's yaw).
pub fn rem_tau(a: f64) -> f64 {
    use core::f64::consts::TAU;
    if a.abs() < TAU {
        // What rem_euclid does with the remainder a: below 0, one turn added.
        if a < 0.0 {
            a + TAU
        } else {
            a
        }
    } else {
        a.rem_euclid(TAU)
    }
}

/// A robot's pose in the world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// Heading, rad, counter-clockwise from the x axis, in (-pi, pi].
    pub yaw: f64,
}

impl Pose {
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }
    /// Position as a vector, m.
    pub fn p(&self) -> DVec2 {
        DVec2::new(self.x, self.y)
    }
    /// Unit vector of the heading.
    pub fn dir(&self) -> DVec2 {
        DVec2::from_angle(self.yaw)
    }
    /// `v` (world frame) expressed in this pose's body frame.
    pub fn to_body(&self, v: DVec2) -> DVec2 {
        DVec2::from_angle(-self.yaw).rotate(v)
    }
}

/// A wall segment, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: DVec2,
    pub b: DVec2,
}

impl Segment {
    /// Closest point of the segment to `p`.
    pub fn closest_point(&self, p: DVec2) -> DVec2 {
        let ab = self.b - self.a;
        let len2 = ab.length_squared();
        if len2 <= f64::EPSILON {
            return self.a;
        }
        let t = ((p - self.a).dot(ab) / len2).clamp(0.0, 1.0);
        self.a + ab * t
    }
    /// Distance from `p` to the segment, m.
    pub fn distance(&self, p: DVec2) -> f64 {
        (p - self.closest_point(p)).length()
    }
}

/// A round pillar, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    pub center: DVec2,
    pub radius_m: f64,
}

/// Every static obstacle of a scenario, as segments and circles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obstacles {
    pub segments: Vec<Segment>,
    pub circles: Vec<Circle>,
}

impl Obstacles {
    /// Distance from `p` to the nearest obstacle surface, m; +inf when there is none.
    pub fn distance(&self, p: DVec2) -> f64 {
        let s = self.segments.iter().map(|s| s.distance(p));
        let c = self
            .circles
            .iter()
            .map(|c| (p - c.center).length() - c.radius_m);
        s.chain(c).fold(f64::INFINITY, f64::min)
    }

    /// The nearest surface point to `p` and its distance, if there is any obstacle.
    pub fn nearest(&self, p: DVec2) -> Option<(DVec2, f64)> {
        let mut best: Option<(DVec2, f64)> = None;
        let mut consider = |q: DVec2, d: f64| {
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((q, d));
            }
        };
        for s in &self.segments {
            let q = s.closest_point(p);
            consider(q, (p - q).length());
        }
        for c in &self.circles {
            let r = p - c.center;
            let len = r.length();
            let dir = if len > 0.0 { r / len } else { DVec2::X };
            consider(c.center + dir * c.radius_m, len - c.radius_m);
        }
        best
    }

    pub fn is_empty(&self) -> bool {
        self.segments.is_empty() && self.circles.is_empty()
    }

    /// Axis-aligned bounds (min, max) of every obstacle, if there is any.
    pub fn bounds(&self) -> Option<(DVec2, DVec2)> {
        let pts = self
            .segments
            .iter()
            .flat_map(|s| [(s.a, 0.0), (s.b, 0.0)])
            .chain(self.circles.iter().map(|c| (c.center, c.radius_m)));
        pts.fold(None, |acc, (p, r)| {
            let (lo, hi) = (p - DVec2::splat(r), p + DVec2::splat(r));
            Some(match acc {
                None => (lo, hi),
                Some((a, b)) => (a.min(lo), b.max(hi)),
            })
        })
    }
}

/// Segments of an open polyline through `pts`.
pub fn polyline(pts: &[DVec2]) -> impl Iterator<Item = Segment> + '_ {
    pts.windows(2).map(|w| Segment { a: w[0], b: w[1] })
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{PI, TAU};

    #[test]
    fn rem_tau_is_rem_euclid_bit_for_bit() {
        let special = [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            -1e-17,
            PI,
            -PI,
            TAU,
            -TAU,
            TAU - 1e-15,
            -(TAU - 1e-15),
            f64::from_bits(TAU.to_bits() - 1),
            -f64::from_bits(TAU.to_bits() - 1),
            3.0 * TAU + 0.1,
            -7.5,
            1e9,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let swept = (-2000..=2000).map(|i| i as f64 * 0.00731);
        for a in special.into_iter().chain(swept) {
            assert_eq!(rem_tau(a).to_bits(), a.rem_euclid(TAU).to_bits(), "{a}");
        }
        assert!(rem_tau(f64::NAN).is_nan());
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn segment_distance() {
        let s = Segment {
            a: DVec2::new(0.0, 0.0),
            b: DVec2::new(2.0, 0.0),
        };
        assert!((s.distance(DVec2::new(1.0, 0.5)) - 0.5).abs() < 1e-12);
        assert!((s.distance(DVec2::new(3.0, 0.0)) - 1.0).abs() < 1e-12);
        assert!((s.distance(DVec2::new(-3.0, 4.0)) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn obstacle_distance_to_circle_surface() {
        let o = Obstacles {
            segments: vec![],
            circles: vec![Circle {
                center: DVec2::new(1.0, 1.0),
                radius_m: 0.5,
            }],
        };
        assert!((o.distance(DVec2::new(1.0, 3.0)) - 1.5).abs() < 1e-12);
        let (q, d) = o.nearest(DVec2::new(1.0, 3.0)).unwrap();
        assert!((q - DVec2::new(1.0, 1.5)).length() < 1e-12);
        assert!((d - 1.5).abs() < 1e-12);
        assert_eq!(Obstacles::default().distance(DVec2::ZERO), f64::INFINITY);
    }

    #[test]
    fn body_frame() {
        let pose = Pose::new(0.0, 0.0, PI / 2.0);
        // A point ahead of a robot facing +y is at +x in its body frame.
        let b = pose.to_body(DVec2::new(0.0, 1.0));
        assert!((b - DVec2::new(1.0, 0.0)).length() < 1e-12);
    }
}
