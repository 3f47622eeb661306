//! Small self-contained SVG charts (line and scatter) with axes, ticks, axis labels with units
//! and a legend. Written by hand so that text needs no font files.

use std::fmt::Write;

/// One data series.
#[derive(Clone, Debug)]
pub struct Series {
    /// legend label
    pub label: String,
    /// (x, y) points
    pub points: Vec<(f64, f64)>,
    /// draw as markers instead of a line
    pub markers: bool,
    /// CSS colour
    pub colour: String,
}

const PALETTE: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

/// The i-th colour of the palette.
pub fn colour(i: usize) -> String {
    PALETTE[i % PALETTE.len()].to_string()
}

fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-300);
    let raw = span / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * step {
        out.push(if t.abs() < 1e-12 * step { 0.0 } else { t });
        t += step;
    }
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Render a chart as SVG text.
pub fn chart(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    chart_axes(title, x_label, y_label, series, [false, false])
}

/// Render a chart with logarithmic x and y axes (points with a coordinate <= 0 are left out).
pub fn chart_loglog(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    chart_axes(title, x_label, y_label, series, [true, true])
}

/// Ticks of a log10 axis spanning lo..hi (in log10 units): the decades, with 2 and 5 between
/// them when the span is short.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let short = hi - lo < 2.5;
    let mut k = lo.floor() as i32;
    while (k as f64) <= hi + 1e-9 {
        for m in [1.0f64, 2.0, 5.0] {
            if m > 1.0 && !short {
                continue;
            }
            let t = k as f64 + m.log10();
            if t >= lo - 1e-9 && t <= hi + 1e-9 {
                out.push(t);
            }
        }
        k += 1;
    }
    out
}

/// The plot area of a chart in pixels and the data range it shows.
struct Frame {
    w: f64,
    h: f64,
    ml: f64,
    mt: f64,
    pw: f64,
    ph: f64,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    /// The frame of `series` (already in plot coordinates): the legend column grows with the
    /// longest label (about 6.5 px per character at 12 px); y gets a 5 % margin.
    fn of(series: &[Series]) -> Frame {
        let longest = series
            .iter()
            .map(|s| s.label.chars().count())
            .max()
            .unwrap_or(0);
        let mr = (6.5 * longest as f64 + 50.0).max(200.0);
        let (w, h) = (520.0 + mr, 440.0);
        let (ml, mt, mb) = (80.0, 40.0, 60.0);
        let pts = series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        if y1 - y0 < 1e-12 {
            y1 = y0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0);
        Frame {
            w,
            h,
            ml,
            mt,
            pw: w - ml - mr,
            ph: h - mt - mb,
            x0,
            x1,
            y0: y0 - pad,
            y1: y1 + pad,
        }
    }

    fn sx(&self, x: f64) -> f64 {
        self.ml + (x - self.x0) / (self.x1 - self.x0) * self.pw
    }

    fn sy(&self, y: f64) -> f64 {
        self.mt + self.ph - (y - self.y0) / (self.y1 - self.y0) * self.ph
    }
}

/// The background, the title, the frame, the grid with its tick labels and the axis labels.
fn axes(s: &mut String, f: &Frame, title: &str, labels: [&str; 2], log: [bool; 2]) {
    let Frame {
        w,
        h,
        ml,
        mt,
        pw,
        ph,
        x0,
        x1,
        y0,
        y1,
    } = *f;
    let (x_label, y_label) = (labels[0], labels[1]);
    let sx = |x: f64| f.sx(x);
    let sy = |y: f64| f.sy(y);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{}</text>"#,
        ml + pw / 2.0,
        escape(title)
    );
    let _ = writeln!(
        s,
        r#"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let ticks = |lo: f64, hi: f64, n: usize, lg: bool| {
        if lg {
            log_ticks(lo, hi)
        } else {
            nice_ticks(lo, hi, n)
        }
    };
    let label = |t: f64, lg: bool| fmt_tick(if lg { 10f64.powf(t) } else { t });
    for t in ticks(x0, x1, 8, log[0]) {
        let x = sx(t);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="#ddd"/>"##,
            mt,
            mt + ph
        );
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"#,
            mt + ph + 16.0,
            label(t, log[0])
        );
    }
    for t in ticks(y0, y1, 6, log[1]) {
        let y = sy(t);
        let _ = writeln!(
            s,
            r##"<line x1="{ml}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/>"##,
            ml + pw
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            ml - 6.0,
            y + 4.0,
            label(t, log[1])
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        ml + pw / 2.0,
        h - 18.0,
        escape(x_label)
    );
    let _ = writeln!(
        s,
        r#"<text x="20" y="{}" text-anchor="middle" transform="rotate(-90 20 {})">{}</text>"#,
        mt + ph / 2.0,
        mt + ph / 2.0,
        escape(y_label)
    );
}

/// The curves or markers of every series and the legend.
fn draw_series(s: &mut String, f: &Frame, series: &[Series]) {
    let (ml, mt, pw) = (f.ml, f.mt, f.pw);
    let sx = |x: f64| f.sx(x);
    let sy = |y: f64| f.sy(y);
    for (k, se) in series.iter().enumerate() {
        let pts: Vec<(f64, f64)> = se
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if se.markers {
            for (x, y) in &pts {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="4" fill="none" stroke="{}" stroke-width="1.5"/>"#,
                    sx(*x),
                    sy(*y),
                    se.colour
                );
            }
        } else if !pts.is_empty() {
            let d: Vec<String> = pts
                .iter()
                .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline fill="none" stroke="{}" stroke-width="1.8" points="{}"/>"#,
                se.colour,
                d.join(" ")
            );
        }
        let ly = mt + 14.0 + 20.0 * k as f64;
        let lx = ml + pw + 14.0;
        if se.markers {
            let _ = writeln!(
                s,
                r#"<circle cx="{}" cy="{}" r="4" fill="none" stroke="{}" stroke-width="1.5"/>"#,
                lx + 10.0,
                ly - 4.0,
                se.colour
            );
        } else {
            let _ = writeln!(
                s,
                r#"<line x1="{lx}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="2"/>"#,
                ly - 4.0,
                lx + 20.0,
                ly - 4.0,
                se.colour
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{ly}">{}</text>"#,
            lx + 26.0,
            escape(&se.label)
        );
    }
}

fn chart_axes(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log: [bool; 2],
) -> String {
    let tf = |v: f64, lg: bool| if lg { v.log10() } else { v };
    let series: Vec<Series> = series
        .iter()
        .map(|s| Series {
            points: s
                .points
                .iter()
                .filter(|p| (!log[0] || p.0 > 0.0) && (!log[1] || p.1 > 0.0))
                .map(|p| (tf(p.0, log[0]), tf(p.1, log[1])))
                .collect(),
            ..s.clone()
        })
        .collect();
    let frame = Frame::of(&series);
    let mut s = String::new();
    axes(&mut s, &frame, title, [x_label, y_label], log);
    draw_series(&mut s, &frame, &series);
    s.push_str("</svg>\n");
    s
}

fn fmt_tick(t: f64) -> String {
    if t == 0.0 {
        "0".into()
    } else if t.abs() < 1e-3 || t.abs() >= 1e5 {
        let s = format!("{t:.1e}");
        s.replace(".0e", "e")
    } else {
        let s = format!("{t:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_has_series_labels_and_points() {
        let s = chart(
            "t",
            "tau (-)",
            "H/L (-)",
            &[Series {
                label: "a<b".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
                markers: false,
                colour: colour(0),
            }],
        );
        assert!(
            s.starts_with("<svg")
                && s.contains("polyline")
                && s.contains("a&lt;b")
                && s.contains("H/L (-)")
        );
        let ticks = nice_ticks(0.0, 1.0, 5);
        assert_eq!(ticks.first(), Some(&0.0));
        assert!((ticks.last().unwrap() - 1.0).abs() < 1e-12);
    }
}
