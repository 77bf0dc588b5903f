//! `report.html` as a browser lays it out: headless Chromium at 1400 and 800 px wide, checked
//! for text glued together (a word absent from the system dictionary that is two words of it
//! run together, or punctuation without its space) and for a table wider than the page (one
//! inside a box that scrolls sideways fits when the box does). The
//! checker is first shown a page with both faults, so that it is known to catch them.
//! Needs `chromium-headless-shell` (or `chromium`) and `/usr/share/dict/words` (wamerican):
//! under CI=true their absence fails the test, elsewhere it is skipped with a notice.

mod common;
use common::{notice, stderr, swarmplc};
use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use swarmplc::model::scheme::Scheme;

const DICTIONARY: &str = "/usr/share/dict/words";

/// The project's words that no English dictionary has, besides the schemes' names.
const VOCABULARY: [&str; 16] = [
    "lossless", "lossy", "swarmplc", "wilcoxon", "holm", "iqm", "png", "svg", "pdf", "csv", "html", "readme", "toml",
    "dt", "philox", "rliable",
];

/// Runs in the page after load: what the checks need, as JSON in a <pre id="page-check">.
const PROBE: &str = r#"<script>
window.addEventListener('load', () => {
  const page = document.body.getBoundingClientRect();
  const wide = [...document.querySelectorAll('table')].filter(t => {
    const scrolls = ['auto', 'scroll'].includes(getComputedStyle(t.parentElement).overflowX);
    const box = scrolls ? t.parentElement : t;
    return box.getBoundingClientRect().right > page.right + 1;
  }).map(t => t.rows[0].innerText.slice(0, 60));
  const out = document.createElement('pre');
  out.id = 'page-check';
  out.textContent = JSON.stringify({
    overflow: document.documentElement.scrollWidth > window.innerWidth,
    wide: wide,
    text: document.body.innerText,
    answer: document.getElementById('answer')?.getBoundingClientRect().bottom ?? null,
  });
  document.body.appendChild(out);
});
</script>"#;

fn browser() -> Option<PathBuf> {
    ["chromium-headless-shell", "chromium", "chromium-browser", "google-chrome"].into_iter().find_map(|name| {
        std::env::var_os("PATH")?.to_str()?.split(':').map(|d| Path::new(d).join(name)).find(|p| p.is_file())
    })
}

/// The browser and the dictionary, or None (a skip) outside CI.
fn tools(test: &str) -> Option<(PathBuf, HashSet<String>)> {
    let found = browser().zip(fs::read_to_string(DICTIONARY).ok());
    match found {
        Some((b, words)) => {
            let mut dict: HashSet<String> = words.lines().map(|w| w.trim().to_lowercase()).collect();
            dict.extend(VOCABULARY.iter().map(|w| w.to_string()));
            dict.extend(Scheme::ALL.iter().flat_map(|s| s.name().split('-')).map(str::to_string));
            Some((b, dict))
        }
        None if std::env::var("CI").as_deref() == Ok("true") => {
            panic!("CI=true and no chromium-headless-shell or {DICTIONARY}: .ci/run installs them")
        }
        None => {
            notice(&format!("{test}: skipped: no headless Chromium or {DICTIONARY} here"));
            None
        }
    }
}

/// What the browser measured on `html` at `width` px.
struct Layout {
    overflow: bool,
    wide: Vec<String>,
    text: String,
    /// Where the answer block ends, px from the top (None: no answer).
    answer_bottom: Option<f64>,
}

fn lay_out(browser: &Path, html: &str, width: u32) -> Layout {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("page.html");
    fs::write(&file, html.replace("</body>", &format!("{PROBE}</body>"))).unwrap();
    let o = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"])
        .arg(format!("--window-size={width},1000"))
        .arg(format!("--user-data-dir={}", dir.path().join("profile").display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", file.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout);
    let start = dom.find("<pre id=\"page-check\">").unwrap_or_else(|| panic!("no probe output: {}", stderr(&o)));
    let body = &dom[start + "<pre id=\"page-check\">".len()..];
    let json = body[..body.find("</pre>").unwrap()].replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    Layout {
        overflow: v["overflow"].as_bool().unwrap(),
        wide: v["wide"].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect(),
        text: v["text"].as_str().unwrap().to_string(),
        answer_bottom: v["answer"].as_f64(),
    }
}

/// Words of `text` that are two dictionary words run together, and punctuation glued to the
/// next word ("Relative;packets", "twin.The").
fn glued(text: &str, dict: &HashSet<String>) -> Vec<String> {
    let known = |w: &str| {
        dict.contains(w)
            && (w.len() > 2 || ["a", "an", "as", "at", "by", "in", "is", "of", "on", "or", "to"].contains(&w))
    };
    let mut found: Vec<String> = text
        .split(|c: char| !c.is_ascii_alphabetic())
        .filter(|w| w.len() >= 4)
        .map(|w| w.to_lowercase())
        .filter(|w| !dict.contains(w) && (1..w.len()).any(|k| known(&w[..k]) && known(&w[k..])))
        .collect();
    let chars: Vec<char> = text.chars().collect();
    for w in chars.windows(3) {
        let (a, p, b) = (w[0], w[1], w[2]);
        let glue = a.is_ascii_lowercase()
            && (matches!(p, ';' | ',' | ':') && b.is_ascii_alphabetic() || p == '.' && b.is_ascii_uppercase());
        if glue {
            found.push(w.iter().collect());
        }
    }
    found.sort();
    found.dedup();
    found
}

/// Everything wrong with the page at `width`, in words (empty: nothing).
fn faults(browser: &Path, dict: &HashSet<String>, html: &str, width: u32) -> Vec<String> {
    let l = lay_out(browser, html, width);
    let mut out: Vec<String> = glued(&l.text, dict).into_iter().map(|g| format!("glued: {g:?}")).collect();
    out.extend(l.wide.iter().map(|t| format!("table wider than the page: {t:?}")));
    if l.overflow {
        out.push("the page scrolls sideways".into());
    }
    out
}

#[test]
fn the_checker_catches_glued_words_and_wide_tables() {
    let Some((browser, dict)) = tools("the_checker_catches_glued_words_and_wide_tables") else { return };
    let cells: String = (0..40).map(|k| format!("<td>column{k}value</td>")).collect();
    let bad = format!(
        "<!DOCTYPE html><html><body style=\"max-width:700px\"><p>The swarm keeps itslossless twin close; \
         frame Relative;packets arrive.</p><table><tr>{cells}</tr></table></body></html>"
    );
    let f = faults(&browser, &dict, &bad, 800);
    assert!(f.iter().any(|x| x.contains("itslossless")), "{f:?}");
    assert!(f.iter().any(|x| x.contains("e;p")), "{f:?}");
    assert!(f.iter().any(|x| x.starts_with("table wider")), "{f:?}");
    let good = "<!DOCTYPE html><html><body><p>The swarm keeps its lossless twin close.</p></body></html>";
    assert_eq!(faults(&browser, &dict, good, 800), Vec::<String>::new());
}

#[test]
fn the_report_reads_at_1400_and_800_px() {
    let Some((browser, dict)) = tools("the_report_reads_at_1400_and_800_px") else { return };
    let dir = tempfile::tempdir().unwrap();
    // Every scheme and a sweep: the widest tables the page has.
    let exp = "name = \"page\"\ntrials = 12\n[swarm]\nsteps = 30\n[channel]\nalpha = [0.2, 0.5]\n\
               [sweep]\nswarm.dt = [0.05, 0.1]\n";
    fs::write(dir.path().join("page.toml"), exp).unwrap();
    let o = swarmplc(dir.path(), &["run", "page.toml", "--quiet", "--backend", "cpu", "--bootstrap", "100"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = fs::read_to_string(dir.path().join("results/page/report.html")).unwrap();
    for width in [1400, 800] {
        assert_eq!(faults(&browser, &dict, &html, width), Vec::<String>::new(), "at {width} px");
    }
    // The answer (four points and α here) is on the first screen of a 1400 × 900 window.
    let bottom = lay_out(&browser, &html, 1400).answer_bottom.expect("no answer block");
    assert!(bottom <= FIRST_SCREEN, "the answer ends {bottom} px down, below the fold at {FIRST_SCREEN}");
}

/// The first screen's height at 1400 px wide: a laptop's 1400 × 900.
const FIRST_SCREEN: f64 = 900.0;

/// Runs in the animation after load: the shown step's robots as drawn, as JSON.
const DOTS: &str = r#"<script>
window.addEventListener('load', () => {
  const at = c => [+c.getAttribute('cx'), -c.getAttribute('cy')];
  const out = document.createElement('pre');
  out.id = 'page-check';
  out.textContent = JSON.stringify({
    lossy: [...document.querySelectorAll('circle.lossy')].map(at),
    ideal: [...document.querySelectorAll('circle.ideal')].map(at),
    dashed: document.querySelectorAll('line.lost').length,
    label: document.getElementById('label').textContent,
  });
  document.body.appendChild(out);
});
</script>"#;

#[test]
fn the_animation_draws_each_step_where_trace_put_it() {
    let Some((browser, _)) = tools("the_animation_draws_each_step_where_trace_put_it") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = ["trace", "--trial", "4", "--alpha", "0.5", "--scheme", "eef", "--out", "t.csv", "--animate", "t.html"];
    let o = swarmplc(d, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = fs::read_to_string(d.join("t.html")).unwrap();
    // Offline: no address but SVG's namespace name (an identifier, never fetched), no file it loads.
    let addresses = page.replace("http://www.w3.org/2000/svg", "");
    assert!(!addresses.contains("http") && !page.contains("src="), "not self-contained");
    let csv = fs::read_to_string(d.join("t.csv")).unwrap();
    let rows: Vec<Vec<f64>> =
        csv.lines().skip(1).map(|l| l.split(',').take(6).map(|v| v.parse().unwrap()).collect()).collect();
    fs::write(d.join("probe.html"), page.replace("</body>", &format!("{DOTS}</body>"))).unwrap();
    let mut shots = Vec::new();
    for step in [0usize, 150] {
        let url = format!("file://{}#step={step}", d.join("probe.html").display());
        let run = |extra: &[String]| {
            Command::new(&browser)
                .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1200,800"])
                .arg(format!("--user-data-dir={}", d.join(format!("profile{step}")).display()))
                .args(extra)
                .arg(&url)
                .output()
                .unwrap()
        };
        let dom = String::from_utf8_lossy(&run(&["--dump-dom".into()]).stdout).into_owned();
        let start = dom.find("<pre id=\"page-check\">").unwrap_or_else(|| panic!("no probe output at step {step}"));
        let body = &dom[start + "<pre id=\"page-check\">".len()..];
        let v: serde_json::Value = serde_json::from_str(&body[..body.find("</pre>").unwrap()]).unwrap();
        let drawn = |k: &str| -> Vec<(f64, f64)> {
            v[k].as_array().unwrap().iter().map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap())).collect()
        };
        // trace's CSV at this step: robot r's ideal (x, y) and lossy (x, y).
        let at: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] as usize == step).collect();
        assert_eq!(at.len(), 10);
        for (r, (lossy, ideal)) in at.iter().zip(drawn("lossy").into_iter().zip(drawn("ideal"))) {
            let near = |a: f64, b: f64| (a - b).abs() <= 1e-5 * b.abs().max(1.0);
            assert!(
                near(lossy.0, r[4]) && near(lossy.1, r[5]),
                "step {step}, robot {}: drawn {lossy:?}, CSV {r:?}",
                r[1]
            );
            assert!(
                near(ideal.0, r[2]) && near(ideal.1, r[3]),
                "step {step}, robot {}: drawn {ideal:?}, CSV {r:?}",
                r[1]
            );
        }
        let label = v["label"].as_str().unwrap();
        assert!(label.starts_with(&format!("step {step} (t = ")), "{label}");
        let l: f64 = at.iter().map(|r| (r[2] - r[4]).hypot(r[3] - r[5])).sum::<f64>() / 10.0;
        let shown: f64 = label.split("l_α = ").nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
        assert!((shown - l).abs() <= 1e-3 * l.max(1e-6), "{label}: l_α from the CSV is {l}");
        let shot = d.join(format!("step{step}.png"));
        let o = run(&[format!("--screenshot={}", shot.display())]);
        assert!(shot.is_file(), "no screenshot: {}", stderr(&o));
        shots.push(fs::read(&shot).unwrap());
    }
    assert_ne!(shots[0], shots[1], "the swarm drawn at step 0 and step 150 looks the same");
}
