use super::*;
use crate::contacts::OVERLAP_TOL_M;
use core::f64::consts::{FRAC_PI_4, PI};
use proptest::prelude::*;
use shared_types::geometry::{Circle, Segment};

const R: f64 = 0.06;

fn wall(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
    Segment {
        a: DVec2::new(ax, ay),
        b: DVec2::new(bx, by),
    }
}

fn walls(segments: Vec<Segment>) -> Obstacles {
    Obstacles {
        segments,
        circles: vec![],
    }
}

/// Every invariant the contacts promise, as a message if broken.
fn overlap(w: &World) -> Option<String> {
    for (i, a) in w.robots.iter().enumerate() {
        let d = w.obstacles.distance(a.pose.p());
        if d < R - OVERLAP_TOL_M {
            return Some(format!("step {}: robot {i} {d} m from an obstacle", w.step));
        }
        for (j, b) in w.robots.iter().enumerate().skip(i + 1) {
            let d = a.pose.p().distance(b.pose.p());
            if d < 2.0 * R - OVERLAP_TOL_M {
                return Some(format!("step {}: robots {i} and {j} {d} m apart", w.step));
            }
        }
    }
    None
}

#[test]
fn robot_driven_into_a_wall_stops_at_its_radius_and_counts_once() {
    let mut w = World::new(&[Pose::default()], walls(vec![wall(0.5, -1.0, 0.5, 1.0)]));
    let p = WorldParams::default();
    let mut began = 0;
    for _ in 0..500 {
        step(&mut w, &p, &[(0.2, 0.0)]);
        began += usize::from(w.robots[0].new_contact != CONTACT_NONE);
        assert!(overlap(&w).is_none());
    }
    let r = w.robots[0];
    assert!((r.pose.x - (0.5 - R)).abs() < 1e-12, "{}", r.pose.x);
    assert_eq!(r.pose.y, 0.0);
    assert_eq!((w.contacts_total, began), (1, 1));
    assert_eq!(r.contact, CONTACT_OBSTACLE);
    assert!(
        r.v_mps.abs() < 1e-9,
        "pressing, it does not move: {}",
        r.v_mps
    );
    assert_eq!(w.step, 500);
    assert!((w.t_s(p.dt_s) - 10.0).abs() < 1e-12);
}

#[test]
fn robot_driven_slantwise_slides_along_the_wall() {
    let mut w = World::new(
        &[Pose::new(0.0, 0.0, FRAC_PI_4)],
        walls(vec![wall(-1.0, 0.3, 3.0, 0.3)]),
    );
    let p = WorldParams::default();
    for _ in 0..300 {
        step(&mut w, &p, &[(0.2, 0.0)]);
        assert!(overlap(&w).is_none());
    }
    let r = w.robots[0];
    assert!((r.pose.y - (0.3 - R)).abs() < 1e-12, "{}", r.pose.y);
    assert!(r.pose.x > 0.5, "it slid along: {}", r.pose.x);
    // Only the part of the speed along the wall is driven.
    assert!(
        (r.v_mps - 0.2 * FRAC_PI_4.cos().powi(2)).abs() < 1e-9,
        "{}",
        r.v_mps
    );
    assert_eq!(w.contacts_total, 1);
}

#[test]
fn head_on_robots_never_overlap_and_count_one_contact() {
    let poses = [Pose::new(-0.3, 0.0, 0.0), Pose::new(0.3, 0.0, PI)];
    let mut w = World::new(&poses, Obstacles::default());
    let p = WorldParams::default();
    let mut began = [0; 2];
    for _ in 0..300 {
        step(&mut w, &p, &[(0.2, 0.0), (0.2, 0.0)]);
        assert_eq!(overlap(&w), None);
        for (b, r) in began.iter_mut().zip(&w.robots) {
            *b += usize::from(r.new_contact == CONTACT_ROBOT);
        }
    }
    let (a, b) = (w.robots[0].pose.p(), w.robots[1].pose.p());
    assert!((a.distance(b) - 2.0 * R).abs() < 1e-12);
    assert!(
        (a.x + R).abs() < 1e-12 && (b.x - R).abs() < 1e-12,
        "pushed equally: {a} {b}"
    );
    assert_eq!(w.contacts_total, 1);
    assert_eq!(began, [1, 1]);
    assert!(w.robots.iter().all(|r| r.contact == CONTACT_ROBOT));
}

#[test]
fn driving_parallel_to_a_wall_1_cm_away_counts_nothing() {
    let y = R + 0.01;
    let mut w = World::new(
        &[Pose::new(0.0, y, 0.0)],
        walls(vec![wall(-1.0, 0.0, 3.0, 0.0)]),
    );
    let p = WorldParams::default();
    for _ in 0..400 {
        step(&mut w, &p, &[(0.25, 0.0)]);
        assert_eq!(w.robots[0].contact, CONTACT_NONE);
    }
    assert_eq!(w.contacts_total, 0);
    assert_eq!(w.robots[0].pose.y, y);
    assert!((w.robots[0].pose.x - 2.0).abs() < 1e-9);
}

#[test]
fn stopped_robot_is_not_moved_when_pushed() {
    let poses = [Pose::new(0.0, 0.0, 0.0), Pose::new(0.3, 0.01, 1.0)];
    let mut w = World::new(&poses, Obstacles::default());
    w.stop_robot(1);
    let p = WorldParams::default();
    for _ in 0..300 {
        // The stopped robot's own command is ignored.
        step(&mut w, &p, &[(0.25, 0.0), (0.25, 3.0)]);
        assert_eq!(overlap(&w), None);
        assert_eq!(w.robots[1].pose, poses[1]);
        assert_eq!((w.robots[1].v_mps, w.robots[1].omega_radps), (0.0, 0.0));
    }
    assert_eq!(w.robots[1].slot, SLOT_STOPPED);
    assert_eq!(w.contacts_total, 1);
    // It slid off sideways round the stopped robot, the way a disc would.
    assert!(w.robots[0].pose.x > 0.3, "{:?}", w.robots[0].pose);
}

#[test]
fn free_robot_reports_its_limited_command() {
    let mut w = World::new(&[Pose::new(1.0, 1.0, 3.0)], Obstacles::default());
    let p = WorldParams::default();
    step(&mut w, &p, &[(0.1, 1.0)]);
    let r = w.robots[0];
    assert!(
        (r.v_mps - 0.1).abs() < 1e-12 && (r.omega_radps - 1.0).abs() < 1e-12,
        "{r:?}"
    );
    assert!((r.pose.yaw - wrap_angle(3.02)).abs() < 1e-12);
    step(&mut w, &p, &[(1.0, 0.0)]);
    assert!((w.robots[0].v_mps - 0.25).abs() < 1e-12);
    // Missing and non-finite commands are (0, 0).
    let before = w.robots[0].pose;
    step(&mut w, &p, &[]);
    step(&mut w, &p, &[(f64::NAN, 0.0)]);
    assert_eq!(w.robots[0].pose, before);
    assert_eq!(w.robots[0].v_mps, 0.0);
}

#[test]
fn each_new_touch_counts_again() {
    let mut w = World::new(&[Pose::default()], walls(vec![wall(0.2, -1.0, 0.2, 1.0)]));
    let p = WorldParams::default();
    for v in [0.2, -0.2, 0.2] {
        for _ in 0..100 {
            step(&mut w, &p, &[(v, 0.0)]);
        }
    }
    assert_eq!(w.contacts_total, 2);
}

#[test]
fn added_robot_takes_part() {
    let mut w = World::new(&[Pose::new(0.0, 0.0, 0.0)], Obstacles::default());
    assert_eq!(w.add_robot(Pose::new(0.5, 0.0, 3.0 * PI)), 1);
    assert_eq!(w.robots[1].pose.yaw, wrap_angle(3.0 * PI));
    assert_eq!(w.poses().len(), 2);
    assert_eq!(w.present(), &[true, true]);
    let p = WorldParams::default();
    for _ in 0..200 {
        step(&mut w, &p, &[(0.2, 0.0), (0.2, 0.0)]);
        assert_eq!(overlap(&w), None);
    }
    assert_eq!(w.contacts_total, 1);
    // Its scan sees the other robot ahead, 2R centre to centre: R to its surface.
    let mut scan = [0.0f32; 360];
    w.cast_scan(1, &p, &LaserParams::default(), &mut scan);
    assert!((scan[180] - R as f32).abs() < 1e-5, "{}", scan[180]);
}

#[test]
fn crowd_squeezed_together_never_overlaps() {
    // Eight robots in a small box all drive at its centre: chains of contacts, the worst case.
    let b = 0.35;
    let o = Obstacles {
        segments: vec![
            wall(-b, -b, b, -b),
            wall(b, -b, b, b),
            wall(b, b, -b, b),
            wall(-b, b, -b, -b),
        ],
        circles: vec![Circle {
            center: DVec2::new(0.1, 0.05),
            radius_m: 0.03,
        }],
    };
    let poses: Vec<Pose> = (0..8)
        .map(|k| {
            let a = k as f64 * PI / 4.0;
            Pose::new(0.25 * a.cos(), 0.25 * a.sin(), wrap_angle(a + PI))
        })
        .collect();
    let mut w = World::new(&poses, o);
    let p = WorldParams::default();
    let mut cmds = [(0.0, 0.0); 8];
    for _ in 0..600 {
        for (c, r) in cmds.iter_mut().zip(&w.robots) {
            // Steer at the centre.
            let to = -r.pose.p();
            let err = wrap_angle(to.y.atan2(to.x) - r.pose.yaw);
            *c = (0.25, 4.0 * err);
        }
        step(&mut w, &p, &cmds);
        assert_eq!(overlap(&w), None);
    }
    assert!(w.contacts_total >= 8, "{}", w.contacts_total);
}

fn arb_jitter() -> impl Strategy<Value = (f64, f64, f64)> {
    (-0.05..0.05f64, -0.05..0.05f64, -PI..PI)
}

fn arb_cmds() -> impl Strategy<Value = Vec<[(f64, f64); 5]>> {
    let cmd = (-0.5..0.5f64, -8.0..8.0f64);
    prop::collection::vec(prop::array::uniform5(cmd), 8)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the robots are told, nothing ever overlaps.
    #[test]
    fn nothing_ever_overlaps(
        jitter in prop::array::uniform5(arb_jitter()),
        chunks in arb_cmds(),
        stop in prop::option::of((0usize..5, 0usize..8)),
    ) {
        // A box with a corner cut off and a pillar in another corner.
        let o = Obstacles {
            segments: vec![
                wall(-0.5, -0.4, 0.5, -0.4),
                wall(0.5, -0.4, 0.5, 0.4),
                wall(0.5, 0.4, -0.5, 0.4),
                wall(-0.5, 0.4, -0.5, -0.4),
                wall(0.2, -0.4, 0.5, -0.1),
            ],
            circles: vec![Circle { center: DVec2::new(-0.5, 0.4), radius_m: 0.1 }],
        };
        let slots = [(-0.3, -0.2), (0.0, -0.2), (-0.3, 0.15), (0.0, 0.15), (0.3, 0.15)];
        let poses: Vec<Pose> = slots
            .iter()
            .zip(&jitter)
            .map(|((x, y), (dx, dy, yaw))| Pose::new(x + dx, y + dy, *yaw))
            .collect();
        let mut w = World::new(&poses, o);
        prop_assert_eq!(overlap(&w), None);
        let p = WorldParams::default();
        for (k, cmds) in chunks.iter().enumerate() {
            if let Some((i, _)) = stop.filter(|(_, at)| *at == k) {
                w.stop_robot(i);
            }
            for _ in 0..25 {
                step(&mut w, &p, cmds);
                prop_assert_eq!(overlap(&w), None);
            }
        }
    }
}
