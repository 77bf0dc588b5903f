//! Figures on plotters: a `Figure` is a grid of `Panel`s with one legend. Every scheme keeps
//! one colour, line pattern and marker in every figure (`style_of`, from the scheme registry); a y axis turns
//! logarithmic when its positive values span more than two decades, and says so; tick labels
//! switch to scientific notation where plain digits would run long, and the label areas are
//! sized to them; the end of every line carries its name, spread apart where curves nearly
//! coincide; the legend lists the series by their final value and names what the bands are.
//! Text is measured with DejaVu Sans, which the binary carries (`render` draws with it too).

use crate::model::scheme::Scheme;
pub use crate::model::scheme::{Dash, Marker};
use crate::report::animate::TraceStep;
pub use crate::spec::report::Look;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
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

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    pub colour: RGBColor,
    pub dash: Dash,
    pub marker: Marker,
}

/// A scheme's style in every figure (model::scheme's registry).
pub fn style_of(s: Scheme) -> Style {
    let st = s.style();
    Style { colour: RGBColor(st.rgb[0], st.rgb[1], st.rgb[2]), dash: st.dash, marker: st.marker }
}

/// One line: points (x, y) and optionally a band (x, low, high) beneath it. A point whose y is
/// not finite was not measured: the line and band stop there and resume after it.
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
    /// Too few x values for a line to mean anything: markers with their intervals as bars,
    /// side by side, within a padded frame.
    pub discrete: bool,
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
            discrete: false,
        }
    }

    /// A y axis that scales itself (not a fixed range, not a heat map or strip).
    fn scales_itself(&self) -> bool {
        self.cells.is_empty() && !self.strip && !matches!(self.y, YScale::Fixed(..))
    }
}

/// Rows of panels with a shared legend and a note under it. A row of strips is shorter.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Drawn on screen only: in a paper the caption carries it.
    pub title: String,
    pub rows: Vec<Vec<Panel>>,
    /// What the bands are, or other text the legend needs ("" for none; screen only).
    pub note: String,
}

/// What a piece of text is, for its size.
#[derive(Clone, Copy)]
enum Text {
    Tick,
    Axis,
    PanelTitle,
    Title,
    Legend,
    Note,
}

/// A look's fixed sizes, in its units (pixels on screen, points on paper).
pub struct Sizes {
    /// A strip beneath a panel.
    strip_h: u32,
    /// Room beside the panels for the legend (none on paper: it goes beneath them).
    legend_w: u32,
    title_h: u32,
    line_w: u32,
    /// Pixels per unit of the PNG copy: twice the screen's pixels, 300 dpi of the paper's points.
    pub png_scale: f32,
    /// The PNG copy's dots per inch, recorded in the file (none for a screen figure).
    pub png_dpi: Option<u32>,
}

const SCREEN: Sizes = Sizes { strip_h: 150, legend_w: 190, title_h: 36, line_w: 2, png_scale: 2.0, png_dpi: None };
const PAPER: Sizes =
    Sizes { strip_h: 72, legend_w: 0, title_h: 0, line_w: 1, png_scale: 300.0 / 72.0, png_dpi: Some(300) };

/// A paper figure's width at most (7.16 in, an IEEE page's two columns).
pub const PAPER_MAX_W: u32 = 516;
/// One IEEE column (3.5 in).
pub const PAPER_PANEL_W: u32 = 252;

impl Look {
    /// Text size as plotters takes it: a whole number, of which its SVG writes a font-size of
    /// size / 1.24 (so a paper's 7 pt is 9: 7.26 pt).
    fn font(self, t: Text) -> f64 {
        let pt = match (self, t) {
            (Look::Screen, Text::Tick) => return 12.0,
            (Look::Screen, Text::Axis | Text::Legend) => return 13.0,
            (Look::Screen, Text::PanelTitle) => return 15.0,
            (Look::Screen, Text::Title) => return 17.0,
            (Look::Screen, Text::Note) => return 11.0,
            (Look::Paper, Text::Tick | Text::Note) => 7.0,
            (Look::Paper, Text::Axis | Text::PanelTitle | Text::Legend) => 8.0,
            (Look::Paper, Text::Title) => 9.0,
        };
        (pt * 1.24f64).ceil()
    }

    fn style(self, t: Text, colour: &RGBColor) -> TextStyle<'static> {
        (FONT, self.font(t)).into_font().color(colour)
    }

    /// A length given in screen pixels, in this look's units.
    fn len(self, px: i32) -> i32 {
        match self {
            Look::Screen => px,
            Look::Paper => ((px as f64 * 0.6).round() as i32).max(1),
        }
    }

    /// A main panel's width and height in a figure `cols` panels wide.
    fn panel(self, cols: u32) -> (u32, u32) {
        match self {
            Look::Screen => (460, 330),
            Look::Paper => {
                let w = if cols <= 1 { PAPER_PANEL_W } else { PAPER_PANEL_W.min(PAPER_MAX_W / cols) };
                (w, ((w as f64 * 0.72) as u32).max(140))
            }
        }
    }

    /// Its fixed sizes.
    pub fn sizes(self) -> &'static Sizes {
        match self {
            Look::Screen => &SCREEN,
            Look::Paper => &PAPER,
        }
    }
}

const FONT: &str = "sans-serif";

/// 10 to the power `e` as a paper sets it: "10⁻²" (superscripts, which DejaVu Sans has).
pub fn decade(e: i64) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let digits: String = e.unsigned_abs().to_string().bytes().map(|b| SUP[(b - b'0') as usize]).collect();
    format!("10{}{digits}", if e < 0 { "⁻" } else { "" })
}

/// A tick label: plain digits where they stay short, else a mantissa times a power of ten
/// ("2.5×10⁻⁴", "10⁻²").
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m.abs() - 1.0).abs() < 1e-9 {
            format!("{}{}", if v < 0.0 { "−" } else { "" }, decade(e.into()))
        } else {
            format!("{m:.1}×{}", decade(e.into())).replace('-', "−")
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

/// Positive finite values' (min, max); (inf, 0) when there are none.
fn positive_span(vs: impl Iterator<Item = f64>) -> (f64, f64) {
    vs.filter(|v| v.is_finite() && *v > 0.0).fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)))
}

impl Axis {
    /// Whether (x, y) pairs call for a log axis under `scale`: positive values over more than
    /// two decades.
    fn wants_log(values: impl Iterator<Item = (f64, f64)>, scale: YScale) -> bool {
        let from = match scale {
            YScale::Fixed(..) => return false,
            YScale::Auto => f64::NEG_INFINITY,
            YScale::AutoFrom(x) => x,
        };
        let (lo, hi) = positive_span(values.filter(|q| q.0 >= from).map(|q| q.1));
        hi > 0.0 && hi / lo > 100.0
    }

    /// From (x, y) pairs, logarithmic where `log` says (and some value is positive).
    fn of(values: impl Iterator<Item = (f64, f64)> + Clone, scale: YScale, log: bool) -> Axis {
        if let YScale::Fixed(lo, hi) = scale {
            return Axis { log: false, lo, hi };
        }
        let (min_pos, max_pos) = positive_span(values.clone().map(|q| q.1));
        if log && max_pos > 0.0 {
            let (lo, hi) = (min_pos.log10().floor(), max_pos.log10().ceil());
            return Axis { log: true, lo, hi: if hi > lo { hi } else { lo + 1.0 } };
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
            decade(p.round() as i64)
        } else {
            String::new()
        }
    }

    /// Width of the widest tick label, in the look's units.
    fn label_width(&self, look: Look) -> u32 {
        let samples = [self.lo, self.hi, (self.lo + self.hi) / 2.0, self.lo + (self.hi - self.lo) * 0.1];
        let labels = samples.iter().map(|&v| if self.log { self.label(v.round()) } else { tick(v) });
        labels.map(|l| text_width(look, Text::Tick, &l)).max().unwrap_or(10) + look.len(12) as u32
    }
}

/// The width of `s` in the carried font at the size of `t`.
fn text_width(look: Look, t: Text, s: &str) -> u32 {
    let font = (FONT, look.font(t)).into_font();
    font.box_size(s).map(|b| b.0).unwrap_or(s.chars().count() as u32 * look.font(t) as u32 / 2)
}

fn shape(m: Marker, c: (i32, i32), r: i32) -> Vec<(i32, i32)> {
    let (x, y) = c;
    match m {
        Marker::Square => vec![(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)],
        Marker::Triangle => vec![(x, y - r - 1), (x + r + 1, y + r), (x - r - 1, y + r)],
        Marker::TriangleDown => vec![(x, y + r + 1), (x + r + 1, y - r), (x - r - 1, y - r)],
        Marker::Diamond => vec![(x, y - r - 1), (x + r + 1, y), (x, y + r + 1), (x - r - 1, y)],
        Marker::Star => (0..10)
            .map(|k| {
                let a = std::f64::consts::PI * (k as f64 / 5.0 - 0.5);
                let rr = if k % 2 == 0 { r as f64 + 1.5 } else { r as f64 / 2.0 };
                (x + (rr * a.cos()).round() as i32, y + (rr * a.sin()).round() as i32)
            })
            .collect(),
        Marker::Circle | Marker::Cross | Marker::Plus => Vec::new(),
    }
}

/// Draws a marker at pixel `c` on `area`.
fn marker(area: &Area, look: Look, m: Marker, c: (i32, i32), colour: RGBColor) -> Fallible {
    let (x, y) = c;
    let r = look.len(4);
    let stroke = ShapeStyle::from(&colour).stroke_width(look.sizes().line_w);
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
        _ => area.draw(&Polygon::new(shape(m, c, r), colour.filled()))?,
    }
    Ok(())
}

/// Draws a line through pixel points in a style (dashes are cut along the path).
fn line(area: &Area, look: Look, pts: &[(i32, i32)], style: &Style) -> Fallible {
    let stroke = ShapeStyle::from(&style.colour).stroke_width(look.sizes().line_w);
    let (on, off) = match style.dash {
        Dash::Solid => return Ok(area.draw(&PathElement::new(pts.to_vec(), stroke))?),
        Dash::Dashed => (9.0, 5.0),
        Dash::Dotted => (2.5, 4.0),
    };
    let k = look.len(100) as f64 / 100.0;
    let (on, off) = (on * k, off * k);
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

/// The distinct values of `items` in first-seen order.
fn distinct<'a>(items: impl Iterator<Item = &'a String>) -> Vec<&'a String> {
    items.fold(Vec::new(), |mut v, r| {
        if !v.contains(&r) {
            v.push(r);
        }
        v
    })
}

/// The sign a heat map cell shows beside its colour, so that the direction reads in greyscale
/// too: ▲ where the row's scheme is better (P > 0.5), ▼ where worse, none at 0.50.
pub fn direction(v: f64) -> &'static str {
    if v >= 0.505 {
        "▲"
    } else if v <= 0.495 {
        "▼"
    } else {
        ""
    }
}

fn draw_heat(area: &Area, look: Look, p: &Panel) -> Fallible {
    let rows = distinct(p.cells.iter().map(|c| &c.0));
    let cols = distinct(p.cells.iter().map(|c| &c.1));
    let (w, h) = area.dim_in_pixel();
    let left = rows.iter().map(|r| text_width(look, Text::Tick, r)).max().unwrap_or(0) as i32 + look.len(12);
    // The title, the y label beneath it, the cells, their column labels, the x label.
    let label_y = look.len(6) + look.font(Text::PanelTitle) as i32 + look.len(3);
    let top = label_y + look.font(Text::Axis) as i32 + look.len(6);
    let bottom = look.font(Text::Tick) as i32 + look.font(Text::Axis) as i32 + look.len(16);
    let cw = ((w as i32 - left - look.len(10)) / cols.len().max(1) as i32).max(1);
    let ch = ((h as i32 - top - bottom) / rows.len().max(1) as i32).max(1);
    let gap = if cw > 6 && ch > 6 { look.len(2) } else { 0 };
    let centred = |t: Text, colour: &RGBColor| look.style(t, colour).pos(Pos::new(HPos::Center, VPos::Center));
    area.draw_text(
        &p.title,
        &look.style(Text::PanelTitle, &BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
        (w as i32 / 2, look.len(6)),
    )?;
    // A number fits where a cell is wide enough for "0.00▲"; the sign alone in smaller cells.
    let tick_w = text_width(look, Text::Tick, "0.00▲") as i32;
    let tick_h = look.font(Text::Tick) as i32;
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
        area.draw(&Rectangle::new([(x0, y0), (x0 + cw - gap, y0 + ch - gap)], colour.filled()))?;
        let ink = if t.abs() > 0.6 { WHITE } else { BLACK };
        let text = if r == c {
            "·".to_string()
        } else if cw >= tick_w + 2 && ch >= tick_h {
            format!("{v:.2}{}", direction(*v))
        } else if cw >= tick_h && ch >= tick_h {
            direction(*v).to_string()
        } else {
            String::new()
        };
        if !text.is_empty() {
            area.draw_text(&text, &centred(Text::Tick, &ink), (x0 + cw / 2, y0 + ch / 2))?;
        }
    }
    // Row and column labels, thinned where they would overlap.
    let every = |room: i32, need: i32| ((need + look.len(4)) / room.max(1) + 1) as usize;
    let row_every = every(ch, tick_h);
    for (i, r) in rows.iter().enumerate().filter(|(i, _)| i % row_every == 0) {
        let y = top + i as i32 * ch + ch / 2;
        area.draw_text(
            r,
            &look.style(Text::Tick, &BLACK).pos(Pos::new(HPos::Right, VPos::Center)),
            (left - look.len(6), y),
        )?;
    }
    let widest = cols.iter().map(|c| text_width(look, Text::Tick, c)).max().unwrap_or(0) as i32;
    let col_every = every(cw, widest);
    for (j, c) in cols.iter().enumerate().filter(|(j, _)| j % col_every == 0) {
        let x = left + j as i32 * cw + cw / 2;
        let font = look.style(Text::Tick, &BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        area.draw_text(c, &font, (x, top + rows.len() as i32 * ch + look.len(4)))?;
    }
    let corner = look.style(Text::Axis, &BLACK).pos(Pos::new(HPos::Left, VPos::Top));
    area.draw_text(&p.y_label, &corner, (look.len(4), label_y))?;
    let foot = look.style(Text::Axis, &BLACK).pos(Pos::new(HPos::Center, VPos::Bottom));
    area.draw_text(&p.x_label, &foot, (w as i32 / 2, h as i32 - look.len(4)))?;
    Ok(())
}

/// Margins every line panel of a figure shares, so that their axes line up, and the figure's
/// one kind of y axis.
#[derive(Clone, Copy)]
struct Frame {
    look: Look,
    /// Width of the y tick labels and title.
    y_area: u32,
    /// Room right of the plot for the lines' names.
    label_room: u32,
    /// Every self-scaling y axis of the figure is logarithmic.
    y_log: bool,
}

impl Frame {
    fn of<'a>(look: Look, panels: impl Iterator<Item = &'a Panel> + Clone, y_log: bool) -> Frame {
        let lines = panels.filter(|p| p.cells.is_empty());
        let y_area = lines.clone().map(|p| p.y_axis(y_log).label_width(look) + look.len(20) as u32).max().unwrap_or(40);
        let names = lines
            .filter(|p| !p.scatter && !p.discrete)
            .flat_map(|p| p.series.iter().map(|s| text_width(look, Text::Tick, &s.label) + look.len(18) as u32));
        let label_room = match look {
            // On paper the legend beneath names the lines.
            Look::Paper => look.len(14) as u32,
            Look::Screen => names.max().unwrap_or(0).max(10),
        };
        Frame { look, y_area, label_room, y_log }
    }
}

impl Panel {
    fn values(&self) -> impl Iterator<Item = (f64, f64)> + Clone + '_ {
        let band = |b: &(f64, f64, f64)| [(b.0, b.1), (b.0, b.2)];
        self.series.iter().flat_map(move |s| s.points.iter().copied().chain(s.band.iter().flat_map(band)))
    }

    fn y_axis(&self, log: bool) -> Axis {
        Axis::of(self.values(), self.y, log && self.scales_itself())
    }
}

/// Names every point of a scatter beside it: right, left, above or below, the first place
/// that covers no other point or name (right when none is free).
fn name_points(root: &Area, look: Look, p: &Panel, to_px: &dyn Fn(f64, f64) -> Option<(i32, i32)>) -> Fallible {
    type Boxed = (i32, i32, i32, i32);
    let overlaps = |a: Boxed, b: Boxed| a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3;
    let points: Vec<((i32, i32), &Series)> =
        p.series.iter().flat_map(|s| s.points.iter().filter_map(|&(x, y)| to_px(x, y)).map(move |c| (c, s))).collect();
    let (m, pad) = (look.len(6), look.len(9));
    let mut taken: Vec<Boxed> = points.iter().map(|&((x, y), _)| (x - m, y - m, x + m, y + m)).collect();
    for &((x, y), s) in &points {
        let (w, h) = (text_width(look, Text::Tick, &s.label) as i32 + 2, look.font(Text::Tick) as i32 + 2);
        let places = [(x + pad, y - h / 2), (x - pad - w, y - h / 2), (x - w / 2, y - pad - h), (x - w / 2, y + pad)];
        let own = (x - m, y - m, x + m, y + m);
        let free = |&(l, t): &(i32, i32)| {
            let b = (l, t, l + w, t + h);
            taken.iter().filter(|&&o| o != own).all(|&o| !overlaps(b, o))
        };
        let (l, t) = places.iter().copied().find(|q| free(q)).unwrap_or(places[0]);
        taken.push((l, t, l + w, t + h));
        let font = look.style(Text::Tick, &s.style.colour).pos(Pos::new(HPos::Left, VPos::Top));
        root.draw_text(&s.label, &font, (l, t))?;
    }
    Ok(())
}

/// The runs of consecutive items that `f` maps to Some: a line or band breaks where a value is
/// missing, rather than bridging what was not measured.
fn runs<T, U>(items: &[T], f: impl Fn(&T) -> Option<U>) -> Vec<Vec<U>> {
    let mut out: Vec<Vec<U>> = vec![Vec::new()];
    for it in items {
        match f(it) {
            Some(u) => out.last_mut().expect("one run at least").push(u),
            None if out.last().is_some_and(|r| !r.is_empty()) => out.push(Vec::new()),
            None => {}
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn draw_panel(area: &Area, p: &Panel, frame: Frame) -> Fallible {
    let look = frame.look;
    if !p.cells.is_empty() {
        return draw_heat(area, look, p);
    }
    let xs =
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)).filter(|x| x.is_finite() && (!p.x_log || *x > 0.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !x0.is_finite() {
        area.draw_text(&format!("{}: no data", p.title), &look.style(Text::PanelTitle, &BLACK), (10, 20))?;
        return Ok(());
    }
    let zero = p.series.iter().all(|s| s.points.iter().all(|q| q.1 == 0.0));
    if p.x_log {
        (x0, x1) = (x0.log10(), x1.log10());
    }
    if x1 <= x0 {
        (x0, x1) = (x0 - 0.5, x0 + 0.5);
    }
    if p.scatter || p.discrete {
        // No point on the frame.
        let pad = if p.discrete { 0.15 } else { 0.08 } * (x1 - x0);
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    let xv = |x: f64| if p.x_log { x.log10() } else { x };
    let y = p.y_axis(frame.y_log);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, look.font(Text::PanelTitle)))
        .margin(look.len(6))
        .margin_right(frame.label_room)
        .x_label_area_size(match look {
            Look::Screen => 38,
            Look::Paper => 27,
        })
        .y_label_area_size(frame.y_area)
        .build_cartesian_2d(x0..x1, y.lo..y.hi)?;
    let y_desc = if y.log { format!("{} (log)", p.y_label) } else { p.y_label.clone() };
    let x_desc = if p.x_log { format!("{} (log)", p.x_label) } else { p.x_label.clone() };
    // The measured x values themselves, where there are few.
    let measured: Vec<f64> = {
        let mut v: Vec<f64> = p.series.iter().flat_map(|s| s.points.iter().map(|q| xv(q.0))).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let few = p.discrete && measured.len() <= 8;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(if few {
            0
        } else if p.x_log && x1 - x0 >= 2.0 {
            ((x1 - x0) * 2.0) as usize + 1
        } else {
            7
        })
        .y_labels(y.labels())
        // One light line per decade is plenty on a log axis, and between labels on paper.
        .y_max_light_lines(if y.log || look == Look::Paper { 1 } else { 5 })
        .x_max_light_lines(if p.x_log { 1 } else { 5 })
        .disable_x_mesh()
        .x_label_formatter(&|v| {
            if few {
                String::new()
            } else if !p.x_log {
                tick(*v)
            } else if x1 - x0 < 2.0 {
                // Under two decades every tick is labelled, to two significant digits.
                let x = 10f64.powf(*v);
                tick(format!("{x:.1e}").parse().unwrap_or(x))
            } else if (v - v.round()).abs() < 1e-6 {
                decade(v.round() as i64)
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| y.label(*v))
        .label_style((FONT, look.font(Text::Tick)))
        .axis_desc_style((FONT, look.font(Text::Axis)))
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
    let root = area.strip_coord_spec();
    if few {
        // Ticks at the measured values only: no tick between them suggests a value there.
        let (_, bottom) = px_of(x0, y.lo);
        for &x in &measured {
            let (px, _) = px_of(x, y.lo);
            let label = tick(if p.x_log { 10f64.powf(x) } else { x });
            let font = look.style(Text::Tick, &BLACK).pos(Pos::new(HPos::Center, VPos::Top));
            root.draw(&PathElement::new(vec![(px, bottom), (px, bottom + look.len(5))], BLACK))?;
            root.draw_text(&label, &font, (px, bottom + look.len(8)))?;
        }
    }
    if p.discrete {
        draw_bars(&root, look, p, &to_px)?;
    } else {
        draw_lines(&root, plot, look, p, &y, &xv, &to_px)?;
    }
    if p.scatter {
        name_points(&root, look, p, &to_px)?;
    }
    if zero && !p.strip {
        // Say so, or a flat line on the axis reads as a drawing fault.
        let (cx, cy) = px_of((x0 + x1) / 2.0, (y.lo + y.hi) / 2.0);
        let font = look.style(Text::Axis, &RGBColor(90, 90, 90)).pos(Pos::new(HPos::Center, VPos::Center));
        root.draw_text("every value is 0", &font, (cx, cy))?;
    }
    if p.strip || p.scatter || p.discrete || look == Look::Paper {
        // A strip is too short for names (the legend and the panel above carry them); a scatter
        // names its points; bars and a paper figure leave it to the legend.
        return Ok(());
    }
    let (ex, bottom) = px_of(x1, y.lo);
    let mut ends: Vec<(i32, usize)> = p
        .series
        .iter()
        .enumerate()
        .filter_map(|(k, s)| s.points.iter().rev().find_map(|&(x, v)| to_px(x, v)).map(|c| (c.1, k)))
        .collect();
    spread(&mut ends, look.len(13), bottom + look.len(30));
    for (py, k) in ends {
        let s = &p.series[k];
        let font = look.style(Text::Tick, &s.style.colour).pos(Pos::new(HPos::Left, VPos::Center));
        root.draw_text(&s.label, &font, (ex + look.len(9), py))?;
    }
    Ok(())
}

type Plot<'a> = DrawingArea<SVGBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type ToPx<'a> = dyn Fn(f64, f64) -> Option<(i32, i32)> + 'a;

/// Lines with their bands, broken where a value is missing, and markers.
fn draw_lines(
    root: &Area,
    plot: &Plot,
    look: Look,
    p: &Panel,
    y: &Axis,
    xv: &dyn Fn(f64) -> f64,
    to_px: &ToPx,
) -> Fallible {
    // Bands first, faint, so the lines stay on top; only where the axis shows both ends (a log
    // axis cannot show 0).
    for s in &p.series {
        for run in runs(&s.band, |b| Some((xv(b.0), y.at(b.1)?, y.at(b.2)?))) {
            if run.len() > 1 {
                let outline = run.iter().map(|b| (b.0, b.2)).chain(run.iter().rev().map(|b| (b.0, b.1)));
                plot.draw(&Polygon::new(outline.collect::<Vec<_>>(), s.style.colour.mix(0.12).filled()))?;
            }
        }
    }
    for (k, s) in p.series.iter().enumerate() {
        let px: Vec<Vec<(i32, i32)>> = runs(&s.points, |&(x, v)| to_px(x, v));
        let n: usize = px.iter().map(Vec::len).sum();
        for run in px.iter().filter(|r| r.len() > 1) {
            line(root, look, run, &s.style)?;
        }
        // Markers every few points, offset per series so that they do not sit on each other.
        let every = (n / 7).max(1);
        for (i, &c) in px.iter().flatten().enumerate() {
            if n <= 24 || i % every == (k * every / p.series.len().max(1)) % every {
                marker(root, look, s.style.marker, c, s.style.colour)?;
            }
        }
    }
    Ok(())
}

/// Markers with their intervals as bars, the series of one x side by side.
fn draw_bars(root: &Area, look: Look, p: &Panel, to_px: &ToPx) -> Fallible {
    let n = p.series.len().max(1) as f64;
    let step = look.len(7) as f64;
    let cap = look.len(3);
    for (k, s) in p.series.iter().enumerate() {
        let dx = ((k as f64 - (n - 1.0) / 2.0) * step).round() as i32;
        let stroke = ShapeStyle::from(&s.style.colour).stroke_width(look.sizes().line_w);
        for b in &s.band {
            if let (Some(lo), Some(hi)) = (to_px(b.0, b.1), to_px(b.0, b.2)) {
                let x = lo.0 + dx;
                root.draw(&PathElement::new(vec![(x, lo.1), (x, hi.1)], stroke))?;
                for yy in [lo.1, hi.1] {
                    root.draw(&PathElement::new(vec![(x - cap, yy), (x + cap, yy)], stroke))?;
                }
            }
        }
        for &(x, v) in &s.points {
            if let Some(c) = to_px(x, v) {
                marker(root, look, s.style.marker, (c.0 + dx, c.1), s.style.colour)?;
            }
        }
    }
    Ok(())
}

/// Every series of the figure once, highest final value first: by the mean over panels of
/// its rank there (the series of one label share a rank), so that no one panel decides.
fn legend_order(f: &Figure) -> Vec<&Series> {
    let mut entries: Vec<(&Series, f64, usize)> = Vec::new();
    for p in f.rows.iter().flatten() {
        let last = |s: &Series| s.points.iter().rev().map(|q| q.1).find(|v| v.is_finite()).unwrap_or(f64::NEG_INFINITY);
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

/// A legend entry's sample line and marker, then its name, from (x, y).
fn legend_entry(area: &Area, look: Look, s: &Series, (x, y): (i32, i32)) -> Fallible {
    line(area, look, &[(x, y), (x + look.len(34), y)], &s.style)?;
    marker(area, look, s.style.marker, (x + look.len(17), y), s.style.colour)?;
    let font = look.style(Text::Legend, &BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    area.draw_text(&s.label, &font, (x + look.len(42), y))?;
    Ok(())
}

/// The legend beside the panels (screen): each series, then the note, wrapped.
fn draw_legend(area: &Area, look: Look, f: &Figure) -> Fallible {
    let seen = legend_order(f);
    let mut y = 14;
    if !seen.is_empty() {
        let how = if f.rows.iter().flatten().count() > 1 { "by final value, mean rank" } else { "by final value" };
        area.draw_text(how, &look.style(Text::Note, &RGBColor(90, 90, 90)), (10, y - 6))?;
        y += 14;
    }
    for s in seen {
        legend_entry(area, look, s, (10, y))?;
        y += 20;
    }
    y += 10;
    // The note, wrapped to the legend's width.
    let mut row = String::new();
    let note = look.style(Text::Note, &RGBColor(60, 60, 60));
    for word in f.note.split_whitespace() {
        if row.chars().count() + word.chars().count() > 26 {
            area.draw_text(&row, &note, (10, y))?;
            y += 14;
            row.clear();
        }
        if !row.is_empty() {
            row.push(' ');
        }
        row.push_str(word);
    }
    if !row.is_empty() {
        area.draw_text(&row, &note, (10, y))?;
    }
    Ok(())
}

/// The legend beneath the panels (paper): the entries in rows across the figure's width.
/// Returns each entry's (x, y) for a width `w`, and the height they take.
fn legend_rows(look: Look, f: &Figure, w: u32) -> (Vec<(i32, i32)>, u32) {
    let (row_h, pad) = (look.font(Text::Legend) as i32 + look.len(6), look.len(8));
    let (mut x, mut y, mut at) = (pad, row_h / 2 + look.len(4), Vec::new());
    for s in legend_order(f) {
        let entry = look.len(42) + text_width(look, Text::Legend, &s.label) as i32 + look.len(14);
        if x > pad && x + entry > w as i32 {
            (x, y) = (pad, y + row_h);
        }
        at.push((x, y));
        x += entry;
    }
    let h = if at.is_empty() { 0 } else { (y + row_h / 2 + look.len(4)) as u32 };
    (at, h)
}

impl Figure {
    /// Panels laid out `columns` to a row.
    pub fn grid(title: impl Into<String>, panels: Vec<Panel>, columns: usize, note: impl Into<String>) -> Figure {
        let rows = panels.chunks(columns.max(1)).map(|r| r.to_vec()).collect();
        Figure { title: title.into(), rows, note: note.into() }
    }

    fn row_height(look: Look, cols: u32, row: &[Panel]) -> u32 {
        if row.iter().all(|p| p.strip) {
            look.sizes().strip_h
        } else {
            look.panel(cols).1
        }
    }

    /// Its panels, strips not counted.
    pub fn panels(&self) -> usize {
        self.rows.iter().flatten().filter(|p| !p.strip).count()
    }

    fn columns(&self) -> u32 {
        self.rows.iter().map(Vec::len).max().unwrap_or(1).max(1) as u32
    }

    /// Whether its self-scaling y axes are logarithmic: one kind of axis for the whole figure,
    /// logarithmic where some panel's values span more than two decades.
    pub fn y_log(&self) -> bool {
        self.rows.iter().flatten().filter(|p| p.scales_itself()).any(|p| Axis::wants_log(p.values(), p.y))
    }

    /// The figure's size in the look's units (pixels on screen, points on paper).
    pub fn size(&self, look: Look) -> (u32, u32) {
        let (cols, z) = (self.columns(), look.sizes());
        let h: u32 = self.rows.iter().map(|r| Figure::row_height(look, cols, r)).sum();
        let w = cols * look.panel(cols).0;
        let legend_h = if z.legend_w == 0 { legend_rows(look, self, w).1 } else { 0 };
        (w + z.legend_w, z.title_h + h.max(z.strip_h) + legend_h)
    }

    /// The figure as a self-contained SVG document.
    pub fn svg(&self, look: Look) -> String {
        register_font();
        let (w, h) = self.size(look);
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
            self.draw(&root, look).expect("drawing into a string does not fail");
            root.present().expect("an SVG string");
        }
        filled_with_opacity(out)
    }

    fn draw(&self, root: &Area, look: Look) -> Fallible {
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        let (cols, z) = (self.columns(), look.sizes());
        let (top, rest) = root.split_vertically(z.title_h);
        if z.title_h > 0 {
            let title_font = look.style(Text::Title, &BLACK).pos(Pos::new(HPos::Center, VPos::Center));
            top.draw_text(&self.title, &title_font, ((w - z.legend_w) as i32 / 2, z.title_h as i32 / 2))?;
        }
        let (grid, legend) = rest.split_horizontally(w - z.legend_w);
        let frame = Frame::of(look, self.rows.iter().flatten(), self.y_log());
        let (panel_w, mut y) = (look.panel(cols).0, 0u32);
        for row in &self.rows {
            let rh = Figure::row_height(look, cols, row);
            for (c, p) in row.iter().enumerate() {
                draw_panel(&grid.clone().shrink((c as u32 * panel_w, y), (panel_w, rh)), p, frame)?;
            }
            y += rh;
        }
        if z.legend_w > 0 {
            return draw_legend(&legend, look, self);
        }
        let (at, _) = legend_rows(look, self, w);
        let below = grid.clone().shrink((0, y), (w, root.dim_in_pixel().1 - y));
        for (s, c) in legend_order(self).into_iter().zip(at) {
            legend_entry(&below, look, s, c)?;
        }
        Ok(())
    }
}

/// plotters writes a translucent shape's alpha as `opacity`, which makes each band a group of
/// its own that resvg renders into a layer and svg2pdf into a transparency group (layers were
/// a sixth of a report's time). Its polygons are fills only, never stroked, so the alpha of
/// the fill (`fill-opacity`) draws the same.
fn filled_with_opacity(svg: String) -> String {
    svg.replace("<polygon opacity=", "<polygon fill-opacity=")
}

/// Side-by-side formation snapshots on one shared, equal-aspect scale with axes in d_u:
/// hollow circles are the ideal twin, filled dots the lossy swarm, lines the neighbors each
/// lossy robot chose.
pub fn snapshots_svg(title: &str, shots: &[&TraceStep]) -> String {
    register_font();
    let all = shots.iter().flat_map(|s| s.ideal.iter().chain(&s.lossy)).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-9) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (cell, n, title_h) = (340u32, shots.len().max(1) as u32, Look::Screen.sizes().title_h);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (cell * n, cell + title_h)).into_drawing_area();
        let draw = || -> Fallible {
            root.fill(&WHITE)?;
            let (top, rest) = root.split_vertically(title_h);
            top.draw_text(
                title,
                &(FONT, 14).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
                (10, title_h as i32 / 2),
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
                for &(i, j, _) in &s.links {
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

#[cfg(test)]
mod tests {
    use super::{decade, filled_with_opacity, tick};
    use resvg::{tiny_skia, usvg};

    #[test]
    fn powers_of_ten_are_set_with_superscripts() {
        assert_eq!(decade(-2), "10⁻²");
        assert_eq!(decade(0), "10⁰");
        assert_eq!(decade(12), "10¹²");
        assert_eq!(tick(1e-4), "10⁻⁴");
        assert_eq!(tick(-1e-4), "−10⁻⁴");
        assert_eq!(tick(2.5e-4), "2.5×10⁻⁴");
        assert_eq!(tick(-3.2e7), "−3.2×10⁷");
        assert_eq!(tick(0.02), "0.02");
    }

    /// A band's polygon drawn with the fill's alpha gives the pixels the group's alpha gives,
    /// to within the rounding of compositing a layer.
    #[test]
    fn a_band_draws_the_same_with_the_alpha_of_its_fill() {
        let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="80" height="60"><rect x="0" y="0" width="80" height="60" fill="#FFFFFF"/><polygon opacity="0.12" fill="#E69F00" points="5,50 20,10 40,30 60,5 75,55 40,40"/><polygon opacity="0.12" fill="#56B4E9" points="0,30 80,20 80,45 0,58"/></svg>"##;
        let rewritten = filled_with_opacity(svg.to_string());
        assert!(!rewritten.contains(" opacity="), "{rewritten}");
        let draw = |s: &str| {
            let t = usvg::Tree::from_str(s, &usvg::Options::default()).unwrap();
            let mut p = tiny_skia::Pixmap::new(80, 60).unwrap();
            resvg::render(&t, tiny_skia::Transform::identity(), &mut p.as_mut());
            p.data().to_vec()
        };
        let (group, fill) = (draw(svg), draw(&rewritten));
        let tinted = group.chunks(4).filter(|p| p[..3] != [255, 255, 255]).count();
        assert!(tinted > 1500, "the bands draw ({tinted} pixels)");
        let most = group.iter().zip(&fill).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
        assert!(most <= 4, "a channel differs by {most}");
    }
}
