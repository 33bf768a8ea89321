//! Checks that a parsed scenario makes sense, naming the first key that does not.

use super::{Scenario, ScenarioError};
use crate::{MAX_BEAMS, MAX_ROBOTS};
use glam::DVec2;

type R = Result<(), ScenarioError>;

fn finite(key: &str, v: f64) -> R {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("{v} is not allowed: must be a finite number"),
        ))
    }
}

fn positive(key: &str, v: f64, unit: &str) -> R {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("{v} is not allowed: must be a positive number of {unit}"),
        ))
    }
}

fn non_negative(key: &str, v: f64, unit: &str) -> R {
    finite(key, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("{v} is not allowed: must be zero or a positive number of {unit}"),
        ))
    }
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> R {
    finite(key, v)?;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("{v} is not allowed: must be {what}"),
        ))
    }
}

/// Farthest a coordinate may be from the origin, m.
pub const MAX_COORDINATE_M: f64 = 1e4;
/// Most steps a run may have.
pub const MAX_STEPS: f64 = 1e7;

fn coordinate(key: &str, v: f64) -> R {
    finite(key, v)?;
    if v.abs() <= MAX_COORDINATE_M {
        Ok(())
    } else {
        Err(ScenarioError::new(
            key,
            format!("{v} is not allowed: must be within ±{MAX_COORDINATE_M} m"),
        ))
    }
}

fn point(key: &str, p: [f64; 2]) -> R {
    coordinate(&format!("{key}.0"), p[0])?;
    coordinate(&format!("{key}.1"), p[1])
}

fn points(key: &str, pts: &[[f64; 2]], min: usize) -> R {
    if pts.len() < min {
        return Err(ScenarioError::new(
            key,
            format!("has {} points; at least {min} are needed", pts.len()),
        ));
    }
    for (i, p) in pts.iter().enumerate() {
        for (j, c) in p.iter().enumerate() {
            coordinate(&format!("{key}.{i}.{j}"), *c)?;
        }
    }
    Ok(())
}

/// Checks every key; the first problem found is returned.
pub fn validate(s: &Scenario) -> R {
    if s.name.trim().is_empty() {
        return Err(ScenarioError::new("name", "must not be empty"));
    }
    in_range(
        "dt_s",
        s.dt_s,
        1e-4,
        0.5,
        "a control period between 0.0001 and 0.5 s",
    )?;
    positive("duration_s", s.duration_s, "seconds")?;
    if s.duration_s / s.dt_s > MAX_STEPS {
        return Err(ScenarioError::new(
            "duration_s",
            format!(
                "{} is not allowed: at most {MAX_STEPS} steps of dt_s",
                s.duration_s
            ),
        ));
    }
    in_range(
        "step_deadline_s",
        s.step_deadline_s,
        1e-3,
        3600.0,
        "between 0.001 and 3600 s",
    )?;

    positive("robot.diameter_m", s.robot.diameter_m, "metres")?;
    positive("robot.wheel_base_m", s.robot.wheel_base_m, "metres")?;
    positive(
        "robot.max_wheel_speed_mps",
        s.robot.max_wheel_speed_mps,
        "m/s",
    )?;

    if s.laser.beams == 0 || s.laser.beams > MAX_BEAMS {
        return Err(ScenarioError::new(
            "laser.beams",
            format!(
                "{} is not allowed: must be between 1 and {MAX_BEAMS}",
                s.laser.beams
            ),
        ));
    }
    positive("laser.range_max_m", s.laser.range_max_m, "metres")?;
    non_negative("laser.range_noise_sd_m", s.laser.range_noise_sd_m, "metres")?;

    positive("tracker.rate_hz", s.tracker.rate_hz, "frames per second")?;
    non_negative(
        "tracker.position_noise_sd_m",
        s.tracker.position_noise_sd_m,
        "metres",
    )?;
    non_negative(
        "tracker.yaw_noise_sd_rad",
        s.tracker.yaw_noise_sd_rad,
        "radians",
    )?;
    in_range(
        "tracker.dropout_probability",
        s.tracker.dropout_probability,
        0.0,
        0.99,
        "a probability from 0 to 0.99",
    )?;
    non_negative("tracker.latency_s", s.tracker.latency_s, "seconds")?;

    let f = &s.formation;
    if f.shapes.is_empty() {
        return Err(ScenarioError::new(
            "formation.shapes",
            "must name at least one of line, equilateral, right",
        ));
    }
    if !f.shapes.contains(&f.shape) {
        return Err(ScenarioError::new(
            "formation.shape",
            format!(
                "`{}` is not in formation.shapes; add it there or pick one of those",
                f.shape.name()
            ),
        ));
    }
    positive("formation.speed_mps", f.speed_mps, "m/s")?;
    if f.speed_mps > s.robot.max_wheel_speed_mps {
        return Err(ScenarioError::new(
            "formation.speed_mps",
            format!(
                "{} is not allowed: must not exceed robot.max_wheel_speed_mps ({})",
                f.speed_mps, s.robot.max_wheel_speed_mps
            ),
        ));
    }
    point("formation.destination", f.destination)?;

    validate_params(s)?;

    points("leader.waypoints", &s.leader.waypoints, 1)?;

    if s.robots.is_empty() {
        return Err(ScenarioError::new(
            "robots",
            "no robots: add at least one [[robots]] with pose = [x, y, yaw]",
        ));
    }
    if s.capacity() > MAX_ROBOTS {
        return Err(ScenarioError::new(
            "robots",
            format!(
                "{} robots (with spawns) is more than the {MAX_ROBOTS} allowed",
                s.capacity()
            ),
        ));
    }
    for (i, r) in s.robots.iter().enumerate() {
        for (j, c) in r.pose.iter().enumerate() {
            coordinate(&format!("robots.{i}.pose.{j}"), *c)?;
        }
    }

    for (i, o) in s.obstacles.iter().enumerate() {
        validate_obstacle(&format!("obstacles.{i}"), o)?;
    }

    let obstacles = s.obstacles();
    let d = s.robot.diameter_m;
    for (i, r) in s.robots.iter().enumerate() {
        let p = DVec2::new(r.pose[0], r.pose[1]);
        for (j, q) in s.robots[..i].iter().enumerate() {
            let gap = p.distance(DVec2::new(q.pose[0], q.pose[1]));
            if gap < d {
                return Err(ScenarioError::new(
                    format!("robots.{i}.pose"),
                    format!("overlaps robot {j}: centres {gap:.3} m apart, less than robot.diameter_m ({d})"),
                ));
            }
        }
        let clear = obstacles.distance(p);
        if clear < d / 2.0 {
            return Err(ScenarioError::new(
                format!("robots.{i}.pose"),
                format!("overlaps an obstacle: centre {clear:.3} m from it, less than the robot's radius ({})", d / 2.0),
            ));
        }
    }

    for (i, e) in s.events.iter().enumerate() {
        let key = format!("events.{i}");
        non_negative(&format!("{key}.at_s"), e.at_s, "seconds")?;
        match (e.kill, e.spawn) {
            (Some(k), None) => {
                if k >= s.capacity() {
                    return Err(ScenarioError::new(format!("{key}.kill"), format!("robot {k} does not exist: robots are 0 to {}", s.capacity() - 1)));
                }
            }
            (None, Some(p)) => {
                for (j, c) in p.iter().enumerate() {
                    coordinate(&format!("{key}.spawn.{j}"), *c)?;
                }
            }
            _ => return Err(ScenarioError::new(key, "an event takes exactly one of `kill = ROBOT` or `spawn = [x, y, yaw]`, with `at_s`")),
        }
    }
    Ok(())
}

fn validate_params(s: &Scenario) -> R {
    let p = &s.params;
    for (name, v) in p.fields() {
        non_negative(&format!("params.{name}"), v, "its unit")?;
    }
    for (name, v) in [
        ("spacing_m", p.spacing_m),
        ("k_v_mps", p.k_v_mps),
        ("k_v_e0_m", p.k_v_e0_m),
        ("k_omega", p.k_omega),
        ("r_dzone_m", p.r_dzone_m),
        ("r_avoid_m", p.r_avoid_m),
        ("k_rise", p.k_rise),
        ("k_morph", p.k_morph),
        ("t_trap_s", p.t_trap_s),
        ("k_scale_step_s", p.k_scale_step_s),
    ] {
        positive(&format!("params.{name}"), v, "its unit")?;
    }
    if p.spacing_m < s.robot.diameter_m {
        return Err(ScenarioError::new(
            "params.spacing_m",
            format!(
                "{} is not allowed: must be at least robot.diameter_m ({})",
                p.spacing_m, s.robot.diameter_m
            ),
        ));
    }
    in_range(
        "params.rejoin_min_speed",
        p.rejoin_min_speed,
        0.0,
        1.0,
        "a fraction of the formation's speed in [0, 1]",
    )?;
    in_range(
        "params.k_scale",
        p.k_scale,
        0.5,
        1.0,
        "a per-step factor in [0.5, 1]",
    )?;
    in_range(
        "params.k_scale_min",
        p.k_scale_min,
        0.05,
        1.0,
        "a fraction in [0.05, 1]",
    )?;
    in_range(
        "params.theta_side_rad",
        p.theta_side_rad,
        0.0,
        core::f64::consts::FRAC_PI_2,
        "an angle in [0, pi/2] rad",
    )?;
    if p.omega_min > p.omega_max {
        return Err(ScenarioError::new(
            "params.omega_min",
            format!(
                "{} is not allowed: must not exceed params.omega_max ({})",
                p.omega_min, p.omega_max
            ),
        ));
    }
    if !(p.r_stop_m <= p.r_wf_m && p.r_wf_m <= p.r_avoid_m) {
        return Err(ScenarioError::new(
            "params.r_wf_m",
            "zones must nest: r_stop_m <= r_wf_m <= r_avoid_m",
        ));
    }
    Ok(())
}

fn validate_obstacle(key: &str, o: &super::ObstacleSpec) -> R {
    let kinds = [
        o.polyline.is_some(),
        o.polygon.is_some(),
        o.funnel.is_some(),
        o.circle.is_some(),
    ];
    if kinds.iter().filter(|&&k| k).count() != 1 {
        return Err(ScenarioError::new(
            key,
            "an obstacle takes exactly one of polyline, polygon, funnel, circle",
        ));
    }
    if let Some(pts) = &o.polyline {
        points(&format!("{key}.polyline"), pts, 2)?;
    }
    if let Some(pts) = &o.polygon {
        points(&format!("{key}.polygon"), pts, 3)?;
    }
    if let Some(f) = &o.funnel {
        let k = |n: &str| format!("{key}.funnel.{n}");
        coordinate(&k("throat_x_m"), f.throat_x_m)?;
        coordinate(&k("center_y_m"), f.center_y_m)?;
        positive(&k("path_width_m"), f.path_width_m, "metres")?;
        positive(&k("mouth_width_m"), f.mouth_width_m, "metres")?;
        positive(&k("taper_m"), f.taper_m, "metres")?;
        non_negative(&k("throat_m"), f.throat_m, "metres")?;
        for (n, v) in [
            ("mouth_width_m", f.mouth_width_m),
            ("taper_m", f.taper_m),
            ("throat_m", f.throat_m),
        ] {
            coordinate(&k(n), v)?;
        }
        if f.path_width_m > f.mouth_width_m {
            return Err(ScenarioError::new(
                k("path_width_m"),
                format!(
                    "{} is not allowed: must not exceed mouth_width_m ({})",
                    f.path_width_m, f.mouth_width_m
                ),
            ));
        }
    }
    if let Some(c) = &o.circle {
        point(&format!("{key}.circle.center"), c.center)?;
        positive(&format!("{key}.circle.radius_m"), c.radius_m, "metres")?;
        coordinate(&format!("{key}.circle.radius_m"), c.radius_m)?;
    }
    Ok(())
}
