//! Formation shapes and the geometry of a formation position (FP).
//!
//! A shape for `n` robots is an ordered list of FPs. FP 0 is the formation leader's (FL). Every
//! other FP has one or two local leaders (LL), always FPs earlier in the order, and a constraint
//! to each: the FP's offset from that LL in the *formation frame* (x along the formation's
//! heading, y to its left), at full scale. The order is the order of assignment, so when a FP's
//! turn comes its LLs are assigned already. The first FP after the FL has one LL (the FL); every
//! later FP of a triangle has two, so the graph is minimally rigid (2n - 3 edges); the line has
//! one LL per FP (the robot ahead).
//!
//! Shapes grow by rows, so the shape for `n` robots is the first `n` FPs of the shape for `n + 1`:
//! a formation that loses a robot keeps its earlier FPs.

use glam::DVec2;
use serde::{Deserialize, Serialize};

/// The predefined formation shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// Single file behind the FL.
    Line,
    /// Equilateral triangle with the FL at the apex; for more robots a triangular lattice
    /// that widens row by row.
    Equilateral,
    /// Right-angled triangle: a FP behind the FL and one beside that one (the right angle);
    /// for more robots, row r holds r + 1 FPs stepping to the right.
    Right,
}

impl ShapeKind {
    pub const ALL: [ShapeKind; 3] = [ShapeKind::Line, ShapeKind::Equilateral, ShapeKind::Right];

    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Line => "line",
            ShapeKind::Equilateral => "equilateral",
            ShapeKind::Right => "right",
        }
    }

    /// The code carried in messages.
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(c: u8) -> Option<Self> {
        Self::ALL.get(c as usize).copied()
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// One formation position.
#[derive(Clone, Debug, PartialEq)]
pub struct FpSpec {
    /// The FPs of its local leaders (earlier in the order); none for the FL's FP.
    pub lls: Vec<usize>,
    /// This FP's offset from each LL, formation frame, at full scale, m.
    pub offsets_m: Vec<DVec2>,
}

/// A formation shape for a number of robots.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    pub kind: ShapeKind,
    /// Where each FP lies relative to the FL, formation frame, full scale, m.
    pub ideal_m: Vec<DVec2>,
    pub fps: Vec<FpSpec>,
}

impl Shape {
    /// The shape `kind` for `n` robots with distance constraint `spacing_m` between neighbours.
    pub fn new(kind: ShapeKind, n: usize, spacing_m: f64) -> Self {
        let ideal_m = ideal_positions(kind, n, spacing_m);
        let fps = (0..n)
            .map(|j| {
                let lls = choose_lls(kind, &ideal_m, j);
                let offsets_m = lls.iter().map(|&l| ideal_m[j] - ideal_m[l]).collect();
                FpSpec { lls, offsets_m }
            })
            .collect();
        Self { kind, ideal_m, fps }
    }

    pub fn len(&self) -> usize {
        self.fps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.fps.is_empty()
    }
}

fn ideal_positions(kind: ShapeKind, n: usize, s: f64) -> Vec<DVec2> {
    let mut out = Vec::with_capacity(n);
    match kind {
        ShapeKind::Line => out.extend((0..n).map(|i| DVec2::new(-(i as f64) * s, 0.0))),
        ShapeKind::Equilateral | ShapeKind::Right => {
            let h = if kind == ShapeKind::Equilateral {
                s * 3f64.sqrt() / 2.0
            } else {
                s
            };
            'rows: for r in 0.. {
                for c in 0..=r {
                    if out.len() == n {
                        break 'rows;
                    }
                    let (rf, cf) = (r as f64, c as f64);
                    let y = match kind {
                        ShapeKind::Equilateral => (rf / 2.0 - cf) * s,
                        _ => -cf * s,
                    };
                    out.push(DVec2::new(-rf * h, y));
                }
            }
        }
    }
    out
}

/// The line follows the robot ahead; a triangle's FP takes the two nearest earlier FPs
/// (ties to the earlier one), the first FP after the FL only the FL.
fn choose_lls(kind: ShapeKind, ideal: &[DVec2], j: usize) -> Vec<usize> {
    match (kind, j) {
        (_, 0) => vec![],
        (ShapeKind::Line, _) | (_, 1) => vec![j - 1],
        _ => {
            // The two smallest of (distance, index), looking back from j - 1. The rows run
            // backwards from the FL (x never grows with the index), so once an earlier FP
            // lies further ahead in x alone than the second nearest is away, so does every
            // FP before it: a 256-robot shape looks at two rows for each FP, not at all those
            // before it (that was 0.4 ms, in every agent at the same step of an election).
            let key = |a: usize| (ideal[a].distance(ideal[j]), a);
            let less =
                |x: (f64, usize), y: (f64, usize)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).is_lt();
            let (mut first, mut second) = (key(j - 1), key(j - 2));
            if less(second, first) {
                (first, second) = (second, first);
            }
            for a in (0..j - 2).rev() {
                if ideal[a].x - ideal[j].x > second.0 {
                    break;
                }
                let k = key(a);
                if less(k, first) {
                    (first, second) = (k, first);
                } else if less(k, second) {
                    second = k;
                }
            }
            vec![first.1.min(second.1), first.1.max(second.1)]
        }
    }
}

/// Where a FP lies in the world, seen from one LL: the LL's position plus the constraint
/// rotated to the formation heading and scaled, m.
pub fn fp_from_ll(ll_pos: DVec2, offset_m: DVec2, heading_rad: f64, scale: f64) -> DVec2 {
    ll_pos + DVec2::from_angle(heading_rad).rotate(offset_m * scale)
}

/// The FP of a robot with several LLs: the mean of the FPs that each LL defines, m.
pub fn fp_from_lls(
    ll_positions: &[DVec2],
    offsets_m: &[DVec2],
    heading_rad: f64,
    scale: f64,
) -> Option<DVec2> {
    if ll_positions.is_empty() {
        return None;
    }
    let sum: DVec2 = ll_positions
        .iter()
        .zip(offsets_m)
        .map(|(&p, &o)| fp_from_ll(p, o, heading_rad, scale))
        .sum();
    Some(sum / ll_positions.len() as f64)
}

/// The paper's constraint (distance `l_m` and angle `theta_rad` from the follower to its LL,
/// measured counter-clockwise from the direction opposite to the formation's heading) as our
/// offset of the FP from the LL in the formation frame.
pub fn offset_from_paper(l_m: f64, theta_rad: f64) -> DVec2 {
    // follower->LL = l (cos(pi + theta), sin(pi + theta)); the FP's offset is its negation.
    DVec2::new(l_m * theta_rad.cos(), l_m * theta_rad.sin())
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn near(a: DVec2, b: DVec2) -> bool {
        (a - b).length() < 1e-9
    }

    #[test]
    fn line_of_three() {
        let s = Shape::new(ShapeKind::Line, 3, 0.36);
        assert_eq!(s.fps[1].lls, vec![0]);
        assert_eq!(s.fps[2].lls, vec![1]);
        assert!(near(s.fps[2].offsets_m[0], DVec2::new(-0.36, 0.0)));
    }

    #[test]
    fn equilateral_of_three() {
        let s = Shape::new(ShapeKind::Equilateral, 3, 0.36);
        let h = 0.36 * 3f64.sqrt() / 2.0;
        assert!(near(s.ideal_m[1], DVec2::new(-h, 0.18)));
        assert!(near(s.ideal_m[2], DVec2::new(-h, -0.18)));
        assert_eq!(s.fps[1].lls, vec![0]);
        assert_eq!(s.fps[2].lls, vec![0, 1]);
        // Every side is the spacing.
        assert!((s.ideal_m[1].distance(s.ideal_m[2]) - 0.36).abs() < 1e-12);
        assert!((s.ideal_m[0].distance(s.ideal_m[2]) - 0.36).abs() < 1e-12);
        // FP2 lies straight to the right of FP1.
        assert!(near(s.fps[2].offsets_m[1], DVec2::new(0.0, -0.36)));
    }

    #[test]
    fn right_of_three_has_its_right_angle_at_fp1() {
        let s = Shape::new(ShapeKind::Right, 3, 0.36);
        assert!(near(s.ideal_m[1], DVec2::new(-0.36, 0.0)));
        assert!(near(s.ideal_m[2], DVec2::new(-0.36, -0.36)));
        assert_eq!(s.fps[2].lls, vec![0, 1]);
        let (a, b) = (s.ideal_m[0] - s.ideal_m[1], s.ideal_m[2] - s.ideal_m[1]);
        assert!(a.dot(b).abs() < 1e-12);
    }

    #[test]
    fn larger_shapes_are_minimally_rigid_and_grow_by_prefix() {
        for kind in [ShapeKind::Equilateral, ShapeKind::Right] {
            for n in 2..40 {
                let s = Shape::new(kind, n, 0.36);
                let edges: usize = s.fps.iter().map(|f| f.lls.len()).sum();
                assert_eq!(edges, 2 * n - 3, "{kind:?} n={n}");
                for (j, f) in s.fps.iter().enumerate() {
                    assert!(f.lls.iter().all(|&l| l < j));
                }
                let bigger = Shape::new(kind, n + 1, 0.36);
                assert_eq!(&bigger.fps[..n], &s.fps[..]);
            }
        }
    }

    #[test]
    fn a_triangle_fp_follows_its_two_nearest_earlier_fps_ties_to_the_earlier() {
        for kind in [ShapeKind::Equilateral, ShapeKind::Right] {
            let s = Shape::new(kind, 300, 0.36);
            for j in 2..300 {
                // By definition: every earlier FP ordered by (distance, index), the first two.
                let mut earlier: Vec<(f64, usize)> = (0..j)
                    .map(|a| (s.ideal_m[a].distance(s.ideal_m[j]), a))
                    .collect();
                earlier.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                let mut want = vec![earlier[0].1, earlier[1].1];
                want.sort_unstable();
                assert_eq!(s.fps[j].lls, want, "{kind:?} FP {j}");
            }
        }
    }

    #[test]
    fn no_two_fps_closer_than_the_spacing() {
        for kind in ShapeKind::ALL {
            let s = Shape::new(kind, 30, 0.36);
            for i in 0..30 {
                for j in 0..i {
                    assert!(s.ideal_m[i].distance(s.ideal_m[j]) > 0.36 - 1e-9);
                }
            }
        }
    }

    #[test]
    fn fp_geometry_rotates_with_the_heading() {
        // Formation heading +y: "behind" is -y.
        let fp = fp_from_ll(DVec2::new(1.0, 1.0), DVec2::new(-0.36, 0.0), PI / 2.0, 1.0);
        assert!(near(fp, DVec2::new(1.0, 0.64)));
        let half = fp_from_ll(DVec2::ZERO, DVec2::new(-0.36, 0.0), 0.0, 0.5);
        assert!(near(half, DVec2::new(-0.18, 0.0)));
        let two = fp_from_lls(
            &[DVec2::ZERO, DVec2::new(0.0, 1.0)],
            &[DVec2::new(-1.0, 0.0), DVec2::new(-1.0, -1.0)],
            0.0,
            1.0,
        )
        .unwrap();
        assert!(near(two, DVec2::new(-1.0, 0.0)));
    }

    #[test]
    fn paper_constraint_conversion() {
        // Follower directly behind its LL: the LL is straight ahead of it, 180 deg from the back.
        assert!(near(offset_from_paper(0.36, PI), DVec2::new(-0.36, 0.0)));
        // 150 deg from the back, counter-clockwise: the FP is behind and to the left.
        let o = offset_from_paper(0.36, crate::units::deg(150.0));
        assert!(near(o, DVec2::new(-0.36 * 3f64.sqrt() / 2.0, 0.18)));
    }

    #[test]
    fn shape_codes_round_trip() {
        for k in ShapeKind::ALL {
            assert_eq!(ShapeKind::from_code(k.code()), Some(k));
            assert_eq!(ShapeKind::from_name(k.name()), Some(k));
        }
    }
}
