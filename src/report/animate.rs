//! `trace --animate FILE.html`: one trial as a page that plays it, self-contained (no network,
//! no library): the lossless twin (rings) and the lossy swarm (dots) at every step, each
//! robot's links to the two neighbors it chose, dashed where that step's packet was lost, a
//! bar of the lattice's target distance d_u, and l_α(t) beside it with the step marked; a
//! slider and a play button. Positions are in d_u, as trace's CSV has them; the drawing's
//! user units are d_u with y negated (SVG's y points down), so a dot's (cx, −cy) is the CSV's
//! (lossy_x, lossy_y) of its robot at the shown step. `FILE.html#step=50` opens at step 50.

use maud::{html, PreEscaped};
use std::fmt::Write;

/// One step of the trial.
pub struct TraceStep {
    pub step: usize,
    pub l_alpha: f64,
    pub ideal: Vec<(f64, f64)>,
    pub lossy: Vec<(f64, f64)>,
    /// (robot, neighbor, whether the neighbor's packet was lost at this step).
    pub links: Vec<(usize, usize, bool)>,
}

const STYLE: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;margin:1.5em;color:#222}\
#views{display:flex;flex-wrap:wrap;gap:1.5em;align-items:flex-start}\
#swarm{width:min(90vw,560px);height:min(90vw,560px);border:1px solid #ddd;background:#fff}\
#curve{width:min(90vw,420px);height:220px;border:1px solid #ddd;background:#fff}\
#controls{margin:1em 0;display:flex;gap:1em;align-items:center}#step{width:min(70vw,480px)}\
.ideal{fill:none;stroke:#0072b2;stroke-width:.04}.lossy{fill:#d55e00}.link{stroke:#555;stroke-width:.025}\
.lost{stroke:#d55e00;stroke-dasharray:.12 .08}.muted{color:#666;font-size:13px}";

/// What the page runs: shows a step (the slider's, or the player's) by moving the drawing's
/// elements, which are made once.
const SCRIPT: &str = r#"
const D = JSON.parse(document.getElementById('trial').textContent);
const NS = 'http://www.w3.org/2000/svg';
const svg = document.getElementById('swarm'), links = document.getElementById('links');
const make = (tag, cls, parent) => { const e = document.createElementNS(NS, tag); e.setAttribute('class', cls); parent.appendChild(e); return e; };
const n = D.frames[0].lossy.length;
const rings = [], dots = [], lines = [];
for (let i = 0; i < n; i++) {
  const r = make('circle', 'ideal', svg); r.setAttribute('r', 0.14); rings.push(r);
}
for (let i = 0; i < 2 * n; i++) lines.push(make('line', 'link', links));
for (let i = 0; i < n; i++) {
  const d = make('circle', 'lossy', svg); d.setAttribute('r', 0.09); d.dataset.robot = i; dots.push(d);
}
const slider = document.getElementById('step'), label = document.getElementById('label');
const marker = document.getElementById('marker');
function show(k) {
  const f = D.frames[k];
  f.ideal.forEach((p, i) => { rings[i].setAttribute('cx', p[0]); rings[i].setAttribute('cy', -p[1]); });
  f.lossy.forEach((p, i) => { dots[i].setAttribute('cx', p[0]); dots[i].setAttribute('cy', -p[1]); });
  lines.forEach((l, m) => {
    const e = f.links[m];
    l.style.display = e ? '' : 'none';
    if (!e) return;
    const a = f.lossy[e[0]], b = f.lossy[e[1]];
    l.setAttribute('x1', a[0]); l.setAttribute('y1', -a[1]); l.setAttribute('x2', b[0]); l.setAttribute('y2', -b[1]);
    l.setAttribute('class', e[2] ? 'link lost' : 'link');
  });
  marker.setAttribute('cx', D.cx(f.step)); marker.setAttribute('cy', D.cy(f.l));
  label.textContent = `step ${f.step} (t = ${(f.step * D.dt).toFixed(2)} s), l_α = ${f.l.toPrecision(4)} d_u, ` +
    `${f.links.filter(e => e[2]).length} of ${f.links.length} neighbor links lost`;
  slider.value = k;
}
D.cx = s => 40 + 370 * s / Math.max(1, D.frames[D.frames.length - 1].step);
D.cy = l => 200 - 180 * l / D.lmax;
slider.addEventListener('input', () => show(+slider.value));
let timer = null;
const play = document.getElementById('play');
play.addEventListener('click', () => {
  if (timer) { clearInterval(timer); timer = null; play.textContent = 'Play'; return; }
  if (+slider.value >= D.frames.length - 1) show(0);
  play.textContent = 'Pause';
  timer = setInterval(() => {
    const k = +slider.value + 1;
    if (k >= D.frames.length) { clearInterval(timer); timer = null; play.textContent = 'Play'; return; }
    show(k);
  }, 60);
});
// A link to a step: FILE.html#step=50 opens at step 50.
const asked = location.hash.match(/step=(\d+)/);
show(asked ? Math.min(+asked[1], D.frames.length - 1) : 0);
"#;

/// A number for the page's data: f32's shortest text (the drawing needs no more).
fn short(x: f64) -> String {
    format!("{}", x as f32)
}

/// The trial's frames as the page's JSON.
fn data(frames: &[TraceStep], dt: f64) -> String {
    let mut out = String::new();
    let lmax = frames.iter().map(|f| f.l_alpha).fold(0.0f64, f64::max).max(1e-9);
    let _ = write!(out, "{{\"dt\":{},\"lmax\":{},\"frames\":[", short(dt), short(lmax));
    for (k, f) in frames.iter().enumerate() {
        let pts = |v: &[(f64, f64)]| v.iter().map(|p| format!("[{},{}]", short(p.0), short(p.1))).collect::<Vec<_>>();
        let links: Vec<String> = f.links.iter().map(|&(a, b, lost)| format!("[{a},{b},{}]", u8::from(lost))).collect();
        let _ = write!(
            out,
            "{}{{\"step\":{},\"l\":{},\"ideal\":[{}],\"lossy\":[{}],\"links\":[{}]}}",
            if k > 0 { "," } else { "" },
            f.step,
            short(f.l_alpha),
            pts(&f.ideal).join(","),
            pts(&f.lossy).join(","),
            links.join(",")
        );
    }
    out.push_str("]}");
    out
}

/// The drawing's view box, in d_u (y negated): the lossless twin's extent at every step with a
/// margin, so that the formation fills it and a lossy swarm that runs away leaves it.
fn view_box(frames: &[TraceStep]) -> String {
    let pts = frames.iter().flat_map(|f| &f.ideal);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(-y), y1.max(-y));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let side = (x1 - x0).max(y1 - y0) + 2.0;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    format!("{} {} {side} {side}", cx - side / 2.0, cy - side / 2.0)
}

/// The page of one trial: `title` names it, `frames` are its steps, `dt` the sampling time.
pub fn page(title: &str, frames: &[TraceStep], dt: f64) -> String {
    let vb = view_box(frames);
    let parts: Vec<f64> = vb.split(' ').map(|v| v.parse().unwrap_or(0.0)).collect();
    // The scale bar: d_u, the lattice's target distance, at the view's lower left.
    let (bx, by) = (parts[0] + 0.5, parts[1] + parts[3] - 0.5);
    let lmax = frames.iter().map(|f| f.l_alpha).fold(0.0f64, f64::max);
    let last = frames.last().map_or(0, |f| f.step);
    // The curve's axes as the script's D.cx and D.cy draw the marker on them.
    let (sx, sy) = (last.max(1) as f64, lmax.max(1e-9));
    let curve: Vec<String> = frames
        .iter()
        .map(|f| format!("{:.1},{:.1}", 40.0 + 370.0 * f.step as f64 / sx, 200.0 - 180.0 * f.l_alpha / sy))
        .collect();
    let body = html! {
                h1 style="font-size:20px" { (title) }
                div #views {
                    svg #swarm viewBox=(vb) role="img" aria-label="the swarm at the shown step" {
                        g #links {}
                        line x1=(bx) y1=(by) x2=(bx + 1.0) y2=(by) stroke="#222" stroke-width="0.05" {}
                        text x=(bx) y=(by - 0.12) font-size="0.2" { "d_u, the target distance" }
                    }
                    svg #curve viewBox="0 0 420 220" role="img" aria-label="l_α against the step" {
                        line x1="40" y1="200" x2="410" y2="200" stroke="#999" {}
                        line x1="40" y1="20" x2="40" y2="200" stroke="#999" {}
                        text x="44" y="16" font-size="12" { "l_α (d_u), max " (crate::report::page::num(lmax)) }
                        text x="410" y="216" font-size="12" text-anchor="end" { "step " (last) }
                        polyline points=(curve.join(" ")) fill="none" stroke="#d55e00" stroke-width="1.5" {}
                        circle #marker r="4" fill="#222" {}
                    }
                }
                div #controls {
                    button #play type="button" { "Play" }
                    input #step type="range" min="0" max=(frames.len().saturating_sub(1)) value="0" aria-label="step";
                    span #label {}
                }
                p.muted {
                    "Rings: the lossless twin; dots: the lossy swarm; lines: each lossy robot's two chosen neighbors, \
                     dashed where that step's packet from the neighbor was lost (the robot moved on its concealed \
                     estimate). Positions in d_u, as trace's CSV. Made by swarmplc " (env!("CARGO_PKG_VERSION")) "."
                }
                script #trial type="application/json" { (PreEscaped(data(frames, dt).replace("</", "<\\/"))) }
                script { (PreEscaped(SCRIPT)) }
    };
    crate::report::page::document(title, STYLE, body)
}
