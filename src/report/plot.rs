//! Figures on plotters: a `Figure` is a grid of `Panel`s with one legend. Every scheme keeps
//! one colour, line pattern and marker in every figure (`style_of`); a y axis turns
//! logarithmic when its positive values span more than two decades, and says so; tick labels
//! switch to scientific notation where plain digits would run long, and the label areas are
//! sized to them; the end of every line carries its name, spread apart where curves nearly
//! coincide; the legend lists the series by their final value and names what the bands are.
//! Text is measured with DejaVu Sans, which the binary carries (`render` draws with it too).

use crate::model::scheme::Scheme;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::sync::Once;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Fallible = Result<(), Box<dyn std::error::Error>>;

/// Registers the carried font for plotters' text metrics (once per process).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic] {
            let bytes = match style {
                FontStyle::Bold => dejavu::sans::bold(),
                FontStyle::Italic => dejavu::sans::oblique(),
                _ => dejavu::sans::regular(),
            };
            if plotters::style::register_font("sans-serif", style, bytes).is_err() {
                panic!("DejaVu Sans is a valid font");
            }
        }
    });
}

/// How a line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// Marker shapes, drawn every few points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    TriangleDown,
    Cross,
    Plus,
    Star,
}

/// What a series looks like: the same for a scheme in every figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    pub colour: RGBColor,
    pub dash: Dash,
    pub marker: Marker,
}

/// Okabe and Ito's colour-blind-safe palette (yellow darkened to read on white), with a line
/// pattern and a marker each, so that schemes differ in greyscale too.
pub fn style_of(s: Scheme) -> Style {
    let (colour, dash, marker) = match s {
        Scheme::Zoh => (RGBColor(0, 0, 0), Dash::Solid, Marker::Circle),
        Scheme::Linear => (RGBColor(230, 159, 0), Dash::Dashed, Marker::Square),
        Scheme::Ee => (RGBColor(86, 180, 233), Dash::Solid, Marker::Triangle),
        Scheme::Eee => (RGBColor(0, 158, 115), Dash::Dashed, Marker::Diamond),
        Scheme::Eef => (RGBColor(213, 94, 0), Dash::Solid, Marker::TriangleDown),
        Scheme::Eeef => (RGBColor(204, 121, 167), Dash::Dashed, Marker::Cross),
        Scheme::Ekf => (RGBColor(0, 114, 178), Dash::Dotted, Marker::Plus),
        Scheme::KfCv => (RGBColor(140, 110, 0), Dash::Dotted, Marker::Star),
    };
    Style { colour, dash, marker }
}

/// One line: points (x, y) and optionally a band (x, low, high) beneath it.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub style: Style,
    pub points: Vec<(f64, f64)>,
    pub band: Vec<(f64, f64, f64)>,
}

/// How a y axis is scaled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YScale {
    /// Logarithmic when the positive values span more than two decades, else linear.
    Auto,
    /// As `Auto`, judged on the values at x ≥ this only (a curve rising from 0 at the first
    /// steps is no reason for a log axis); the range still holds every value.
    AutoFrom(f64),
    /// Linear over this range (fractions: 0 to 1).
    Fixed(f64, f64),
}

/// One plot of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub y: YScale,
    /// Logarithmic x (a threshold axis, say).
    pub x_log: bool,
    /// A heat map instead of lines: (row label, column label, value in [0, 1]).
    pub cells: Vec<(String, String, f64)>,
    /// Shorter than a main panel (a companion strip beneath it).
    pub strip: bool,
    /// Points, each named beside it, within a padded frame: no lines, no names at the end.
    pub scatter: bool,
}

impl Panel {
    pub fn lines(title: impl Into<String>, x_label: &str, y_label: &str, series: Vec<Series>) -> Panel {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            y: YScale::Auto,
            x_log: false,
            cells: Vec::new(),
            strip: false,
            scatter: false,
        }
    }
}

/// Rows of panels with a shared legend and a note under it. A row of strips is shorter.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub rows: Vec<Vec<Panel>>,
    /// What the bands are, or other text the legend needs ("" for none).
    pub note: String,
}

const PANEL_W: u32 = 460;
const PANEL_H: u32 = 330;
const STRIP_H: u32 = 150;
const LEGEND_W: u32 = 190;
const TITLE_H: u32 = 36;
const FONT: &str = "sans-serif";

/// A tick label: plain digits where they stay short, else a mantissa and exponent.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m.abs() - 1.0).abs() < 1e-9 {
            format!("{}1e{e}", if v < 0.0 { "−" } else { "" })
        } else {
            format!("{m:.1}e{e}").replace('-', "−")
        }
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.replace('-', "−")
    }
}

/// A y axis worked out from the data: the range in plot coordinates (log10 of the values on a
/// log axis) and how to show a plot coordinate.
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Axis {
    /// From (x, y) pairs.
    fn of(values: impl Iterator<Item = (f64, f64)> + Clone, scale: YScale) -> Axis {
        let from = match scale {
            YScale::Fixed(lo, hi) => return Axis { log: false, lo, hi },
            YScale::Auto => f64::NEG_INFINITY,
            YScale::AutoFrom(x) => x,
        };
        let span = |vs: &mut dyn Iterator<Item = f64>| {
            vs.filter(|v| v.is_finite() && *v > 0.0).fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)))
        };
        let (judged_min, judged_max) = span(&mut values.clone().filter(|q| q.0 >= from).map(|q| q.1));
        if judged_max > 0.0 && judged_max / judged_min > 100.0 {
            let (min_pos, max_pos) = span(&mut values.clone().map(|q| q.1));
            return Axis { log: true, lo: min_pos.log10().floor(), hi: max_pos.log10().ceil() };
        }
        let values = values.map(|q| q.1);
        let (lo, hi) =
            values.filter(|v| v.is_finite()).fold((0.0f64, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let hi = if hi > lo { hi } else { lo + 1.0 };
        Axis { log: false, lo, hi: hi + 0.05 * (hi - lo) }
    }

    /// A value in plot coordinates (None when a log axis cannot show it).
    fn at(&self, v: f64) -> Option<f64> {
        match (self.log, v.is_finite()) {
            (_, false) => None,
            (true, _) if v <= 0.0 => None,
            (true, _) => Some(v.log10()),
            (false, _) => Some(v),
        }
    }

    /// Labels to ask plotters for: on a log axis enough that every decade is one.
    fn labels(&self) -> usize {
        if self.log {
            ((self.hi - self.lo) * 2.0) as usize + 1
        } else {
            6
        }
    }

    /// Decades between labels on a log axis: at most about eight labels.
    fn decade_step(&self) -> i64 {
        ((self.hi - self.lo) / 8.0).ceil().max(1.0) as i64
    }

    /// A tick label; on a log axis only the decades have one (every `decade_step`th).
    fn label(&self, p: f64) -> String {
        if !self.log {
            tick(p)
        } else if (p - p.round()).abs() < 1e-6 && (p.round() as i64 - self.lo as i64) % self.decade_step() == 0 {
            format!("1e{}", p.round() as i64).replace('-', "−")
        } else {
            String::new()
        }
    }

    /// Width of the widest tick label, in pixels (12 px text).
    fn label_width(&self) -> u32 {
        let samples = [self.lo, self.hi, (self.lo + self.hi) / 2.0, self.lo + (self.hi - self.lo) * 0.1];
        let chars =
            samples.iter().map(|&v| if self.log { self.label(v.round()) } else { tick(v) }.chars().count()).max();
        chars.unwrap_or(2) as u32 * 8 + 12
    }
}

fn shape(m: Marker, c: (i32, i32)) -> Vec<(i32, i32)> {
    let (x, y) = c;
    let r = 4;
    match m {
        Marker::Square => vec![(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)],
        Marker::Triangle => vec![(x, y - r - 1), (x + r + 1, y + r), (x - r - 1, y + r)],
        Marker::TriangleDown => vec![(x, y + r + 1), (x + r + 1, y - r), (x - r - 1, y - r)],
        Marker::Diamond => vec![(x, y - r - 1), (x + r + 1, y), (x, y + r + 1), (x - r - 1, y)],
        Marker::Star => (0..10)
            .map(|k| {
                let a = std::f64::consts::PI * (k as f64 / 5.0 - 0.5);
                let rr = if k % 2 == 0 { r as f64 + 1.5 } else { 2.0 };
                (x + (rr * a.cos()).round() as i32, y + (rr * a.sin()).round() as i32)
            })
            .collect(),
        Marker::Circle | Marker::Cross | Marker::Plus => Vec::new(),
    }
}

/// Draws a marker at pixel `c` on `area`.
fn marker(area: &Area, m: Marker, c: (i32, i32), colour: RGBColor) -> Fallible {
    let (x, y) = c;
    let r = 4;
    let stroke = ShapeStyle::from(&colour).stroke_width(2);
    match m {
        Marker::Circle => area.draw(&Circle::new(c, r, colour.filled()))?,
        Marker::Cross => {
            area.draw(&PathElement::new(vec![(x - r, y - r), (x + r, y + r)], stroke))?;
            area.draw(&PathElement::new(vec![(x - r, y + r), (x + r, y - r)], stroke))?;
        }
        Marker::Plus => {
            area.draw(&PathElement::new(vec![(x - r - 1, y), (x + r + 1, y)], stroke))?;
            area.draw(&PathElement::new(vec![(x, y - r - 1), (x, y + r + 1)], stroke))?;
        }
        _ => area.draw(&Polygon::new(shape(m, c), colour.filled()))?,
    }
    Ok(())
}

/// Draws a line through pixel points in a style (dashes are cut along the path).
fn line(area: &Area, pts: &[(i32, i32)], style: &Style, width: u32) -> Fallible {
    let stroke = ShapeStyle::from(&style.colour).stroke_width(width);
    let (on, off) = match style.dash {
        Dash::Solid => return Ok(area.draw(&PathElement::new(pts.to_vec(), stroke))?),
        Dash::Dashed => (9.0, 5.0),
        Dash::Dotted => (2.5, 4.0),
    };
    // Walk the path and draw the "on" stretches.
    let (mut drawing, mut left, mut seg) = (true, on, vec![pts[0]]);
    for w in pts.windows(2) {
        let (a, b) = ((w[0].0 as f64, w[0].1 as f64), (w[1].0 as f64, w[1].1 as f64));
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut at = 0.0;
        while len - at > left {
            at += left;
            let p = ((a.0 + (b.0 - a.0) * at / len).round() as i32, (a.1 + (b.1 - a.1) * at / len).round() as i32);
            if drawing {
                seg.push(p);
                area.draw(&PathElement::new(std::mem::take(&mut seg), stroke))?;
            } else {
                seg = vec![p];
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= len - at;
        if drawing {
            seg.push(w[1]);
        }
    }
    if drawing && seg.len() > 1 {
        area.draw(&PathElement::new(seg, stroke))?;
    }
    Ok(())
}

/// Spreads label positions (pixel y, sorted or not) apart by at least `gap`, keeping their
/// order and none below `max`.
fn spread(ys: &mut [(i32, usize)], gap: i32, max: i32) {
    ys.sort();
    for k in 1..ys.len() {
        ys[k].0 = ys[k].0.max(ys[k - 1].0 + gap);
    }
    if let Some(last) = ys.last_mut() {
        last.0 = last.0.min(max);
    }
    for k in (0..ys.len().saturating_sub(1)).rev() {
        ys[k].0 = ys[k].0.min(ys[k + 1].0 - gap);
    }
}

fn draw_heat(area: &Area, p: &Panel) -> Fallible {
    let rows: Vec<&String> = p.cells.iter().map(|c| &c.0).fold(Vec::new(), |mut v, r| {
        if !v.contains(&r) {
            v.push(r);
        }
        v
    });
    let cols: Vec<&String> = p.cells.iter().map(|c| &c.1).fold(Vec::new(), |mut v, r| {
        if !v.contains(&r) {
            v.push(r);
        }
        v
    });
    let (w, h) = area.dim_in_pixel();
    let (left, top, bottom) = (70i32, 34i32, 48i32);
    let cw = (w as i32 - left - 10) / cols.len().max(1) as i32;
    let ch = (h as i32 - top - bottom) / rows.len().max(1) as i32;
    area.draw_text(
        &p.title,
        &(FONT, 15).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
        (w as i32 / 2, 6),
    )?;
    for (r, c, v) in &p.cells {
        let (i, j) = (
            rows.iter().position(|x| x == &r).unwrap_or(0) as i32,
            cols.iter().position(|x| x == &c).unwrap_or(0) as i32,
        );
        let (x0, y0) = (left + j * cw, top + i * ch);
        // White (0.5: no better than chance) to blue (A beats B) or vermillion (B beats A).
        let t = ((v - 0.5) * 2.0).clamp(-1.0, 1.0);
        let mix = |a: u8, b: u8, f: f64| (a as f64 + (b as f64 - a as f64) * f) as u8;
        let colour = if t >= 0.0 {
            RGBColor(mix(255, 0, t), mix(255, 114, t), mix(255, 178, t))
        } else {
            RGBColor(mix(255, 213, -t), mix(255, 94, -t), mix(255, 0, -t))
        };
        area.draw(&Rectangle::new([(x0, y0), (x0 + cw - 2, y0 + ch - 2)], colour.filled()))?;
        let ink = if t.abs() > 0.6 { WHITE } else { BLACK };
        let text = if r == c { "·".into() } else { format!("{v:.2}") };
        area.draw_text(
            &text,
            &(FONT, 12).into_font().color(&ink).pos(Pos::new(HPos::Center, VPos::Center)),
            (x0 + cw / 2, y0 + ch / 2),
        )?;
    }
    for (i, r) in rows.iter().enumerate() {
        let y = top + i as i32 * ch + ch / 2;
        area.draw_text(
            r,
            &(FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center)),
            (left - 6, y),
        )?;
    }
    for (j, c) in cols.iter().enumerate() {
        let x = left + j as i32 * cw + cw / 2;
        area.draw_text(
            c,
            &(FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
            (x, top + rows.len() as i32 * ch + 4),
        )?;
    }
    area.draw_text(&p.y_label, &(FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Top)), (4, 22))?;
    area.draw_text(
        &p.x_label,
        &(FONT, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Bottom)),
        (w as i32 / 2, h as i32 - 4),
    )?;
    Ok(())
}

/// Margins every line panel of a figure shares, so that their axes line up.
#[derive(Clone, Copy)]
struct Frame {
    /// Width of the y tick labels and title.
    y_area: u32,
    /// Room right of the plot for the lines' names.
    label_room: u32,
}

impl Frame {
    fn of<'a>(panels: impl Iterator<Item = &'a Panel> + Clone) -> Frame {
        let lines = panels.filter(|p| p.cells.is_empty());
        let y_area = lines.clone().map(|p| p.y_axis().label_width() + 18).max().unwrap_or(40);
        let names =
            lines.filter(|p| !p.scatter).flat_map(|p| p.series.iter().map(|s| s.label.chars().count() as u32 * 7 + 18));
        Frame { y_area, label_room: names.max().unwrap_or(0).max(10) }
    }
}

impl Panel {
    fn y_axis<'a>(&'a self) -> Axis {
        let bands = |s: &'a Series| s.band.iter().flat_map(|b| [(b.0, b.1), (b.0, b.2)]);
        let ys = self.series.iter().flat_map(|s| s.points.iter().copied().chain(bands(s)));
        Axis::of(ys, self.y)
    }
}

/// Names every point of a scatter beside it: right, left, above or below, the first place
/// that covers no other point or name (right when none is free).
fn name_points(root: &Area, p: &Panel, to_px: &dyn Fn(f64, f64) -> Option<(i32, i32)>) -> Fallible {
    type Boxed = (i32, i32, i32, i32);
    let overlaps = |a: Boxed, b: Boxed| a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3;
    let points: Vec<((i32, i32), &Series)> =
        p.series.iter().flat_map(|s| s.points.iter().filter_map(|&(x, y)| to_px(x, y)).map(move |c| (c, s))).collect();
    let mut taken: Vec<Boxed> = points.iter().map(|&((x, y), _)| (x - 6, y - 6, x + 6, y + 6)).collect();
    for &((x, y), s) in &points {
        let (w, h) = (s.label.chars().count() as i32 * 7 + 2, 14);
        let places = [(x + 9, y - h / 2), (x - 9 - w, y - h / 2), (x - w / 2, y - 8 - h), (x - w / 2, y + 8)];
        let own = (x - 6, y - 6, x + 6, y + 6);
        let free = |&(l, t): &(i32, i32)| {
            let b = (l, t, l + w, t + h);
            taken.iter().filter(|&&o| o != own).all(|&o| !overlaps(b, o))
        };
        let (l, t) = places.iter().copied().find(|q| free(q)).unwrap_or(places[0]);
        taken.push((l, t, l + w, t + h));
        let font = (FONT, 12).into_font().color(&s.style.colour).pos(Pos::new(HPos::Left, VPos::Top));
        root.draw_text(&s.label, &font, (l, t))?;
    }
    Ok(())
}

fn draw_panel(area: &Area, p: &Panel, frame: Frame) -> Fallible {
    if !p.cells.is_empty() {
        return draw_heat(area, p);
    }
    let xs =
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)).filter(|x| x.is_finite() && (!p.x_log || *x > 0.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !x0.is_finite() {
        area.draw_text(&format!("{}: no data", p.title), &(FONT, 14).into_font().color(&BLACK), (10, 20))?;
        return Ok(());
    }
    let zero = p.series.iter().all(|s| s.points.iter().all(|q| q.1 == 0.0));
    if p.x_log {
        (x0, x1) = (x0.log10(), x1.log10());
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if p.scatter {
        // No point on the frame.
        let pad = 0.08 * (x1 - x0);
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    let xv = |x: f64| if p.x_log { x.log10() } else { x };
    let y = p.y_axis();
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 15))
        .margin(6)
        .margin_right(frame.label_room)
        .x_label_area_size(38)
        .y_label_area_size(frame.y_area)
        .build_cartesian_2d(x0..x1, y.lo..y.hi)?;
    let y_desc = if y.log { format!("{} (log scale)", p.y_label) } else { p.y_label.clone() };
    let x_desc = if p.x_log { format!("{} (log scale)", p.x_label) } else { p.x_label.clone() };
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(if p.x_log && x1 - x0 >= 2.0 { ((x1 - x0) * 2.0) as usize + 1 } else { 7 })
        .y_labels(y.labels())
        // One light line per decade is plenty on a log axis.
        .y_max_light_lines(if y.log { 1 } else { 5 })
        .x_max_light_lines(if p.x_log { 1 } else { 5 })
        .x_label_formatter(&|v| {
            if !p.x_log {
                tick(*v)
            } else if x1 - x0 < 2.0 {
                // Under two decades every tick is labelled, to two significant digits.
                let x = 10f64.powf(*v);
                tick(format!("{x:.1e}").parse().unwrap_or(x))
            } else if (v - v.round()).abs() < 1e-6 {
                format!("1e{}", v.round() as i64).replace('-', "−")
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| y.label(*v))
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(220, 220, 220))
        .draw()?;
    let plot = chart.plotting_area();
    // Pixels relative to this panel's area, where the lines, markers and names are drawn.
    let base = area.get_base_pixel();
    let px_of = |x: f64, yy: f64| {
        let (bx, by) = chart.backend_coord(&(x, yy));
        (bx - base.0, by - base.1)
    };
    let to_px = |x: f64, v: f64| y.at(v).map(|yy| px_of(xv(x), yy));
    // Bands first, faint, so the lines stay on top.
    for s in &p.series {
        // Only where the axis shows both ends (a log axis cannot show 0).
        let shown: Vec<(f64, f64, f64)> =
            s.band.iter().filter_map(|b| Some((xv(b.0), y.at(b.1)?, y.at(b.2)?))).collect();
        if shown.len() > 1 {
            let outline = shown.iter().map(|b| (b.0, b.2)).chain(shown.iter().rev().map(|b| (b.0, b.1)));
            plot.draw(&Polygon::new(outline.collect::<Vec<_>>(), s.style.colour.mix(0.12).filled()))?;
        }
    }
    let root = area.strip_coord_spec();
    let mut ends: Vec<(i32, usize)> = Vec::new();
    for (k, s) in p.series.iter().enumerate() {
        let px: Vec<(i32, i32)> = s.points.iter().filter_map(|&(x, v)| to_px(x, v)).collect();
        if px.is_empty() {
            continue;
        }
        if px.len() > 1 {
            line(&root, &px, &s.style, 2)?;
        }
        // Markers every few points, offset per series so that they do not sit on each other.
        let every = (px.len() / 7).max(1);
        for (i, &c) in px.iter().enumerate() {
            if px.len() <= 24 || i % every == (k * every / p.series.len().max(1)) % every {
                marker(&root, s.style.marker, c, s.style.colour)?;
            }
        }
        ends.push((px.last().expect("not empty").1, k));
    }
    if p.scatter {
        name_points(&root, p, &to_px)?;
    }
    if zero && !p.strip {
        // Say so, or a flat line on the axis reads as a drawing fault.
        let (cx, cy) = px_of((x0 + x1) / 2.0, (y.lo + y.hi) / 2.0);
        let font = (FONT, 13).into_font().color(&RGBColor(90, 90, 90)).pos(Pos::new(HPos::Center, VPos::Center));
        root.draw_text("every value is 0", &font, (cx, cy))?;
    }
    if p.strip || p.scatter {
        // A strip is too short for names (the legend and the panel above carry them); a scatter
        // names its points.
        return Ok(());
    }
    let (ex, bottom) = px_of(x1, y.lo);
    spread(&mut ends, 13, bottom + 30);
    for (py, k) in ends {
        let s = &p.series[k];
        root.draw_text(
            &s.label,
            &(FONT, 12).into_font().color(&s.style.colour).pos(Pos::new(HPos::Left, VPos::Center)),
            (ex + 9, py),
        )?;
    }
    Ok(())
}

/// The legend: each series once (first panel's order of final values), then the note.
/// Every series of the figure once, highest final value first: by the mean over panels of
/// its rank there (the series of one label share a rank), so that no one panel decides.
fn legend_order(f: &Figure) -> Vec<&Series> {
    let mut entries: Vec<(&Series, f64, usize)> = Vec::new();
    for p in f.rows.iter().flatten() {
        let last = |s: &Series| s.points.last().map_or(f64::NEG_INFINITY, |q| q.1);
        for s in &p.series {
            let rank = p.series.iter().filter(|o| last(o) > last(s)).count() as f64;
            match entries.iter_mut().find(|e| e.0.label == s.label) {
                Some(e) => (e.1, e.2) = (e.1 + rank, e.2 + 1),
                None => entries.push((s, rank, 1)),
            }
        }
    }
    entries.sort_by(|a, b| (a.1 / a.2 as f64).total_cmp(&(b.1 / b.2 as f64)));
    entries.into_iter().map(|e| e.0).collect()
}

fn draw_legend(area: &Area, f: &Figure) -> Fallible {
    let seen = legend_order(f);
    let mut y = 14;
    if !seen.is_empty() {
        let how = if f.rows.iter().flatten().count() > 1 { "by final value, mean rank" } else { "by final value" };
        area.draw_text(how, &(FONT, 11).into_font().color(&RGBColor(90, 90, 90)), (10, y - 6))?;
        y += 14;
    }
    for s in seen {
        line(area, &[(10, y), (44, y)], &s.style, 2)?;
        marker(area, s.style.marker, (27, y), s.style.colour)?;
        area.draw_text(
            &s.label,
            &(FONT, 13).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
            (52, y),
        )?;
        y += 20;
    }
    y += 10;
    // The note, wrapped to the legend's width.
    let mut row = String::new();
    for word in f.note.split_whitespace() {
        if row.chars().count() + word.chars().count() > 26 {
            area.draw_text(&row, &(FONT, 11).into_font().color(&RGBColor(60, 60, 60)), (10, y))?;
            y += 14;
            row.clear();
        }
        if !row.is_empty() {
            row.push(' ');
        }
        row.push_str(word);
    }
    if !row.is_empty() {
        area.draw_text(&row, &(FONT, 11).into_font().color(&RGBColor(60, 60, 60)), (10, y))?;
    }
    Ok(())
}

impl Figure {
    /// Panels laid out `columns` to a row.
    pub fn grid(title: impl Into<String>, panels: Vec<Panel>, columns: usize, note: impl Into<String>) -> Figure {
        let rows = panels.chunks(columns.max(1)).map(|r| r.to_vec()).collect();
        Figure { title: title.into(), rows, note: note.into() }
    }

    fn row_height(row: &[Panel]) -> u32 {
        if row.iter().all(|p| p.strip) {
            STRIP_H
        } else {
            PANEL_H
        }
    }

    /// Its panels, strips not counted.
    pub fn panels(&self) -> usize {
        self.rows.iter().flatten().filter(|p| !p.strip).count()
    }

    /// The pixel size of the figure.
    pub fn size(&self) -> (u32, u32) {
        let cols = self.rows.iter().map(Vec::len).max().unwrap_or(1).max(1) as u32;
        let h: u32 = self.rows.iter().map(|r| Figure::row_height(r)).sum();
        (cols * PANEL_W + LEGEND_W, TITLE_H + h.max(STRIP_H))
    }

    /// The figure as a self-contained SVG document.
    pub fn svg(&self) -> String {
        register_font();
        let (w, h) = self.size();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
            self.draw(&root).expect("drawing into a string does not fail");
            root.present().expect("an SVG string");
        }
        out
    }

    fn draw(&self, root: &Area) -> Fallible {
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        let (top, rest) = root.split_vertically(TITLE_H);
        let title_font = (FONT, 17).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
        top.draw_text(&self.title, &title_font, ((w - LEGEND_W) as i32 / 2, TITLE_H as i32 / 2))?;
        let (grid, legend) = rest.split_horizontally(w - LEGEND_W);
        let frame = Frame::of(self.rows.iter().flatten());
        let mut y = 0u32;
        for row in &self.rows {
            let rh = Figure::row_height(row);
            for (c, p) in row.iter().enumerate() {
                draw_panel(&grid.clone().shrink((c as u32 * PANEL_W, y), (PANEL_W, rh)), p, frame)?;
            }
            y += rh;
        }
        draw_legend(&legend, self)
    }
}

/// The swarm at one step: ideal and lossy robots and the lossy robots' neighbor edges.
pub struct Snapshot {
    pub step: usize,
    pub ideal: Vec<(f64, f64)>,
    pub lossy: Vec<(f64, f64)>,
    pub edges: Vec<(usize, usize)>,
    /// l_α at this step.
    pub l_alpha: f64,
}

/// Side-by-side formation snapshots on one shared, equal-aspect scale with axes in d_u:
/// hollow circles are the ideal twin, filled dots the lossy swarm, lines the neighbors each
/// lossy robot chose.
pub fn snapshots_svg(title: &str, shots: &[Snapshot]) -> String {
    register_font();
    let all = shots.iter().flat_map(|s| s.ideal.iter().chain(&s.lossy)).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-9) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (cell, n) = (340u32, shots.len().max(1) as u32);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (cell * n, cell + TITLE_H)).into_drawing_area();
        let draw = || -> Fallible {
            root.fill(&WHITE)?;
            let (top, rest) = root.split_vertically(TITLE_H);
            top.draw_text(
                title,
                &(FONT, 14).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
                (10, TITLE_H as i32 / 2),
            )?;
            let panels = rest.split_evenly((1, n as usize));
            let (ideal, lossy) = (RGBColor(0, 114, 178), RGBColor(213, 94, 0));
            for (area, s) in panels.iter().zip(shots) {
                let mut chart = ChartBuilder::on(area)
                    .caption(format!("step {}, l_α = {}", s.step, tick(s.l_alpha)), (FONT, 13))
                    .margin(6)
                    .x_label_area_size(30)
                    .y_label_area_size(44)
                    .build_cartesian_2d(cx - span / 2.0..cx + span / 2.0, cy - span / 2.0..cy + span / 2.0)?;
                chart
                    .configure_mesh()
                    .x_desc("x (d_u)")
                    .y_desc("y (d_u)")
                    .x_labels(5)
                    .y_labels(5)
                    .x_label_formatter(&|v| tick(*v))
                    .y_label_formatter(&|v| tick(*v))
                    .label_style((FONT, 11))
                    .light_line_style(RGBColor(240, 240, 240))
                    .draw()?;
                for &(i, j) in &s.edges {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![s.lossy[i], s.lossy[j]],
                        lossy.mix(0.55),
                    )))?;
                }
                chart.draw_series(s.ideal.iter().map(|&p| Circle::new(p, 6, ideal.stroke_width(1))))?;
                chart.draw_series(s.lossy.iter().map(|&p| Circle::new(p, 3, lossy.filled())))?;
            }
            root.present()?;
            Ok(())
        };
        draw().expect("drawing into a string does not fail");
    }
    out
}
