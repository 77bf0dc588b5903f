//! Line plots as self-contained SVG: axes with round-number ticks, one line per series with
//! an optional shaded band, a legend. Small enough to read, no plotting dependency.

use std::fmt::Write;

/// One line: points (x, y) and, optionally, a band (x, low, high) drawn beneath it.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub band: Vec<(f64, f64, f64)>,
}

pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// Colour-blind-safe palette (Okabe and Ito), then greys.
const COLOURS: [&str; 10] =
    ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442", "#777777", "#AAAAAA"];

const W: f64 = 720.0;
const H: f64 = 440.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 55.0;

/// About five round tick values covering [lo, hi].
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn label(v: f64) -> String {
    let s = format!("{:.6}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

impl LinePlot {
    pub fn svg(&self) -> String {
        let finite = |v: f64| v.is_finite();
        let xs = self.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).filter(|v| finite(*v));
        let ys =
            self.series.iter().flat_map(|s| s.points.iter().map(|p| p.1).chain(s.band.iter().flat_map(|b| [b.1, b.2])));
        let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let (mut y0, mut y1) =
            ys.filter(|v| finite(*v)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if !x0.is_finite() {
            return format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"60\"><text x=\"10\" y=\"30\">{}: no data</text></svg>", escape(&self.title));
        }
        y0 = y0.min(0.0);
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
        let (pw, ph) = (W - LEFT - RIGHT, H - TOP - BOTTOM);
        let px = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
        let py = |y: f64| TOP + ph - (y - y0) / (y1 - y0) * ph;
        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"12\">\
             <rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\
             <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">{}</text>",
            LEFT + pw / 2.0,
            escape(&self.title)
        );
        for t in ticks(x0, x1) {
            let _ = write!(s, "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{1:.1}\" y2=\"{2:.1}\" stroke=\"#eee\"/><text x=\"{0:.1}\" y=\"{3:.1}\" text-anchor=\"middle\">{4}</text>", px(t), TOP, TOP + ph, TOP + ph + 16.0, label(t));
        }
        for t in ticks(y0, y1) {
            let _ = write!(s, "<line x1=\"{0:.1}\" x2=\"{1:.1}\" y1=\"{2:.1}\" y2=\"{2:.1}\" stroke=\"#eee\"/><text x=\"{3:.1}\" y=\"{4:.1}\" text-anchor=\"end\">{5}</text>", LEFT, LEFT + pw, py(t), LEFT - 6.0, py(t) + 4.0, label(t));
        }
        let _ = write!(
            s,
            "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#333\"/>\
             <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\
             <text transform=\"translate(18,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
            LEFT + pw / 2.0,
            H - 14.0,
            escape(&self.x_label),
            TOP + ph / 2.0,
            escape(&self.y_label)
        );
        for (k, series) in self.series.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            let band: Vec<&(f64, f64, f64)> = series.band.iter().filter(|b| finite(b.1) && finite(b.2)).collect();
            if !band.is_empty() {
                let upper = band.iter().map(|b| format!("{:.1},{:.1}", px(b.0), py(b.2)));
                let lower = band.iter().rev().map(|b| format!("{:.1},{:.1}", px(b.0), py(b.1)));
                let pts: Vec<String> = upper.chain(lower).collect();
                let _ = write!(
                    s,
                    "<polygon points=\"{}\" fill=\"{c}\" fill-opacity=\"0.15\" stroke=\"none\"/>",
                    pts.join(" ")
                );
            }
            let pts: Vec<String> = series
                .points
                .iter()
                .filter(|p| finite(p.1))
                .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1)))
                .collect();
            let _ =
                write!(s, "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.8\"/>", pts.join(" "));
            if series.points.len() <= 30 {
                for p in series.points.iter().filter(|p| finite(p.1)) {
                    let _ = write!(s, "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"{c}\"/>", px(p.0), py(p.1));
                }
            }
            let ly = TOP + 14.0 + 18.0 * k as f64;
            let _ = write!(
                s,
                "<line x1=\"{0:.1}\" x2=\"{1:.1}\" y1=\"{2:.1}\" y2=\"{2:.1}\" stroke=\"{c}\" stroke-width=\"3\"/><text x=\"{3:.1}\" y=\"{4:.1}\">{5}</text>",
                LEFT + pw + 12.0,
                LEFT + pw + 32.0,
                ly,
                LEFT + pw + 38.0,
                ly + 4.0,
                escape(&series.name)
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

/// The swarm at one step: ideal and lossy robots and the lossy robots' neighbor edges.
pub struct Snapshot {
    pub step: usize,
    pub ideal: Vec<(f64, f64)>,
    pub lossy: Vec<(f64, f64)>,
    pub edges: Vec<(usize, usize)>,
}

/// Side-by-side formation snapshots on one shared, equal-aspect scale: hollow circles are the
/// ideal twin, filled dots the lossy swarm, lines the neighbors each lossy robot chose.
pub fn snapshots_svg(title: &str, shots: &[Snapshot]) -> String {
    let (cell, pad) = (300.0, 24.0);
    let all = shots.iter().flat_map(|s| s.ideal.iter().chain(&s.lossy));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-9);
    let scale = (cell - 2.0 * pad) / span;
    let width = cell * shots.len().max(1) as f64;
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\
         <rect width=\"{width}\" height=\"{h}\" fill=\"white\"/><text x=\"8\" y=\"16\">{t}</text>",
        h = cell + 30.0,
        t = escape(title)
    );
    for (k, shot) in shots.iter().enumerate() {
        let ox = k as f64 * cell;
        let p = |(x, y): (f64, f64)| (ox + pad + (x - x0) * scale, 30.0 + cell - pad - (y - y0) * scale);
        let _ = write!(s, "<rect x=\"{:.1}\" y=\"30\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#ccc\"/><text x=\"{:.1}\" y=\"46\">step {}</text>", ox + 2.0, cell - 4.0, cell - 4.0, ox + 8.0, shot.step);
        for &(i, j) in &shot.edges {
            let (a, b) = (p(shot.lossy[i]), p(shot.lossy[j]));
            let _ = write!(
                s,
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{}\" stroke-opacity=\"0.6\"/>",
                a.0, a.1, b.0, b.1, COLOURS[1]
            );
        }
        for &q in &shot.ideal {
            let c = p(q);
            let _ = write!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"5\" fill=\"none\" stroke=\"{}\"/>",
                c.0, c.1, COLOURS[0]
            );
        }
        for &q in &shot.lossy {
            let c = p(q);
            let _ = write!(s, "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{}\"/>", c.0, c.1, COLOURS[1]);
        }
    }
    s.push_str("</svg>\n");
    s
}
