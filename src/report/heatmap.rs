//! An SVG heat map of a value over a regular 2-D grid, with a colour bar
//! (the prediction's error map): deterministic text, like the other plots.

use crate::report::plot::escape;
use std::fmt::Write as _;

const W: f64 = 640.0;
const H: f64 = 520.0;
const LEFT: f64 = 80.0;
const TOP: f64 = 40.0;
const SIDE: f64 = 400.0;
const BAR_X: f64 = LEFT + SIDE + 30.0;

/// Viridis at five stops (matplotlib's, perceptually uniform and legible in grey).
const STOPS: [[f64; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

/// The colour of `t` in [0, 1].
fn colour(t: f64) -> String {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let c: Vec<u8> = (0..3)
        .map(|k| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8)
        .collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// A heat map of `values` (row-major, `n × n`, x fastest, y upwards) over
/// the `x` × `y` ranges (round ticks inside them), with a colour bar in
/// `unit`. Non-finite values are drawn grey.
#[derive(Debug, Clone, Copy)]
pub struct HeatMap<'a> {
    /// Title.
    pub title: &'a str,
    /// Horizontal axis label.
    pub xlabel: &'a str,
    /// Vertical axis label.
    pub ylabel: &'a str,
    /// The values' unit.
    pub unit: &'a str,
    /// Horizontal range.
    pub x: (f64, f64),
    /// Vertical range.
    pub y: (f64, f64),
    /// Cells per axis.
    pub n: usize,
    /// The values.
    pub values: &'a [f64],
}

/// The SVG text of `map`.
pub fn heat_map(map: &HeatMap) -> String {
    let HeatMap {
        title,
        xlabel,
        ylabel,
        unit,
        x,
        y,
        n,
        values,
    } = *map;
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let lo = finite.clone().fold(f64::INFINITY, f64::min);
    let hi = finite.fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut s = String::new();
    super::plot::header(&mut s, W, H, title);
    let cell = SIDE / n.max(1) as f64;
    // Crisp edges: anti-aliased neighbouring cells leave light seams between them.
    s.push_str("<g shape-rendering=\"crispEdges\">\n");
    for (k, v) in values.iter().enumerate().take(n * n) {
        let (i, j) = (k % n, k / n);
        let fill = if v.is_finite() {
            colour((v - lo) / span)
        } else {
            "#bbbbbb".to_string()
        };
        let _ = writeln!(
            s,
            r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{fill}"/>"#,
            LEFT + i as f64 * cell,
            TOP + SIDE - (j + 1) as f64 * cell,
            cell + 0.5,
            cell + 0.5
        );
    }
    s.push_str("</g>\n");
    let bottom = TOP + SIDE;
    // Round ticks along both axes (the grid's ends are the workspace's, not round).
    for (v, label) in super::plot::ticks_within(x.0, x.1) {
        let px = LEFT + SIDE * (v - x.0) / (x.1 - x.0);
        let _ = writeln!(
            s,
            r#"<line x1="{px:.2}" y1="{bottom}" x2="{px:.2}" y2="{}" stroke="black"/><text x="{px:.2}" y="{}" text-anchor="middle">{label}</text>"#,
            bottom + 5.0,
            bottom + 18.0
        );
    }
    for (v, label) in super::plot::ticks_within(y.0, y.1) {
        let py = bottom - SIDE * (v - y.0) / (y.1 - y.0);
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{py:.2}" x2="{LEFT}" y2="{py:.2}" stroke="black"/><text x="{}" y="{:.2}" text-anchor="end">{label}</text>"#,
            LEFT - 5.0,
            LEFT - 8.0,
            py + 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{SIDE}" height="{SIDE}" fill="none" stroke="black"/>
<text x="{}" y="{}" text-anchor="middle">{}</text>
<text x="18" y="{}" text-anchor="middle" transform="rotate(-90 18 {})">{}</text>"#,
        LEFT + SIDE / 2.0,
        bottom + 40.0,
        escape(xlabel),
        TOP + SIDE / 2.0,
        TOP + SIDE / 2.0,
        escape(ylabel)
    );
    // The colour bar: 50 bands from the smallest value (bottom) to the largest.
    let bands = 50;
    for b in 0..bands {
        let _ = writeln!(
            s,
            r#"<rect x="{BAR_X}" y="{:.2}" width="20" height="{:.2}" fill="{}"/>"#,
            TOP + SIDE - (b + 1) as f64 * SIDE / bands as f64,
            SIDE / bands as f64 + 0.05,
            colour((b as f64 + 0.5) / bands as f64)
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{BAR_X}" y="{TOP}" width="20" height="{SIDE}" fill="none" stroke="black"/>
<text x="{}" y="{}">{:.4} {}</text><text x="{}" y="{}">{:.4} {}</text>
</svg>"#,
        BAR_X + 26.0,
        TOP + 10.0,
        hi,
        escape(unit),
        BAR_X + 26.0,
        bottom,
        lo,
        escape(unit)
    );
    s
}
