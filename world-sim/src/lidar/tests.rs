use super::*;
use core::f64::consts::FRAC_1_SQRT_2;
use proptest::prelude::*;
use shared_types::geometry::{Circle, Segment as Wall};
use shared_types::noise::{stream, Source};

const R: f64 = 0.06;
const TOL: f32 = 1e-5;
// 360 beams: 0 looks back, 90 right, 180 forward, 270 left.
const RIGHT: usize = 90;
const FORWARD: usize = 180;
const LEFT: usize = 270;

fn wall(ax: f64, ay: f64, bx: f64, by: f64) -> Wall {
    Wall {
        a: DVec2::new(ax, ay),
        b: DVec2::new(bx, by),
    }
}

fn walls(segments: Vec<Wall>) -> Obstacles {
    Obstacles {
        segments,
        circles: vec![],
    }
}

fn scan(me: usize, poses: &[Pose], present: &[bool], obstacles: &Obstacles) -> Vec<f32> {
    let laser = LaserParams::default();
    let mut out = vec![0.0; laser.beams];
    cast_scan(me, poses, present, R, obstacles, &laser, &mut out);
    out
}

fn close(got: f32, want: f64) -> bool {
    (got - want as f32).abs() < TOL
}

#[test]
fn beam_angles_follow_laser_scan_layout() {
    assert_eq!(beam_angle(0, 360), -PI);
    assert!((beam_angle(RIGHT, 360) + PI / 2.0).abs() < 1e-12);
    assert!(beam_angle(FORWARD, 360).abs() < 1e-12);
    assert!((beam_angle(LEFT, 360) - PI / 2.0).abs() < 1e-12);
    assert!((beam_angle(359, 360) - (PI - TAU / 360.0)).abs() < 1e-12);
}

#[test]
fn wall_ahead_reads_its_distance() {
    let o = walls(vec![wall(0.5, -2.0, 0.5, 2.0)]);
    let s = scan(0, &[Pose::default()], &[true], &o);
    assert!(close(s[FORWARD], 0.5), "{}", s[FORWARD]);
    // 45 deg to the left: the hypotenuse.
    assert!(
        close(s[FORWARD + 45], 0.5 / FRAC_1_SQRT_2),
        "{}",
        s[FORWARD + 45]
    );
    assert!(close(s[FORWARD - 45], 0.5 / FRAC_1_SQRT_2));
    // Nothing behind; beyond 60 deg off the wall is farther than 1 m.
    assert_eq!(s[0], f32::INFINITY);
    assert!(s[FORWARD + 59].is_finite());
    assert_eq!(s[FORWARD + 61], f32::INFINITY);
    assert_eq!(s[LEFT], f32::INFINITY);
}

#[test]
fn wall_on_the_left_reads_at_90_deg() {
    let o = walls(vec![wall(-1.0, 0.3, 1.0, 0.3)]);
    let s = scan(0, &[Pose::default()], &[true], &o);
    assert!(close(s[LEFT], 0.3), "{}", s[LEFT]);
    assert_eq!(s[RIGHT], f32::INFINITY);
}

#[test]
fn circle_reads_distance_to_its_surface() {
    let o = Obstacles {
        segments: vec![],
        circles: vec![Circle {
            center: DVec2::new(0.0, -0.7),
            radius_m: 0.2,
        }],
    };
    let s = scan(0, &[Pose::default()], &[true], &o);
    assert!(close(s[RIGHT], 0.5), "{}", s[RIGHT]);
    // It subtends asin(0.2 / 0.7) = 16.6 deg either side: 16 beams each way hit, 18 do not.
    assert!(s[RIGHT + 16].is_finite() && s[RIGHT - 16].is_finite());
    assert_eq!(s[RIGHT + 18], f32::INFINITY);
    assert_eq!(s[RIGHT - 18], f32::INFINITY);
}

#[test]
fn robot_occludes_the_wall_behind_it() {
    let o = walls(vec![wall(0.8, -1.0, 0.8, 1.0)]);
    let poses = [Pose::default(), Pose::new(0.3, 0.0, PI / 2.0)];
    let s = scan(0, &poses, &[true, true], &o);
    assert!(close(s[FORWARD], 0.3 - R), "{}", s[FORWARD]);
    // The other robot, facing +y, sees me on its left.
    let s1 = scan(1, &poses, &[true, true], &o);
    assert!(close(s1[LEFT], 0.3 - R), "{}", s1[LEFT]);
    // An absent robot is not there.
    let s = scan(0, &poses, &[true, false], &o);
    assert!(close(s[FORWARD], 0.8), "{}", s[FORWARD]);
}

#[test]
fn own_body_is_not_seen() {
    let s = scan(
        0,
        &[Pose::new(3.0, 1.0, 0.4)],
        &[true],
        &Obstacles::default(),
    );
    assert!(s.iter().all(|r| *r == f32::INFINITY));
}

#[test]
fn out_of_range_reads_inf() {
    let o = walls(vec![wall(1.01, -1.0, 1.01, 1.0)]);
    let s = scan(0, &[Pose::default()], &[true], &o);
    assert!(s.iter().all(|r| *r == f32::INFINITY));
    let o = walls(vec![wall(0.99, -1.0, 0.99, 1.0)]);
    let s = scan(0, &[Pose::default()], &[true], &o);
    assert!(close(s[FORWARD], 0.99));
}

#[test]
fn rotated_robot_sees_ahead_of_itself() {
    // Facing +y, the wall at y = 2.4 is ahead; its right (world +x) is clear.
    let o = walls(vec![wall(0.0, 2.4, 2.0, 2.4)]);
    let s = scan(0, &[Pose::new(1.0, 2.0, PI / 2.0)], &[true], &o);
    assert!(close(s[FORWARD], 0.4), "{}", s[FORWARD]);
    assert_eq!(s[RIGHT], f32::INFINITY);
    assert_eq!(s[0], f32::INFINITY);
}

#[test]
fn precise_far_from_the_origin() {
    let o = walls(vec![wall(1000.5, -1.0, 1000.5, 1.0)]);
    let s = scan(0, &[Pose::new(1000.0, 0.0, 0.0)], &[true], &o);
    assert!(close(s[FORWARD], 0.5), "{}", s[FORWARD]);
}

#[test]
fn odd_inputs_do_not_panic() {
    let o = walls(vec![wall(0.5, -1.0, 0.5, 1.0)]);
    let laser = LaserParams::default();
    let mut short = [0.0f32; 10];
    cast_scan(0, &[Pose::default()], &[], R, &o, &laser, &mut short);
    let mut out = [0.0f32; 360];
    cast_scan(5, &[Pose::default()], &[true], R, &o, &laser, &mut out);
    assert!(out.iter().all(|r| *r == f32::INFINITY));
}

#[test]
fn noise_has_the_right_statistics() {
    let n = 20_000;
    let (truth, sd) = (0.5f32, 0.002);
    let mut a = vec![truth; n];
    add_noise(&mut a, sd, 1.0, &mut stream(42, Source::Laser(3)));
    let mean = a.iter().map(|r| f64::from(*r)).sum::<f64>() / n as f64;
    let var = a
        .iter()
        .map(|r| (f64::from(*r) - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    let bound = 3.0 * sd / (n as f64).sqrt();
    assert!((mean - f64::from(truth)).abs() < bound, "mean {mean}");
    assert!((var.sqrt() / sd - 1.0).abs() < 0.03, "sd {}", var.sqrt());
    // Same seed, same noise; another stream, other noise.
    let mut b = vec![truth; n];
    add_noise(&mut b, sd, 1.0, &mut stream(42, Source::Laser(3)));
    assert_eq!(a, b);
    let mut c = vec![truth; n];
    add_noise(&mut c, sd, 1.0, &mut stream(42, Source::Laser(4)));
    assert_ne!(a, c);
}

#[test]
fn noise_keeps_inf_and_bounds() {
    let mut rng = stream(1, Source::Laser(0));
    let mut r = vec![f32::INFINITY, 0.0, 0.0005, 0.9999, 0.9999, 0.9999, 0.9999];
    for _ in 0..50 {
        let mut s = r.clone();
        add_noise(&mut s, 0.01, 1.0, &mut rng);
        assert_eq!(s[0], f32::INFINITY);
        assert!(s.iter().all(|x| *x >= 0.0));
        assert!(s.iter().all(|x| !x.is_finite() || f64::from(*x) <= 1.0));
    }
    // Pushed beyond range_max: some of the four near-max ranges go to inf over many draws.
    let mut went_inf = 0;
    for _ in 0..50 {
        r[3..].fill(0.9999);
        add_noise(&mut r, 0.01, 1.0, &mut rng);
        went_inf += r[3..].iter().filter(|x| x.is_infinite()).count();
    }
    assert!(went_inf > 50, "{went_inf}");
    // Zero sd is no noise; a bad sd is ignored.
    let mut s = vec![0.5f32; 4];
    add_noise(&mut s, 0.0, 1.0, &mut rng);
    add_noise(&mut s, -1.0, 1.0, &mut rng);
    add_noise(&mut s, f64::NAN, 1.0, &mut rng);
    assert_eq!(s, vec![0.5f32; 4]);
}

/// Every beam against every shape, no culling: what the windows of `cast_scan` must match.
fn brute_force(me: usize, poses: &[Pose], o: &Obstacles, laser: &LaserParams) -> Vec<f32> {
    let frame = ScanFrame::new(poses[me], laser);
    let max = laser.range_max_m as f32;
    let p = poses[me].p();
    let mut out = vec![f32::INFINITY; laser.beams];
    let mut keep = |i: usize, toi: Option<f32>| {
        if let Some(t) = toi.filter(|t| *t <= max && *t < out[i]) {
            out[i] = t;
        }
    };
    for i in 0..laser.beams {
        let ray = frame.ray(i);
        for s in &o.segments {
            let seg = Segment::new((s.a - p).as_vec2(), (s.b - p).as_vec2());
            keep(i, seg.cast_local_ray(&ray, max, true));
        }
        let discs = o.circles.iter().map(|c| (c.center, c.radius_m));
        let robots = poses
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != me)
            .map(|(_, q)| (q.p(), R));
        for (c, r) in discs.chain(robots) {
            let ray = ray.translate_by((p - c).as_vec2());
            keep(i, Ball::new(r as f32).cast_local_ray(&ray, max, true));
        }
    }
    out
}

fn arb_point() -> impl Strategy<Value = DVec2> {
    (-1.5..1.5f64, -1.5..1.5f64).prop_map(|(x, y)| DVec2::new(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Culling by range and by angular window never drops a return.
    #[test]
    fn windows_match_brute_force(
        segs in prop::collection::vec((arb_point(), arb_point()), 0..5),
        circles in prop::collection::vec((arb_point(), 0.01..0.4f64), 0..4),
        robots in prop::collection::vec((arb_point(), -PI..PI), 1..6),
        beams in 1usize..400,
    ) {
        let o = Obstacles {
            segments: segs.into_iter().map(|(a, b)| Wall { a, b }).collect(),
            circles: circles.into_iter().map(|(center, radius_m)| Circle { center, radius_m }).collect(),
        };
        let poses: Vec<Pose> = robots.iter().map(|(p, yaw)| Pose::new(p.x, p.y, *yaw)).collect();
        let present = vec![true; poses.len()];
        let laser = LaserParams { beams, ..LaserParams::default() };
        let mut out = vec![0.0; beams];
        cast_scan(0, &poses, &present, R, &o, &laser, &mut out);
        prop_assert_eq!(out, brute_force(0, &poses, &o, &laser));
    }
}

#[test]
fn beam_directions_by_rotation_match_their_angles() {
    for yaw in [0.0, 0.3, -2.9, 3.1, 100.0] {
        for beams in [1, 7, 360] {
            let laser = LaserParams {
                beams,
                ..LaserParams::default()
            };
            let frame = ScanFrame::new(Pose::new(1.0, -2.0, yaw), &laser);
            for i in 0..beams {
                let exact = DVec2::from_angle(yaw - PI + i as f64 * TAU / beams as f64);
                let got = frame.dirs[i].as_dvec2();
                assert!(
                    (got - exact).length() < 1e-6,
                    "yaw {yaw} beam {i}: {got} vs {exact}"
                );
            }
        }
    }
}
