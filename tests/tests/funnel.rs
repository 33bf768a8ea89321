//! The paper's funnel (0.24 m path, 0.07 m/s), run as real processes: every starting shape
//! completes without collision, the triangles morph to a line for the throat and back after
//! it, and the starting shape is regenerated within 12 s. (`swarm sweep` runs the 30 seeds of
//! the paper; these are a few of them.)

use serde_json::Value;
use swarm_tests::{leftovers, run_report};

fn morphs(r: &Value) -> Vec<(String, String)> {
    r["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "morphed")
        .map(|e| {
            (
                e["from"].as_str().unwrap().to_string(),
                e["to"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn funnel(shape: &str, seed: &str) {
    let set = format!("formation.shape={shape}");
    let (r, id, _) = run_report(
        "scenarios/funnel.toml",
        &format!("funnel-{shape}-{seed}"),
        &["--set", &set, "--seed", seed],
    );
    let what = format!("funnel {shape} seed {seed}");
    assert_eq!(r["completed"], true, "{what}: {r:#}");
    assert_eq!(r["collisions"], 0, "{what}: {r:#}");
    assert_eq!(r["broken"], false, "{what}: a follower lost its LLs: {r:#}");
    let regen = r["regeneration_time_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: the shape never came back"));
    assert!(regen <= 12.0, "{what}: regeneration took {regen} s");
    let m = morphs(&r);
    if shape != "line" {
        let (to_line, back) = (
            m.iter().position(|(_, t)| t == "line"),
            m.iter().rposition(|(f, t)| f == "line" && t == shape),
        );
        assert!(
            to_line.is_some() && back.is_some() && to_line < back,
            "{what}: expected a morph to line and back: {m:?}"
        );
    } else {
        assert!(m.is_empty(), "{what}: a line has no reason to morph: {m:?}");
    }
    let kinds: Vec<&str> = r["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect();
    assert!(
        kinds.contains(&"scaled"),
        "{what}: the formation never scaled"
    );
    assert!(leftovers(&id).is_empty());
}

#[test]
fn equilateral_morphs_through_the_throat() {
    funnel("equilateral", "1");
    funnel("equilateral", "17");
}

#[test]
fn right_morphs_through_the_throat() {
    funnel("right", "2");
    funnel("right", "23");
}

#[test]
fn line_passes_the_throat() {
    funnel("line", "3");
    funnel("line", "29");
}
