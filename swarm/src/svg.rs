//! `trajectory.svg`: the obstacles, every robot's path, the formation at regular moments and
//! the events. World frame, x to the right, y up.

use crate::metrics::Metrics;
use glam::DVec2;
use shared_types::scenario::Scenario;
use std::fmt::Write;

const WIDTH_PX: f64 = 1200.0;
const MARGIN_M: f64 = 0.3;
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];

struct View {
    lo: DVec2,
    scale: f64,
    height_px: f64,
}

impl View {
    fn x(&self, p: DVec2) -> f64 {
        (p.x - self.lo.x) * self.scale
    }
    fn y(&self, p: DVec2) -> f64 {
        self.height_px - (p.y - self.lo.y) * self.scale
    }
    fn pt(&self, p: DVec2) -> String {
        format!("{:.1},{:.1}", self.x(p), self.y(p))
    }
}

/// The picture as SVG text.
pub fn trajectory_svg(s: &Scenario, m: &Metrics) -> String {
    let obstacles = s.obstacles();
    let robot_r = s.robot.radius_m();
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    let mut grow = |p: DVec2| {
        lo = lo.min(p);
        hi = hi.max(p);
    };
    m.traces.iter().flatten().for_each(|&p| grow(p));
    s.waypoints().into_iter().for_each(&mut grow);
    grow(s.destination());
    if let Some((a, b)) = obstacles.bounds() {
        grow(a);
        grow(b);
    }
    let lo = lo - DVec2::splat(MARGIN_M);
    let hi = hi + DVec2::splat(MARGIN_M);
    let span = (hi - lo).max(DVec2::splat(0.5));
    let scale = WIDTH_PX / span.x;
    let v = View {
        lo,
        scale,
        height_px: span.y * scale,
    };
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" viewBox="0 0 {:.0} {:.0}" font-family="sans-serif" font-size="12">"#,
        WIDTH_PX,
        v.height_px + 40.0,
        WIDTH_PX,
        v.height_px + 40.0
    );
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    // A grid of 1 m, or of a power of ten large enough for at most 60 lines.
    let step = 10f64
        .powf((span.max_element() / 60.0).log10().ceil())
        .max(1.0);
    let lines = |from: f64, to: f64| {
        let k0 = (from / step).ceil() as i64;
        let k1 = (to / step).floor() as i64;
        (k0..=k1).map(move |k| k as f64 * step)
    };
    for gx in lines(lo.x, hi.x) {
        let (a, b) = (DVec2::new(gx, lo.y), DVec2::new(gx, hi.y));
        let _ = writeln!(
            o,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#eee"/><text x="{:.1}" y="{:.1}" fill="#999">{gx} m</text>"##,
            v.x(a),
            v.y(a),
            v.x(b),
            v.y(b),
            v.x(a) + 2.0,
            v.y(a) - 2.0
        );
    }
    for gy in lines(lo.y, hi.y) {
        let (a, b) = (DVec2::new(lo.x, gy), DVec2::new(hi.x, gy));
        let _ = writeln!(
            o,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#eee"/>"##,
            v.x(a),
            v.y(a),
            v.x(b),
            v.y(b)
        );
    }
    for seg in &obstacles.segments {
        let _ = writeln!(
            o,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#333" stroke-width="3"/>"##,
            v.x(seg.a),
            v.y(seg.a),
            v.x(seg.b),
            v.y(seg.b)
        );
    }
    for c in &obstacles.circles {
        let _ = writeln!(
            o,
            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#999" stroke="#333"/>"##,
            v.x(c.center),
            v.y(c.center),
            c.radius_m * scale
        );
    }
    let wp: Vec<String> = s.waypoints().iter().map(|&p| v.pt(p)).collect();
    let _ = writeln!(
        o,
        r##"<polyline points="{}" fill="none" stroke="#aaa" stroke-dasharray="6 4"/>"##,
        wp.join(" ")
    );
    let d = s.destination();
    let _ = writeln!(
        o,
        r##"<circle cx="{:.1}" cy="{:.1}" r="6" fill="none" stroke="#000"/><text x="{:.1}" y="{:.1}">destination</text>"##,
        v.x(d),
        v.y(d),
        v.x(d) + 8.0,
        v.y(d) - 8.0
    );
    for snap in &m.snapshots {
        let (t, pos) = (snap.t_s, &snap.positions);
        for &(i, l) in &snap.links {
            if let (Some(a), Some(b)) = (pos.get(i), pos.get(l)) {
                let _ = writeln!(
                    o,
                    r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#bbb"/>"##,
                    v.x(*a),
                    v.y(*a),
                    v.x(*b),
                    v.y(*b)
                );
            }
        }
        for (i, p) in pos.iter().enumerate() {
            let _ = writeln!(
                o,
                r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="{}" opacity="0.6"/>"##,
                v.x(*p),
                v.y(*p),
                robot_r * scale,
                COLOURS[i % COLOURS.len()]
            );
        }
        if let Some(p) = pos.first() {
            let _ = writeln!(
                o,
                r##"<text x="{:.1}" y="{:.1}" fill="#777">{t:.0} s</text>"##,
                v.x(*p),
                v.y(*p) + robot_r * scale + 14.0
            );
        }
    }
    for (i, trace) in m.traces.iter().enumerate() {
        if trace.is_empty() {
            continue;
        }
        let pts: Vec<String> = trace.iter().map(|&p| v.pt(p)).collect();
        let c = COLOURS[i % COLOURS.len()];
        let _ = writeln!(
            o,
            r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="1.5"/>"#,
            pts.join(" ")
        );
        let start = trace[0];
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{:.1}" fill="{c}">{i}</text>"#,
            v.x(start) - 14.0,
            v.y(start) + 4.0
        );
    }
    for (n, e) in m.events.iter().filter(|e| e.kind != "assigned").enumerate() {
        // Alternate label heights so that neighbouring events stay readable.
        let lift = 6.0 + 14.0 * (n % 2) as f64;
        // An event of the whole formation (a morph, scaling) is drawn at the FL.
        let robot = e
            .detail
            .get("robot")
            .and_then(|r| r.as_u64())
            .map(|r| r as usize)
            .or(m.fl);
        let Some(trace) = robot.and_then(|r| m.traces.get(r)) else {
            continue;
        };
        let from = robot
            .and_then(|r| m.trace_from_step.get(r))
            .copied()
            .unwrap_or(0);
        let step = ((e.t_s / m.dt_s()).round() as u64).saturating_sub(from);
        let k = ((step / crate::metrics::TRACE_EVERY) as usize).min(trace.len().saturating_sub(1));
        let Some(&p) = trace.get(k) else { continue };
        let colour = match e.kind {
            "collision" => "#e00",
            "broken" | "robot_failed" => "#f80",
            "robot_added" | "rebuild" => "#080",
            "morphed" | "scaled" => "#808",
            _ => "#06c",
        };
        let label = match (e.detail.get("from"), e.detail.get("to")) {
            (Some(f), Some(t)) => format!(
                "{} {} to {}",
                e.kind,
                f.as_str().unwrap_or("?"),
                t.as_str().unwrap_or("?")
            ),
            (None, Some(t)) => format!("{} {}", e.kind, t.as_str().unwrap_or("?")),
            _ => e.kind.to_string(),
        };
        let _ = writeln!(
            o,
            r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="{colour}"/><text x="{:.1}" y="{:.1}" fill="{colour}">{}</text>"#,
            v.x(p),
            v.y(p),
            v.x(p) + 6.0,
            v.y(p) - lift,
            label
        );
    }
    let _ = writeln!(
        o,
        r##"<text x="10" y="{:.0}" fill="#333">{} (seed {}, {} robots, {}): paths every 0.1 s, formation every 10 s, grey links follower to leader</text>"##,
        v.height_px + 28.0,
        s.name,
        s.seed,
        s.robot_count(),
        s.formation.shape.name()
    );
    o.push_str("</svg>\n");
    o
}
