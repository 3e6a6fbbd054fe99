//! A minimal SVG line-chart writer for benchmark figures (no fonts or native libraries needed,
//! so figures render the same on every machine).

use std::fmt::Write;

/// One line of a chart.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// One panel: title, axis labels and lines.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
];
const W: f64 = 420.0;
const H: f64 = 300.0;
const LEFT: f64 = 60.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 30.0;
const BOTTOM: f64 = 45.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The top of a y axis with four round steps covering `v`.
fn nice_max(v: f64) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return 1.0;
    }
    let step = v / 4.0;
    let mag = 10f64.powf(step.log10().floor());
    let nice = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|m| step <= m * mag)
        .unwrap_or(10.0);
    4.0 * nice * mag
}

fn panel(out: &mut String, p: &Panel, ox: f64, oy: f64) {
    let xs: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .collect();
    let ys: Vec<f64> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .collect();
    let (x0, x1) = (
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    );
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let y1 = nice_max(ys.iter().cloned().fold(0.0, f64::max));
    let pw = W - LEFT - RIGHT;
    let ph = H - TOP - BOTTOM;
    let sx = |x: f64| ox + LEFT + (x - x0) / (x1 - x0).max(1e-12) * pw;
    let sy = |y: f64| oy + TOP + ph - y / y1 * ph;
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="14" text-anchor="middle">{}</text>"#,
        ox + W / 2.0,
        oy + 18.0,
        esc(&p.title)
    );
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{pw}" height="{ph}" fill="none" stroke="#333"/>"##,
        ox + LEFT,
        oy + TOP
    );
    for i in 0..=4 {
        let y = y1 * i as f64 / 4.0;
        let (gy, lx) = (sy(y), ox + LEFT);
        let _ = writeln!(
            out,
            r##"<line x1="{lx}" x2="{}" y1="{gy}" y2="{gy}" stroke="#ddd"/><text x="{}" y="{}" font-size="10" text-anchor="end">{}</text>"##,
            lx + pw,
            lx - 4.0,
            gy + 3.0,
            fmt_num(y)
        );
    }
    let mut ticks: Vec<f64> = xs.clone();
    ticks.sort_by(f64::total_cmp);
    ticks.dedup();
    for x in ticks {
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="10" text-anchor="middle">{}</text>"#,
            sx(x),
            oy + TOP + ph + 14.0,
            fmt_num(x)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="11" text-anchor="middle">{}</text>"#,
        ox + LEFT + pw / 2.0,
        oy + H - 8.0,
        esc(&p.x_label)
    );
    let _ = writeln!(
        out,
        r#"<text x="{0}" y="{1}" font-size="11" text-anchor="middle" transform="rotate(-90 {0} {1})">{2}</text>"#,
        ox + 14.0,
        oy + TOP + ph / 2.0,
        esc(&p.y_label)
    );
    for (k, s) in p.series.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        let pts: Vec<String> = s
            .points
            .iter()
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        let _ = writeln!(
            out,
            r#"<polyline fill="none" stroke="{c}" stroke-width="2" points="{}"/>"#,
            pts.join(" ")
        );
        for &(x, y) in &s.points {
            let _ = writeln!(
                out,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{c}"/>"#,
                sx(x),
                sy(y)
            );
        }
        let ly = oy + TOP + ph - 8.0 - 13.0 * (p.series.len() - 1 - k) as f64;
        let _ = writeln!(
            out,
            r#"<rect x="{}" y="{}" width="10" height="3" fill="{c}"/><text x="{}" y="{}" font-size="10" stroke="white" stroke-width="3" paint-order="stroke">{}</text>"#,
            ox + LEFT + pw - 95.0,
            ly - 4.0,
            ox + LEFT + pw - 80.0,
            ly,
            esc(&s.label)
        );
    }
}

fn fmt_num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e6 {
        format!("{}", v as i64)
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

/// Lays out panels two per row in one SVG document.
pub fn render(panels: &[Panel]) -> String {
    let cols = 2.min(panels.len().max(1));
    let rows = panels.len().div_ceil(cols);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" font-family="sans-serif">"#,
        W * cols as f64,
        H * rows as f64
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for (i, p) in panels.iter().enumerate() {
        panel(&mut out, p, W * (i % cols) as f64, H * (i / cols) as f64);
    }
    out.push_str("</svg>\n");
    out
}

/// One horizontal bar of a stacked-bar chart: shares (summing to at most 1) per category.
pub struct Bar {
    pub label: String,
    pub parts: Vec<f64>,
}

/// A horizontal stacked-bar chart (the paper's Fig. 2 layout): one bar per label, one colour
/// per category, with a legend.
pub fn stacked_bars(title: &str, categories: &[String], bars: &[Bar]) -> String {
    const LABEL_W: f64 = 230.0;
    const BAR_W: f64 = 420.0;
    const ROW: f64 = 18.0;
    let width = LABEL_W + BAR_W + 30.0;
    let height = 60.0 + ROW * bars.len() as f64 + 20.0 * categories.len().div_ceil(3) as f64;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="20" font-size="14" text-anchor="middle">{}</text>"#,
        width / 2.0,
        esc(title)
    );
    for (i, b) in bars.iter().enumerate() {
        let y = 35.0 + ROW * i as f64;
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="11" text-anchor="end">{}</text>"#,
            LABEL_W - 6.0,
            y + 12.0,
            esc(&b.label)
        );
        let mut x = LABEL_W;
        for (k, &p) in b.parts.iter().enumerate() {
            let w = p.clamp(0.0, 1.0) * BAR_W;
            if w > 0.0 {
                let _ = writeln!(
                    out,
                    r#"<rect x="{x:.1}" y="{y:.1}" width="{w:.1}" height="{}" fill="{}"/>"#,
                    ROW - 3.0,
                    COLOURS[k % COLOURS.len()]
                );
            }
            x += w;
        }
        let _ = writeln!(
            out,
            r##"<rect x="{LABEL_W}" y="{y:.1}" width="{BAR_W}" height="{}" fill="none" stroke="#999"/>"##,
            ROW - 3.0
        );
    }
    let ly = 45.0 + ROW * bars.len() as f64;
    for (k, c) in categories.iter().enumerate() {
        let (col, row) = (k % 3, k / 3);
        let x = LABEL_W + 140.0 * col as f64;
        let y = ly + 20.0 * row as f64;
        let _ = writeln!(
            out,
            r#"<rect x="{x}" y="{}" width="10" height="10" fill="{}"/><text x="{}" y="{}" font-size="11">{}</text>"#,
            y - 9.0,
            COLOURS[k % COLOURS.len()],
            x + 14.0,
            y,
            esc(c)
        );
    }
    out.push_str("</svg>\n");
    out
}
