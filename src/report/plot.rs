//! Small, dependency-free SVG plots: deterministic text, no fonts to load.

use std::fmt::Write as _;

const W: f64 = 640.0;
const H: f64 = 400.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 70.0;
const COLORS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
/// About this many ticks on a linear axis.
const TICKS: usize = 6;

/// A mean with its range, for Figure-10-style plots.
#[derive(Debug, Clone)]
pub(crate) struct Range {
    /// Category label.
    pub label: String,
    /// Mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// Round tick positions on a linear axis: every multiple of a step of 1, 2 or
/// 5 × 10^k from the last one at or below the data to the first one at or
/// above it (Heckbert's "nice numbers", Graphics Gems, 1990). The step is the
/// 1-2-5 number nearest `range / (target − 1)`; Heckbert first rounds the
/// range itself, which can halve the tick count (0–2.07 gets 0, 1, 2, 3).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ticks {
    /// Tick `i` is at `i · step`; the first and last `i`.
    first: i64,
    last: i64,
    /// The step's mantissa: 1, 2 or 5.
    mantissa: i64,
    /// The step's decimal exponent `k`.
    exponent: i32,
}

impl Ticks {
    /// About `target` ticks covering `[lo, hi]` (finite, `lo < hi`).
    fn covering(lo: f64, hi: f64, target: usize) -> Ticks {
        let rough = (hi - lo) / (target.max(2) - 1) as f64;
        let mut exponent = rough.log10().floor() as i32;
        let f = rough / 10f64.powi(exponent);
        let mantissa = if f < 1.5 {
            1
        } else if f < 3.0 {
            2
        } else if f < 7.0 {
            5
        } else {
            exponent += 1;
            1
        };
        let step = mantissa as f64 * 10f64.powi(exponent);
        // The slack keeps a bound that is a tick (0.15 / 0.05 = 2.9999…) from adding one.
        let slack = 1e-9;
        Ticks {
            first: (lo / step + slack).floor() as i64,
            last: (hi / step - slack).ceil() as i64,
            mantissa,
            exponent,
        }
    }

    /// Tick `i`'s value: an integer over an exact power of ten, so 3 × 0.05
    /// gives the double nearest 0.15 (not 0.15000000000000002).
    fn value(&self, i: i64) -> f64 {
        let n = (i * self.mantissa) as f64;
        if self.exponent >= 0 {
            n * 10f64.powi(self.exponent)
        } else {
            n / 10f64.powi(-self.exponent)
        }
    }

    fn lo(&self) -> f64 {
        self.value(self.first)
    }

    fn hi(&self) -> f64 {
        self.value(self.last)
    }

    /// Every tick with its label: as many decimals as the step has, or, for
    /// a step below 0.001 or above 1e5, the shortest `1.5e-8` form.
    fn labelled(&self) -> Vec<(f64, String)> {
        let decimals = (-self.exponent).max(0) as usize;
        let scientific = !(-3..=5).contains(&self.exponent);
        (self.first..=self.last)
            .map(|i| {
                let v = self.value(i);
                let label = match (scientific, i) {
                    (false, _) => format!("{v:.decimals$}"),
                    (true, 0) => "0".to_string(),
                    (true, _) => format!("{v:e}"),
                };
                (v, label)
            })
            .collect()
    }
}

/// Round ticks (1, 2 or 5 × 10ⁿ steps) inside `[lo, hi]`, with their labels:
/// an axis whose ends are fixed (a heat map's grid).
pub(crate) fn ticks_within(lo: f64, hi: f64) -> Vec<(f64, String)> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Vec::new();
    }
    let slack = 1e-9 * (hi - lo);
    Ticks::covering(lo, hi, TICKS)
        .labelled()
        .into_iter()
        .filter(|(v, _)| *v >= lo - slack && *v <= hi + slack)
        .collect()
}

/// A y axis: linear with round ticks, or (when the data spans more than two
/// decades) logarithmic with a tick at each decade between the exponents
/// `lo` and `hi`.
enum Axis {
    Linear(Ticks),
    Log { lo: f64, hi: f64 },
}

impl Axis {
    fn fit(values: impl Iterator<Item = f64>, zero_based: bool) -> Axis {
        let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        let (mut lo, mut hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if !lo.is_finite() {
            return Axis::Linear(Ticks::covering(0.0, 1.0, TICKS));
        }
        if lo > 0.0 && hi / lo > 100.0 {
            return Axis::Log {
                lo: lo.log10().floor(),
                hi: hi.log10().ceil().max(lo.log10().floor() + 1.0),
            };
        }
        if zero_based {
            lo = lo.min(0.0);
        }
        if hi <= lo {
            hi = lo + 1.0;
        }
        Axis::Linear(Ticks::covering(lo, hi, TICKS))
    }

    fn y(&self, v: f64) -> f64 {
        let t = match self {
            Axis::Linear(t) => (v - t.lo()) / (t.hi() - t.lo()),
            Axis::Log { lo, hi } => (v.max(1e-300).log10() - lo) / (hi - lo),
        };
        TOP + (1.0 - t.clamp(0.0, 1.0)) * (H - TOP - BOTTOM)
    }

    fn ticks(&self) -> Vec<(f64, String)> {
        match self {
            Axis::Linear(t) => t.labelled(),
            Axis::Log { lo, hi } => (*lo as i32..=*hi as i32)
                .map(|e| (10f64.powi(e), format!("1e{e}")))
                .collect(),
        }
    }
}

/// Opens an SVG of `width` × `height` px on a white ground, with `title` centred on top.
pub(crate) fn header(s: &mut String, width: f64, height: f64, title: &str) {
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">
<rect width="{width}" height="{height}" fill="white"/>
<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        width / 2.0,
        escape(title)
    );
}

fn frame(s: &mut String, title: &str, ylabel: &str, axis: &Axis) {
    header(s, W, H, title);
    let _ = write!(
        s,
        r#"<text x="18" y="{}" text-anchor="middle" transform="rotate(-90 18 {})">{}</text>
<line x1="{LEFT}" y1="{TOP}" x2="{LEFT}" y2="{}" stroke="black"/>
<line x1="{LEFT}" y1="{}" x2="{}" y2="{}" stroke="black"/>
"#,
        (TOP + H - BOTTOM) / 2.0,
        (TOP + H - BOTTOM) / 2.0,
        escape(ylabel),
        H - BOTTOM,
        H - BOTTOM,
        W - RIGHT,
        H - BOTTOM
    );
    for (v, label) in axis.ticks() {
        let y = axis.y(v);
        let _ = writeln!(
            s,
            r##"<line x1="{}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{label}</text>"##,
            LEFT,
            W - RIGHT,
            LEFT - 6.0,
            y + 4.0
        );
    }
}

fn x_of(i: usize, n: usize) -> f64 {
    LEFT + (i as f64 + 0.5) * (W - LEFT - RIGHT) / n.max(1) as f64
}

/// Each label under its category, one line per `\n` in it.
fn category_labels(s: &mut String, labels: &[String]) {
    for (i, l) in labels.iter().enumerate() {
        let x = x_of(i, labels.len());
        let lines: Vec<String> = l
            .split('\n')
            .enumerate()
            .map(|(k, line)| {
                let dy = if k == 0 { 0.0 } else { 14.0 };
                format!(r#"<tspan x="{x:.1}" dy="{dy}">{}</tspan>"#, escape(line))
            })
            .collect();
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"#,
            H - BOTTOM + 18.0,
            lines.concat()
        );
    }
}

pub(crate) fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Means as points with their ranges as vertical segments (the paper's Figure 10).
pub(crate) fn ranges(title: &str, ylabel: &str, data: &[Range]) -> String {
    let axis = Axis::fit(data.iter().flat_map(|r| [r.min, r.max, r.mean]), true);
    let mut s = String::new();
    frame(&mut s, title, ylabel, &axis);
    for (i, r) in data.iter().enumerate() {
        let x = x_of(i, data.len());
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="{}" stroke-width="2"/><circle cx="{x:.1}" cy="{:.1}" r="4" fill="{}"/>"#,
            axis.y(r.min),
            axis.y(r.max),
            COLORS[0],
            axis.y(r.mean),
            COLORS[0]
        );
    }
    category_labels(
        &mut s,
        &data.iter().map(|r| r.label.clone()).collect::<Vec<_>>(),
    );
    s.push_str("</svg>\n");
    s
}

/// Grouped bars: one group per label, one bar per series (e.g. residuals before and after).
pub(crate) fn bars(
    title: &str,
    ylabel: &str,
    labels: &[String],
    series: &[(&str, Vec<f64>)],
) -> String {
    let axis = Axis::fit(series.iter().flat_map(|(_, v)| v.iter().cloned()), true);
    let mut s = String::new();
    frame(&mut s, title, ylabel, &axis);
    let group = (W - LEFT - RIGHT) / labels.len().max(1) as f64;
    let bar = 0.8 * group / series.len().max(1) as f64;
    for (k, (_, values)) in series.iter().enumerate() {
        for (i, v) in values.iter().enumerate() {
            let x = LEFT + i as f64 * group + 0.1 * group + k as f64 * bar;
            let y = axis.y(*v);
            let _ = writeln!(
                s,
                r#"<rect x="{x:.1}" y="{y:.1}" width="{:.1}" height="{:.1}" fill="{}"/>"#,
                bar * 0.95,
                (H - BOTTOM - y).max(0.0),
                COLORS[k % COLORS.len()]
            );
        }
    }
    category_labels(&mut s, labels);
    for (k, (name, _)) in series.iter().enumerate() {
        let x = LEFT + 10.0 + 140.0 * k as f64;
        let _ = writeln!(
            s,
            r#"<rect x="{x:.1}" y="{}" width="12" height="12" fill="{}"/><text x="{:.1}" y="{}">{}</text>"#,
            H - 30.0,
            COLORS[k % COLORS.len()],
            x + 16.0,
            H - 20.0,
            escape(name)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// A descending spectrum on a log axis, with the rank threshold as a line.
pub(crate) fn spectrum(title: &str, values: &[f64], threshold: f64) -> String {
    let floor = values
        .iter()
        .cloned()
        .filter(|v| *v > 0.0)
        .fold(threshold, f64::min);
    let lo = floor.max(1e-300).log10().floor();
    let hi = values
        .iter()
        .cloned()
        .fold(threshold, f64::max)
        .log10()
        .ceil()
        .max(lo + 1.0);
    let axis = Axis::Log { lo, hi };
    let mut s = String::new();
    frame(&mut s, title, "singular value (column-scaled)", &axis);
    let n = values.len();
    let mut path = String::new();
    for (i, v) in values.iter().enumerate() {
        let _ = write!(
            path,
            "{}{:.1},{:.1}",
            if i == 0 { "M" } else { " L" },
            x_of(i, n),
            axis.y(v.max(10f64.powf(lo)))
        );
    }
    let _ = writeln!(
        s,
        r#"<path d="{path}" fill="none" stroke="{}"/>"#,
        COLORS[0]
    );
    for (i, v) in values.iter().enumerate() {
        let color = if *v > threshold { COLORS[0] } else { COLORS[1] };
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{color}"/>"#,
            x_of(i, n),
            axis.y(v.max(10f64.powf(lo)))
        );
    }
    let y = axis.y(threshold);
    let _ = writeln!(
        s,
        r##"<line x1="{LEFT}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#d62728" stroke-dasharray="4 3"/><text x="{}" y="{:.1}" text-anchor="end" fill="#d62728">rank tolerance</text>"##,
        W - RIGHT,
        W - RIGHT - 4.0,
        y - 4.0
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">index (1..{n})</text>"#,
        W / 2.0,
        H - BOTTOM + 36.0
    );
    s.push_str("</svg>\n");
    s
}

/// Points and curves over a linear x axis (e.g. errors against position with a fit).
/// `points` are drawn as dots, `curves` as polylines; each series gets a colour and a legend entry.
pub(crate) fn xy(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    points: &[(&str, Vec<(f64, f64)>)],
    curves: &[(&str, Vec<(f64, f64)>)],
) -> String {
    let all = || points.iter().chain(curves).flat_map(|(_, v)| v.iter());
    let axis = Axis::fit(all().map(|p| p.1), false);
    let (x0, x1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let xt = if x1 > x0 {
        Ticks::covering(x0, x1, TICKS)
    } else {
        Ticks::covering(0.0, 1.0, TICKS)
    };
    let xs = |x: f64| LEFT + (x - xt.lo()) / (xt.hi() - xt.lo()) * (W - LEFT - RIGHT);
    let mut s = String::new();
    frame(&mut s, title, ylabel, &axis);
    for (v, label) in xt.labelled() {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{label}</text>"#,
            xs(v),
            H - BOTTOM + 18.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        W / 2.0,
        H - BOTTOM + 36.0,
        escape(xlabel)
    );
    for (k, (_, v)) in points.iter().enumerate() {
        for (x, y) in v {
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{}"/>"#,
                xs(*x),
                axis.y(*y),
                COLORS[k % COLORS.len()]
            );
        }
    }
    for (k, (_, v)) in curves.iter().enumerate() {
        let mut path = String::new();
        for (i, (x, y)) in v.iter().enumerate() {
            let _ = write!(
                path,
                "{}{:.1},{:.1}",
                if i == 0 { "M" } else { " L" },
                xs(*x),
                axis.y(*y)
            );
        }
        let _ = writeln!(
            s,
            r#"<path d="{path}" fill="none" stroke="{}" stroke-width="2"/>"#,
            COLORS[(points.len() + k) % COLORS.len()]
        );
    }
    for (k, name) in points.iter().chain(curves).map(|(n, _)| n).enumerate() {
        let x = LEFT + 10.0 + 140.0 * k as f64;
        let _ = writeln!(
            s,
            r#"<rect x="{x:.1}" y="{}" width="12" height="12" fill="{}"/><text x="{:.1}" y="{}">{}</text>"#,
            H - 16.0,
            COLORS[k % COLORS.len()],
            x + 16.0,
            H - 6.0,
            escape(name)
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<String>) {
        Ticks::covering(lo, hi, TICKS)
            .labelled()
            .into_iter()
            .unzip()
    }

    #[test]
    fn linear_ticks_fall_at_one_two_five_times_a_power_of_ten() {
        // The ranges the old ticks split into fifths (0.061, 0.123, 0.184 …; 1.034, 2.069 …).
        let (v, l) = ticks(0.0, 0.184);
        assert_eq!(v, [0.0, 0.05, 0.1, 0.15, 0.2]);
        assert_eq!(l, ["0.00", "0.05", "0.10", "0.15", "0.20"]);
        let (v, l) = ticks(0.0, 2.07);
        assert_eq!(v, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]);
        assert_eq!(l, ["0.0", "0.5", "1.0", "1.5", "2.0", "2.5"]);
        assert_eq!(ticks(0.0, 4.93).0, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(ticks(0.0, 11.1).0, [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0]);
        assert_eq!(ticks(0.0, 0.756).0, [0.0, 0.2, 0.4, 0.6, 0.8]);
        // A bound on a tick adds none beyond it; negative data; large values.
        assert_eq!(ticks(0.0, 0.15).0, [0.0, 0.05, 0.1, 0.15]);
        assert_eq!(
            ticks(-0.061, 0.184).0,
            [-0.1, -0.05, 0.0, 0.05, 0.1, 0.15, 0.2]
        );
        let (v, l) = ticks(700.0, 1350.0);
        assert_eq!(
            v,
            [700.0, 800.0, 900.0, 1000.0, 1100.0, 1200.0, 1300.0, 1400.0]
        );
        assert_eq!(l[0], "700");
        // Tiny values keep their digits (the old labels read 0.000 throughout).
        let (v, l) = ticks(0.0, 2.3e-5);
        assert_eq!(v, [0.0, 5e-6, 1e-5, 1.5e-5, 2e-5, 2.5e-5]);
        assert_eq!(l, ["0", "5e-6", "1e-5", "1.5e-5", "2e-5", "2.5e-5"]);
        let l = ticks(0.0, 0.0046).1;
        assert_eq!(l, ["0.000", "0.001", "0.002", "0.003", "0.004", "0.005"]);
        assert_eq!(ticks(2e5, 9e5).1[..2], ["200000", "300000"]);
        assert_eq!(ticks(0.0, 6e6).1[..3], ["0", "1e6", "2e6"]);
    }

    #[test]
    fn axes_span_their_ticks() {
        let a = Axis::fit([0.02, 0.184, 0.1].into_iter(), true);
        let t = a.ticks();
        assert_eq!(t.first().unwrap().0, 0.0);
        assert_eq!(t.last().unwrap().0, 0.2);
        assert_eq!(a.y(0.0), H - BOTTOM);
        assert_eq!(a.y(0.2), TOP);
        // Not zero-based: the data's own range, rounded out.
        let a = Axis::fit([1.2, 1.9].into_iter(), false);
        assert_eq!(a.ticks().first().unwrap().0, 1.2);
        assert_eq!(a.ticks().last().unwrap().0, 1.9);
    }

    #[test]
    fn log_axes_tick_every_decade() {
        let a = Axis::fit([1e-12, 3e-7, 1e-3].into_iter(), true);
        let labels: Vec<String> = a.ticks().into_iter().map(|t| t.1).collect();
        let want: Vec<String> = (-12..=-3).map(|e| format!("1e{e}")).collect();
        assert_eq!(labels, want);
        assert_eq!(a.y(1e-12), H - BOTTOM);
        assert_eq!(a.y(1e-3), TOP);
    }
}
