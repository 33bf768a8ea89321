//! Nothing is tuned to the funnel: with the same defaults, courses of other shapes are
//! completed without collision by every starting shape.

use swarm_tests::run_report;

fn course(file: &str, seed: &str) {
    for shape in ["line", "equilateral", "right"] {
        let set = format!("formation.shape={shape}");
        let name = std::path::Path::new(file)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .to_string();
        let (r, _, _) = run_report(
            file,
            &format!("{name}-{shape}-{seed}"),
            &["--set", &set, "--seed", seed],
        );
        let what = format!("{file} {shape} seed {seed}");
        assert_eq!(r["completed"], true, "{what}: {r:#}");
        assert_eq!(r["collisions"], 0, "{what}: {r:#}");
        // The course must actually bring robots close to obstacles.
        let clearance = r["min_obstacle_clearance_m"].as_f64().unwrap();
        assert!(
            clearance < 0.2,
            "{what}: the robots never came near an obstacle ({clearance} m)"
        );
    }
}

#[test]
fn corridor_with_bends() {
    course("scenarios/corridor.toml", "2");
}

#[test]
fn pillars_to_pass_between() {
    course("scenarios/pillars.toml", "3");
}

#[test]
fn funnel_at_an_angle_with_uneven_walls() {
    course("scenarios/funnel-angled.toml", "4");
}

#[test]
fn trapped_follower_escapes_and_rejoins() {
    let (r, id, out) = run_report("scenarios/trap.toml", "trap", &["--trace"]);
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    let escapes: Vec<&serde_json::Value> = r["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "escape")
        .collect();
    assert!(
        escapes.iter().any(|e| e["robot"] == 2),
        "robot 2 never escaped: {r:#}"
    );
    // Rejoined: at the end robot 2 is back within 0.05 m of its FP (as its agent measures it).
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let last = trace
        .lines()
        .rev()
        .find(|l| l.split(',').nth(1) == Some("2"))
        .unwrap();
    let d_error: f64 = last.split(',').nth(13).unwrap().parse().unwrap();
    assert!(d_error < 0.05, "robot 2 ends {d_error} m from its FP");
    assert!(swarm_tests::leftovers(&id).is_empty());
}

/// An escape ends before it takes a follower out of its LLs' sight: in the funnel at 0.09 m/s
/// the equilateral's robot 1, moving to the back of the line, is trapped facing backwards in
/// the taper and escapes backwards (with a 10 s escape it drove 1.9 m from its LL and the
/// formation broke). Now no escaping follower gets beyond about 0.8 R_scan (1 m) of its
/// nearest LL, and the formation holds.
#[test]
fn an_escape_stops_short_of_losing_the_leaders() {
    let (r, _, out) = run_report(
        "scenarios/funnel.toml",
        "escape-leash",
        &[
            "--set",
            "formation.speed_mps=0.09",
            "--set",
            "formation.shape=equilateral",
            "--seed",
            "1",
            "--trace",
        ],
    );
    let escapes = r["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "escape" && e["robot"] == 1)
        .count();
    assert!(escapes >= 1, "robot 1 never escaped: {r:#}");
    assert_eq!(r["broken"], false, "{r:#}");
    assert_eq!(r["completed"], true, "{r:#}");
    // t_s,robot,x_m,y_m,yaw_rad,slot,fp,lls,shape,scale,mode,... (mode 3: escaping)
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let rows: Vec<Vec<&str>> = trace
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let at = |t: &str, robot: &str| -> (f64, f64) {
        let row = rows.iter().find(|x| x[0] == t && x[1] == robot).unwrap();
        (row[2].parse().unwrap(), row[3].parse().unwrap())
    };
    let mut escaping_steps = 0;
    for x in rows.iter().filter(|x| x[10] == "3" && !x[7].is_empty()) {
        escaping_steps += 1;
        let (px, py) = at(x[0], x[1]);
        let nearest = x[7]
            .split(' ')
            .map(|ll| {
                let (lx, ly) = at(x[0], ll);
                (lx - px).hypot(ly - py)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 0.9,
            "robot {} escaping at t = {} is {nearest:.3} m from its nearest LL",
            x[1],
            x[0]
        );
    }
    assert!(escaping_steps > 0);
}

/// The FL slows for a follower held up far behind: in the funnel at 0.13 m/s the
/// equilateral's follower moving to the back of the line is held up in the taper, and a
/// leader driving on at full speed left it out of sight (broken). Slowed while that follower's
/// FP lies more than 0.4 m ahead of it, the formation comes through whole.
#[test]
fn the_leader_slows_for_a_follower_held_up() {
    let (r, _, _) = run_report(
        "scenarios/funnel.toml",
        "keep-up",
        &[
            "--set",
            "formation.speed_mps=0.13",
            "--set",
            "formation.shape=equilateral",
            "--seed",
            "1",
        ],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["broken"], false, "{r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
}
