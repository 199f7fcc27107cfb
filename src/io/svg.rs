//! A small SVG plot with a logarithmic y axis, for convergence curves and error against
//! run time: lines, or dots.

use std::fmt::Write;

pub struct Series<'a> {
    pub label: &'a str,
    pub colour: &'a str,
    pub points: Vec<(f64, f64)>,
    /// Draw the points as dots rather than a line.
    pub dots: bool,
}

/// Plots `series` (y > 0 only; others are skipped) against x, y on a log scale.
pub fn log_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    let (w, h, l, r, t, b) = (720.0, 440.0, 80.0, 20.0, 40.0, 60.0);
    let pts = || {
        series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|p| p.1 > 0.0 && p.1.is_finite())
    };
    let xmax = pts().map(|p| p.0).fold(0.0, f64::max).max(1e-12);
    let (lo, hi) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), p| {
        (a.min(p.1), c.max(p.1))
    });
    let (ylo, yhi) = if lo.is_finite() {
        (
            lo.log10().floor(),
            hi.log10().ceil().max(lo.log10().floor() + 1.0),
        )
    } else {
        (-1.0, 0.0)
    };
    let px = |x: f64| l + (w - l - r) * x / xmax;
    let py = |y: f64| t + (h - t - b) * (yhi - y.log10()) / (yhi - ylo);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(
        s,
        r#"<rect width="{w}" height="{h}" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="15">{title}</text>"#,
        w / 2.0
    );
    let _ = write!(
        s,
        r#"<rect x="{l}" y="{t}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        w - l - r,
        h - t - b
    );
    for e in (ylo as i32)..=(yhi as i32) {
        let y = py(10f64.powi(e));
        let _ = write!(
            s,
            r##"<line x1="{l}" x2="{}" y1="{y}" y2="{y}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end">1e{e}</text>"##,
            w - r,
            l - 6.0,
            y + 4.0
        );
    }
    for k in 0..=5 {
        let x = xmax * k as f64 / 5.0;
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            px(x),
            h - b + 18.0,
            fmt_tick(x)
        );
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{xlabel}</text>"#,
        (l + w - r) / 2.0,
        h - 15.0
    );
    let _ = write!(
        s,
        r#"<text x="18" y="{}" text-anchor="middle" transform="rotate(-90 18 {})">{ylabel}</text>"#,
        (t + h - b) / 2.0,
        (t + h - b) / 2.0
    );
    for (k, se) in series.iter().enumerate() {
        let path: Vec<String> = se
            .points
            .iter()
            .filter(|p| p.1 > 0.0 && p.1.is_finite())
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1)))
            .collect();
        if se.dots {
            for p in &path {
                let (x, y) = p.split_once(',').expect("x,y");
                let _ = write!(
                    s,
                    r#"<circle cx="{x}" cy="{y}" r="3.5" fill="{}"/>"#,
                    se.colour
                );
            }
        } else if !path.is_empty() {
            let _ = write!(
                s,
                r#"<polyline fill="none" stroke="{}" stroke-width="1.5" points="{}"/>"#,
                se.colour,
                path.join(" ")
            );
        }
        let ly = t + 16.0 + 16.0 * k as f64;
        let _ = write!(
            s,
            r#"<line x1="{}" x2="{}" y1="{ly}" y2="{ly}" stroke="{}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
            w - r - 150.0,
            w - r - 130.0,
            se.colour,
            w - r - 125.0,
            ly + 4.0,
            se.label
        );
    }
    s.push_str("</svg>\n");
    s
}

fn fmt_tick(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 1.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}
