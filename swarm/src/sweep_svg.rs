//! sweep.svg: success rate against the swept value, a line per starting shape, like the
//! paper's Fig. 8.

use crate::sweep_table::Row;
use std::fmt::Write;

const W: f64 = 640.0;
const H: f64 = 400.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

/// A shape's colour and dashes (the lines often lie on one another).
fn style(shape: &str) -> (&'static str, &'static str) {
    match shape {
        "line" => ("#1f77b4", "none"),
        "equilateral" => ("#d62728", "8 4"),
        "right" => ("#2ca02c", "2 3"),
        _ => ("#555", "none"),
    }
}

/// The chart. Values that all read as numbers are placed to scale; others evenly, in order.
pub fn sweep_svg(
    title: &str,
    param: &str,
    values: &[String],
    shapes: &[String],
    rows: &[Row],
) -> String {
    let nums: Option<Vec<f64>> = values.iter().map(|v| v.parse::<f64>().ok()).collect();
    let pos: Vec<f64> = match &nums {
        Some(n) if n.len() > 1 => {
            let (lo, hi) = n
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            let span = if hi > lo { hi - lo } else { 1.0 };
            n.iter().map(|x| (x - lo) / span).collect()
        }
        _ => {
            let k = values.len().max(2) - 1;
            (0..values.len()).map(|i| i as f64 / k as f64).collect()
        }
    };
    let plot_w = W - LEFT - RIGHT;
    let plot_h = H - TOP - BOTTOM;
    let x = |f: f64| LEFT + f * plot_w;
    let y = |rate: f64| TOP + (1.0 - rate) * plot_h;
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        o,
        r#"<text x="{LEFT}" y="24" font-size="14">{title}</text>"#
    );
    // Axes and grid.
    for k in 0..=4 {
        let rate = k as f64 / 4.0;
        let _ = writeln!(
            o,
            r##"<line x1="{LEFT}" y1="{0:.1}" x2="{1:.1}" y2="{0:.1}" stroke="#ddd"/><text x="{2:.1}" y="{3:.1}" text-anchor="end">{4}%</text>"##,
            y(rate),
            LEFT + plot_w,
            LEFT - 6.0,
            y(rate) + 4.0,
            (rate * 100.0) as u32
        );
    }
    for (v, p) in values.iter().zip(&pos) {
        let _ = writeln!(
            o,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#999"/><text x="{0:.1}" y="{3:.1}" text-anchor="middle">{v}</text>"##,
            x(*p),
            TOP + plot_h,
            TOP + plot_h + 5.0,
            TOP + plot_h + 18.0
        );
    }
    let _ = writeln!(
        o,
        r##"<rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h}" fill="none" stroke="#333"/>"##
    );
    let _ = writeln!(
        o,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{param}</text>"#,
        LEFT + plot_w / 2.0,
        H - 16.0
    );
    let _ = writeln!(
        o,
        r#"<text x="16" y="{:.1}" transform="rotate(-90 16 {:.1})" text-anchor="middle">success rate</text>"#,
        TOP + plot_h / 2.0,
        TOP + plot_h / 2.0
    );
    // A line per shape, through the values that have trials.
    for (k, s) in shapes.iter().enumerate() {
        let (c, dash) = style(s);
        let pts: Vec<(f64, f64)> = values
            .iter()
            .zip(&pos)
            .filter_map(|(v, p)| {
                let r = rows.iter().find(|r| &r.value == v && &r.shape == s)?;
                Some((x(*p), y(r.success_rate?)))
            })
            .collect();
        let path: Vec<String> = pts.iter().map(|(a, b)| format!("{a:.1},{b:.1}")).collect();
        let _ = writeln!(
            o,
            r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="2" stroke-dasharray="{dash}"/>"#,
            path.join(" ")
        );
        for (a, b) in &pts {
            let _ = writeln!(o, r#"<circle cx="{a:.1}" cy="{b:.1}" r="3.5" fill="{c}"/>"#);
        }
        let ly = TOP + 10.0 + 20.0 * k as f64;
        let lx = LEFT + plot_w + 16.0;
        let _ = writeln!(
            o,
            r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2" stroke-dasharray="{dash}"/><text x="{}" y="{}">{s}</text>"#,
            lx + 20.0,
            lx + 26.0,
            ly + 4.0
        );
    }
    o.push_str("</svg>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_per_value_and_shape_placed_to_scale() {
        let values: Vec<String> = ["0.24", "0.20", "0.12"].map(String::from).to_vec();
        let shapes = vec!["line".to_string()];
        let rows: Vec<Row> = values
            .iter()
            .zip([1.0, 0.5, 0.0])
            .map(|(v, rate)| Row {
                value: v.clone(),
                shape: "line".into(),
                trials: 2,
                successes: (rate * 2.0) as u32,
                success_rate: Some(rate),
                mean_regeneration_time_s: None,
                mean_recovery_time_s: None,
                collisions: 0,
                errors: 0,
            })
            .collect();
        let svg = sweep_svg("t", "width", &values, &shapes, &rows);
        assert_eq!(svg.matches("<circle").count(), 3);
        // 0.24 is the right end (x = LEFT + plot width) at 100 %, 0.12 the left at 0 %.
        assert!(svg.contains(&format!(r#"cx="{:.1}" cy="{:.1}""#, W - RIGHT, TOP)));
        assert!(svg.contains(&format!(r#"cx="{LEFT:.1}" cy="{:.1}""#, H - BOTTOM)));
        // 0.20 sits at 2/3 of the way, at 50 %.
        let x20 = LEFT + (W - LEFT - RIGHT) * (0.08 / 0.12);
        assert!(svg.contains(&format!(
            r#"cx="{x20:.1}" cy="{:.1}""#,
            TOP + (H - TOP - BOTTOM) / 2.0
        )));
    }
}
