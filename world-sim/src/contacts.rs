//! Keeping robots (discs of one radius) out of walls, pillars and each other.
//!
//! Contacts are resolved by projection, not forces: after the robots move, each overlap is
//! undone by moving the disc along the contact normal until it just touches. Projections
//! are repeated until nothing overlaps; if that does not settle (a robot squeezed between
//! others and a wall), the robots still overlapping go back to where they were before the
//! step, which did not overlap. So no robot ever ends a step inside anything.

use glam::DVec2;
use shared_types::geometry::{Obstacles, Segment};

/// Largest overlap left after resolution, m.
pub const OVERLAP_TOL_M: f64 = 1e-9;
/// Surfaces within this gap, m, touch.
pub const TOUCH_TOL_M: f64 = 1e-6;
/// Most projection passes in one resolution.
pub const MAX_PASSES: usize = 32;
/// Overlaps below this are rounding, not worth a correction, m.
const SLOP_M: f64 = 1e-12;

/// The robots of one resolution.
pub struct Bodies<'a> {
    /// Where the robots moved to, m; resolved in place.
    pub pos: &'a mut [DVec2],
    /// Where they were before the move (not overlapping), m.
    pub prev: &'a [DVec2],
    /// Whether each may be pushed; the others are as immovable as a wall.
    pub movable: &'a [bool],
}

/// What a resolution took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Resolution {
    /// Projection passes run.
    pub passes: usize,
    /// Robots put back where they were because the passes did not settle.
    pub reverted: usize,
}

/// Resolves every overlap among `bodies` (discs of `radius_m`) and with `obstacles`.
///
/// Afterwards no two robots are closer than `2 radius_m - OVERLAP_TOL_M` and no robot is
/// closer than `radius_m - OVERLAP_TOL_M` to an obstacle, provided `bodies.prev` was so.
pub fn resolve(bodies: Bodies<'_>, radius_m: f64, obstacles: &Obstacles) -> Resolution {
    let Bodies { pos, prev, movable } = bodies;
    let n = pos.len().min(prev.len()).min(movable.len());
    let (pos, prev, movable) = (&mut pos[..n], &prev[..n], &movable[..n]);
    let mut out = Resolution::default();
    while out.passes < MAX_PASSES {
        out.passes += 1;
        let mut moved = false;
        for j in 1..n {
            for i in 0..j {
                moved |= separate(pos, prev, movable, i, j, 2.0 * radius_m);
            }
        }
        // Walls last, so that a pass that settles leaves them exactly satisfied.
        for i in (0..n).filter(|&i| movable[i]) {
            if let Some(p) = push_out_of_obstacles(pos[i], prev[i], radius_m, obstacles) {
                pos[i] = p;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    // Each round puts back at least one robot, so this ends within n rounds.
    loop {
        let mut any = false;
        for i in 0..n {
            if movable[i] && pos[i] != prev[i] && overlaps_any(pos, i, radius_m, obstacles) {
                pos[i] = prev[i];
                out.reverted += 1;
                any = true;
            }
        }
        if !any {
            return out;
        }
    }
}

/// Where a disc at `p` of `radius_m` goes to get out of every obstacle it overlaps (one sweep,
/// each overlap undone along its normal to exactly `radius_m`), or `None` if it overlaps none.
/// `prev` (where it came from) decides the side when its centre lies on a wall.
pub fn push_out_of_obstacles(
    p: DVec2,
    prev: DVec2,
    radius_m: f64,
    obstacles: &Obstacles,
) -> Option<DVec2> {
    let mut q = p;
    for s in &obstacles.segments {
        q = push_out_of_segment(q, prev, radius_m, s);
    }
    for c in &obstacles.circles {
        let reach = c.radius_m + radius_m;
        if (q - c.center).length_squared() < (reach - SLOP_M).powi(2) {
            q = c.center + normal(q - c.center, prev - c.center, DVec2::X) * reach;
        }
    }
    (q != p).then_some(q)
}

/// `q` moved out of segment `s` to exactly `radius_m`: along the segment's normal beside it,
/// radially from the end point beyond it.
fn push_out_of_segment(q: DVec2, prev: DVec2, radius_m: f64, s: &Segment) -> DVec2 {
    let ab = s.b - s.a;
    let len = ab.length();
    let t = if len > 0.0 {
        (q - s.a).dot(ab) / (len * len)
    } else {
        0.0
    };
    if t > 0.0 && t < 1.0 {
        // Beside the segment: only the signed distance h changes, so there is no rounding of
        // a near-zero `q - closest` into a wrong direction.
        let n = ab.perp() / len;
        let h = (q - s.a).dot(n);
        if h.abs() >= radius_m - SLOP_M {
            return q;
        }
        // On the wall itself: to the side the robot came from.
        let side = if h.abs() > 1e-9 {
            h
        } else {
            (prev - s.a).dot(n)
        };
        let target = if side < 0.0 { -radius_m } else { radius_m };
        return q + n * (target - h);
    }
    let end = if t <= 0.0 { s.a } else { s.b };
    if (q - end).length_squared() >= (radius_m - SLOP_M).powi(2) {
        return q;
    }
    end + normal(q - end, prev - end, ab.perp().normalize_or(DVec2::Y)) * radius_m
}

/// Whether a disc at `p` of `radius_m` touches an obstacle (a gap of at most `TOUCH_TOL_M`).
pub fn touches_obstacle(p: DVec2, radius_m: f64, obstacles: &Obstacles) -> bool {
    obstacles.distance(p) - radius_m <= TOUCH_TOL_M
}

/// Whether two discs of `radius_m` at `a` and `b` touch (a gap of at most `TOUCH_TOL_M`).
pub fn touch(a: DVec2, b: DVec2, radius_m: f64) -> bool {
    a.distance(b) - 2.0 * radius_m <= TOUCH_TOL_M
}

/// Index of the unordered pair {i, j}, i != j, in a triangular table; adding robot n only
/// appends pairs, so a table grows without moving its entries.
pub fn pair_index(i: usize, j: usize) -> usize {
    let (lo, hi) = if i < j { (i, j) } else { (j, i) };
    hi * (hi - 1) / 2 + lo
}

/// Pairs among `n` robots.
pub fn pair_count(n: usize) -> usize {
    n * n.saturating_sub(1) / 2
}

/// Unit vector along `d`, else along `fallback`, else `last`: the push direction when
/// centres coincide.
fn normal(d: DVec2, fallback: DVec2, last: DVec2) -> DVec2 {
    d.try_normalize()
        .or_else(|| fallback.try_normalize())
        .unwrap_or(last)
}

/// Moves robots i and j apart to `min_dist` if closer: each half way if both are movable, the
/// movable one all the way otherwise. Whether either moved.
fn separate(
    pos: &mut [DVec2],
    prev: &[DVec2],
    movable: &[bool],
    i: usize,
    j: usize,
    min_dist: f64,
) -> bool {
    let (a, b) = (pos[i], pos[j]);
    if (b - a).length_squared() >= (min_dist - SLOP_M).powi(2) {
        return false;
    }
    let n = normal(b - a, prev[j] - prev[i], DVec2::X);
    match (movable[i], movable[j]) {
        (true, true) => {
            let mid = (a + b) / 2.0;
            pos[i] = mid - n * (min_dist / 2.0);
            pos[j] = mid + n * (min_dist / 2.0);
        }
        (true, false) => pos[i] = b - n * min_dist,
        (false, true) => pos[j] = a + n * min_dist,
        (false, false) => return false,
    }
    true
}

/// Whether robot i overlaps an obstacle or another robot by more than `OVERLAP_TOL_M`.
fn overlaps_any(pos: &[DVec2], i: usize, radius_m: f64, obstacles: &Obstacles) -> bool {
    let p = pos[i];
    obstacles.distance(p) < radius_m - OVERLAP_TOL_M
        || pos
            .iter()
            .enumerate()
            .any(|(j, q)| j != i && p.distance(*q) < 2.0 * radius_m - OVERLAP_TOL_M)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::geometry::Circle;

    const R: f64 = 0.06;

    fn floor() -> Obstacles {
        let s = Segment {
            a: DVec2::new(-1.0, 0.0),
            b: DVec2::new(1.0, 0.0),
        };
        Obstacles {
            segments: vec![s],
            circles: vec![],
        }
    }

    fn near(a: Option<DVec2>, b: DVec2) -> bool {
        a.is_some_and(|a| a.distance(b) < 1e-15)
    }

    #[test]
    fn pushes_out_of_a_wall_along_its_normal() {
        let p = push_out_of_obstacles(DVec2::new(0.2, 0.05), DVec2::new(0.2, 0.07), R, &floor());
        assert!(near(p, DVec2::new(0.2, R)), "{p:?}");
        // From below, it goes back down.
        let p = push_out_of_obstacles(DVec2::new(0.2, -0.01), DVec2::new(0.2, -0.1), R, &floor());
        assert!(near(p, DVec2::new(0.2, -R)), "{p:?}");
        // Centre on the wall: off its face, to the side it came from.
        let p = push_out_of_obstacles(DVec2::new(0.2, 0.0), DVec2::new(0.1, -0.07), R, &floor());
        assert!(near(p, DVec2::new(0.2, -R)), "{p:?}");
        // Past the end: radially from the end point.
        let p = push_out_of_obstacles(DVec2::new(1.03, 0.04), DVec2::new(1.1, 0.1), R, &floor());
        assert!(near(p, DVec2::new(1.036, 0.048)), "{p:?}");
        assert_eq!(
            push_out_of_obstacles(DVec2::new(0.2, R), DVec2::ZERO, R, &floor()),
            None
        );
    }

    #[test]
    fn pushes_out_of_a_pillar_radially() {
        let o = Obstacles {
            segments: vec![],
            circles: vec![Circle {
                center: DVec2::new(1.0, 1.0),
                radius_m: 0.1,
            }],
        };
        let p = push_out_of_obstacles(DVec2::new(1.0, 1.1), DVec2::new(1.0, 1.2), R, &o).unwrap();
        assert!((p - DVec2::new(1.0, 1.16)).length() < 1e-15);
    }

    #[test]
    fn squeezed_robot_is_put_back() {
        // A robot driven into a gap narrower than itself, between a stopped robot and a wall:
        // the projections never settle, so it goes back to where it was.
        let stopped = DVec2::new(0.0, 0.15);
        let prev = [stopped, DVec2::new(0.3, R)];
        let mut pos = [stopped, DVec2::new(0.0, R)];
        let movable = [false, true];
        let r = resolve(
            Bodies {
                pos: &mut pos,
                prev: &prev,
                movable: &movable,
            },
            R,
            &floor(),
        );
        assert_eq!(
            r,
            Resolution {
                passes: MAX_PASSES,
                reverted: 1
            }
        );
        assert_eq!(pos, prev);
    }

    #[test]
    fn pushed_robot_slides_along_a_wall() {
        // Pushed diagonally into the floor by another robot: both settle, nothing is put back.
        let prev = [DVec2::new(0.0, 0.2), DVec2::new(0.1, R)];
        let mut pos = [DVec2::new(0.05, 0.13), DVec2::new(0.1, R)];
        let r = resolve(
            Bodies {
                pos: &mut pos,
                prev: &prev,
                movable: &[true, true],
            },
            R,
            &floor(),
        );
        assert_eq!(r.reverted, 0, "{r:?}");
        assert!(pos[0].distance(pos[1]) >= 2.0 * R - OVERLAP_TOL_M);
        assert!(pos[1].y >= R - OVERLAP_TOL_M && pos[1].x > 0.1, "{pos:?}");
    }

    #[test]
    fn stopped_robot_is_never_pushed() {
        // Even out of a wall it already overlaps: only movable robots are pushed.
        let prev = [DVec2::new(0.0, 0.03), DVec2::new(0.2, 0.2)];
        let mut pos = [prev[0], DVec2::new(0.05, 0.1)];
        resolve(
            Bodies {
                pos: &mut pos,
                prev: &prev,
                movable: &[false, true],
            },
            R,
            &floor(),
        );
        assert_eq!(pos[0], prev[0]);
        assert!(pos[1].distance(pos[0]) >= 2.0 * R - OVERLAP_TOL_M);
    }

    #[test]
    fn pair_indices_are_dense_and_stable() {
        let mut seen = vec![false; pair_count(6)];
        for j in 1..6 {
            for i in 0..j {
                assert_eq!(pair_index(i, j), pair_index(j, i));
                assert!(!seen[pair_index(i, j)]);
                seen[pair_index(i, j)] = true;
            }
        }
        assert!(seen.iter().all(|s| *s));
        assert_eq!(pair_count(0), 0);
        assert_eq!(pair_count(1), 0);
    }
}
