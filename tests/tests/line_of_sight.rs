//! An agent knows obstacles and robots only through its own scan, with line of sight: what is
//! hidden behind an obstacle is not seen. The scan is world-sim's real ray casting; the
//! perception is the agent's.

use glam::DVec2;
use robot_agent::perception::{objects, sightings, ScanView};
use shared_types::geometry::{Circle, Obstacles, Pose, Segment};
use world_sim::lidar::{cast_scan, LaserParams};

#[test]
fn an_obstacle_or_robot_behind_a_wall_is_not_seen() {
    // A wall 0.3 m ahead of robot 0; behind it a pillar and robot 1; to the left, in the open,
    // another pillar and robot 2.
    let obstacles = Obstacles {
        segments: vec![Segment {
            a: DVec2::new(0.3, -0.3),
            b: DVec2::new(0.3, 0.3),
        }],
        circles: vec![
            Circle {
                center: DVec2::new(0.6, 0.0),
                radius_m: 0.05,
            },
            Circle {
                center: DVec2::new(-0.1, 0.6),
                radius_m: 0.05,
            },
        ],
    };
    let poses = [
        Pose::new(0.0, 0.0, 0.0),
        Pose::new(0.55, 0.15, 0.0),
        Pose::new(-0.5, -0.2, 0.0),
    ];
    let laser = LaserParams {
        range_noise_sd_m: 0.0,
        ..LaserParams::default()
    };
    let mut ranges = vec![0.0f32; laser.beams];
    cast_scan(0, &poses, &[true; 3], 0.06, &obstacles, &laser, &mut ranges);
    let scan = ScanView {
        angle_min_rad: -core::f64::consts::PI,
        angle_increment_rad: core::f64::consts::TAU / laser.beams as f64,
        ranges_m: &ranges,
    };

    let markers: Vec<Option<Pose>> = poses.iter().copied().map(Some).collect();
    let seen = sightings(0, poses[0], &markers, &scan, 1.0, 0.06);
    let seen_ids: Vec<usize> = seen.iter().map(|s| s.robot).collect();
    assert_eq!(
        seen_ids,
        vec![2],
        "robot 1 is behind the wall, robot 2 in the open"
    );

    let objs = objects(&scan, &seen, 0.06, 1.0);
    // The wall (nearest point dead ahead, 0.24 m from the surface), the open pillar and robot 2.
    let wall = objs
        .iter()
        .find(|o| o.bearing_rad.abs() < 0.02)
        .expect("the wall is seen");
    assert!((wall.distance_m - 0.24).abs() < 0.01);
    let hidden_pillar_surface = 0.6 - 0.05 - 0.06;
    assert!(
        objs.iter()
            .all(|o| (o.distance_m - hidden_pillar_surface).abs() > 0.05
                || o.bearing_rad.abs() > 0.2),
        "the pillar behind the wall must not be seen: {objs:?}"
    );
    let open_pillar_bearing = DVec2::new(-0.1, 0.6).to_angle();
    assert!(
        objs.iter()
            .any(|o| !o.is_robot && (o.bearing_rad - open_pillar_bearing).abs() < 0.1),
        "the open pillar is seen: {objs:?}"
    );
    assert!(
        objs.iter().any(|o| o.is_robot),
        "robot 2 is seen as a robot: {objs:?}"
    );
    assert_eq!(objs.len(), 3, "{objs:?}");
}
