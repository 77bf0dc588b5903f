//! Beyond the paper: bursty loss, sensor noise, a conceal horizon and a finite range, each
//! against a closed form or a limiting case.

mod common;
use common::swarmplc;

use std::fs;

use swarmplc::engine::reference::run_chunk;
use swarmplc::model::channel::{channel_step, ChannelModel};
use swarmplc::model::outcome::TrialResult;
use swarmplc::model::plan::Plan;
use swarmplc::model::real::Precision;
use swarmplc::model::rng::{self, key_of};
use swarmplc::spec::Experiment;

fn exp(text: &str) -> Experiment {
    Experiment::parse(text, "test", "test").unwrap()
}

fn run(text: &str, trials: u64) -> (Plan, Vec<TrialResult>) {
    let plan = exp(text).plan();
    let r = run_chunk(&plan, Precision::F64, 0..trials).unwrap();
    (plan, r)
}

#[test]
fn a_horizon_of_zero_turns_every_history_scheme_into_hold() {
    let base = "trials = 8\n[swarm]\nsteps = 80\n[channel]\nalpha = [0.5]\n";
    let (_, zoh) = run(&format!("schemes = [\"zoh\"]\n{base}"), 8);
    for s in ["linear", "ee", "eef", "eeef"] {
        let (_, held) = run(
            &format!(
                "trials = 8\nschemes = [\"{s}\"]\n[swarm]\nsteps = 80\nconceal_horizon = 0\n[channel]\nalpha = [0.5]\n"
            ),
            8,
        );
        assert_eq!(held, zoh, "{s} with horizon 0 is zero-order hold");
        let (_, free) = run(&format!("schemes = [\"{s}\"]\n{base}"), 8);
        assert_ne!(free, zoh, "{s} without a horizon is not");
    }
    // A horizon longer than any run of losses changes nothing.
    let (_, long) = run(
        "schemes = [\"eef\"]\ntrials = 8\n[swarm]\nsteps = 80\nconceal_horizon = 1000\n[channel]\nalpha = [0.5]\n",
        8,
    );
    let (_, none) = run(&format!("schemes = [\"eef\"]\n{base}"), 8);
    assert_eq!(long, none);
}

#[test]
fn range_limits() {
    let text = |range: &str| {
        format!("trials = 6\nschemes = [\"eef\"]\n[swarm]\nsteps = 50\n{range}\n[channel]\nalpha = [0.3]\n")
    };
    let (_, none) = run(&text(""), 6);
    let (_, huge) = run(&text("range = 1e9"), 6);
    assert_eq!(huge, none, "a range beyond every distance is no range");
    // Below the minimum separation nobody hears anybody: nobody moves, nothing is drawn.
    let (_, deaf) = run(&text("range = 0.05"), 6);
    for t in &deaf {
        let c = &t.cells[0];
        assert!(c.l.iter().all(|&l| l == 0.0));
        assert!(c.form_err.windows(2).all(|w| w[0] == w[1]), "the formation never changes");
        assert_eq!((c.packets, c.lost_total()), (0, 0));
    }
    // In between: fewer packets than robot pairs, still lost at about α.
    let (_, mid) = run(&text("range = 2.0"), 6);
    let (packets, lost): (u64, u64) =
        mid.iter().map(|t| (t.cells[0].packets, t.cells[0].lost_total())).fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    assert!(packets > 0 && packets < 6 * 49 * 90, "{packets}");
    let p = lost as f64 / packets as f64;
    assert!((p - 0.3).abs() < 4.0 * (0.21 / packets as f64).sqrt(), "{p}");
}

/// The noise is computed from + − × ÷ √ alone (so the GPU can give the same bits); against
/// Box–Muller with the library's ln, cos and sin it agrees to the precision of the float.
#[test]
fn sensor_noise_is_box_muller_to_the_float_precision() {
    let key = key_of(11);
    let (mut worst64, mut worst32) = (0f64, 0f64);
    for k in 0..100_000u32 {
        let w = rng::philox4x32_10([k, 3, 1, rng::NOISE_STREAM_C3 + 2], key);
        let u1 = (rng::bits24(w[0]) as f64 + 1.0) / 16_777_216.0;
        let (r, th) = ((-2.0 * u1.ln()).sqrt(), std::f64::consts::TAU * rng::uniform24(w[1]));
        let want = (r * th.cos(), r * th.sin());
        let got64 = rng::noise_pair::<f64>(key, k, 3, 1, 2);
        let got32 = rng::noise_pair::<f32>(key, k, 3, 1, 2);
        let scale = r.max(1.0);
        worst64 = worst64.max((got64.0 - want.0).abs().max((got64.1 - want.1).abs()) / scale);
        worst32 = worst32.max((got32.0 as f64 - want.0).abs().max((got32.1 as f64 - want.1).abs()) / scale);
    }
    assert!(worst64 < 1e-7, "f64 noise off Box–Muller by {worst64:e}");
    assert!(worst32 < 2e-6, "f32 noise off Box–Muller by {worst32:e}");
}

#[test]
fn sensor_noise_is_standard_normal_and_reaches_the_swarm() {
    let key = key_of(5);
    let n = 200_000;
    let (mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        let (x, y) = rng::noise_pair::<f64>(key, k / 1000, k % 1000, 3, 7);
        (sx, sy, sxx, syy, sxy) = (sx + x, sy + y, sxx + x * x, syy + y * y, sxy + x * y);
    }
    let nf = n as f64;
    let tol = 4.0 / nf.sqrt();
    assert!((sx / nf).abs() < tol && (sy / nf).abs() < tol, "means");
    assert!(
        (sxx / nf - 1.0).abs() < 4.0 * (2.0 / nf).sqrt() && (syy / nf - 1.0).abs() < 4.0 * (2.0 / nf).sqrt(),
        "variances"
    );
    assert!((sxy / nf).abs() < tol, "independent coordinates");
    // Without loss, noise alone moves the swarm off its ideal twin, more for more noise.
    let l_mean = |noise: f64| {
        let (_, r) = run(
            &format!(
                "trials = 10\nschemes = [\"zoh\"]\n[swarm]\nsteps = 60\n[channel]\nalpha = [0.0]\nnoise = {noise}\n"
            ),
            10,
        );
        r.iter().map(|t| t.cells[0].l[1..].iter().sum::<f64>() / 60.0).sum::<f64>() / 10.0
    };
    let (quiet, some, more) = (l_mean(0.0), l_mean(0.01), l_mean(0.05));
    assert_eq!(quiet, 0.0);
    assert!(0.0 < some && some < more, "{some} {more}");
}

/// The two-state chain of the given thresholds, run directly: loss fraction and mean burst.
/// The engines' `channel_step` on the model's chain loses the same packets.
fn chain(alpha: f64, burst: f64, steps: u32) -> (f64, f64) {
    let start = rng::loss_threshold(alpha);
    let model = ChannelModel::GilbertElliott { burst };
    let thresholds = model.thresholds(alpha, start);
    let [_, recover, fall] = thresholds;
    let key = key_of(9);
    let (mut lost, mut bursts, mut total) = (0u64, 0u64, 0u64);
    for link in 0..200u32 {
        let mut bad: Option<bool> = None;
        let mut state = 0u32;
        for s in 1..steps {
            let bits = rng::bits24(rng::loss_words(key, link, s, 0, 0)[0]);
            let now = match bad {
                None => bits < start,
                Some(true) => bits >= recover,
                Some(false) => bits < fall,
            };
            assert_eq!(channel_step(model.chain(), &thresholds, &mut state, bits, true), now);
            if now && bad != Some(true) {
                bursts += 1;
            }
            lost += now as u64;
            total += 1;
            bad = Some(now);
        }
    }
    (lost as f64 / total as f64, lost as f64 / bursts as f64)
}

#[test]
fn gilbert_elliott_thresholds_give_the_mean_loss_and_burst_length() {
    for (alpha, burst) in [(0.2, 4.0), (0.5, 3.0), (0.1, 1.5)] {
        let (loss, mean_burst) = chain(alpha, burst, 5000);
        assert!((loss - alpha).abs() < 0.02 * alpha.max(0.1) * 4.0, "α {alpha} L {burst}: loss {loss}");
        assert!((mean_burst / burst - 1.0).abs() < 0.03, "α {alpha} L {burst}: burst {mean_burst}");
    }
    // L = 1/(1 − α) makes the chain memoryless: bursts as independent losses have them.
    let (loss, mean_burst) = chain(0.2, 1.25, 5000);
    assert!((loss - 0.2).abs() < 0.005 && (mean_burst - 1.25).abs() < 0.02);
}

#[test]
fn the_engine_loses_at_the_mean_rate_on_a_bursty_channel() {
    let (_, r) = run(
        "trials = 30\nschemes = [\"zoh\"]\n[channel]\nmodel = \"gilbert-elliott\"\nalpha = [0.2]\nburst = 4.0\n",
        30,
    );
    let (lost, packets): (u64, u64) =
        r.iter().map(|t| (t.cells[0].lost_total(), t.cells[0].packets)).fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let p = lost as f64 / packets as f64;
    assert!((p - 0.2).abs() < 0.01, "{p}");
    // The same α with independent losses loses as many packets but in other places.
    let (_, b) = run("trials = 30\nschemes = [\"zoh\"]\n[channel]\nalpha = [0.2]\n", 30);
    assert_ne!(b[0].cells[0].lost, r[0].cells[0].lost);
}

#[test]
fn bad_extension_settings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (toml, words) in [
        ("[channel]\nburst = 3.0\n", "channel.burst is for model = \"gilbert-elliott\""),
        ("[channel]\nmodel = \"gilbert-elliott\"\n", "channel.burst is missing"),
        ("[channel]\nmodel = \"gilbert-elliott\"\nburst = 0.5\n", "channel.burst = 0.5 is out of range"),
        (
            "[channel]\nmodel = \"gilbert-elliott\"\nburst = 2.0\nalpha = [0.2, 0.9]\n",
            "channel.alpha[1] = 0.9 needs channel.burst ≥ 9",
        ),
        ("[channel]\nnoise = -0.1\n", "channel.noise = -0.1"),
        ("[channel]\nmodel = \"markov\"\n", "markov"),
        ("[swarm]\nconceal_horizon = -1\n", "swarm.conceal_horizon = -1"),
        ("[swarm]\nrange = 0.0\n", "swarm.range = 0"),
    ] {
        fs::write(dir.path().join("e.toml"), toml).unwrap();
        let o = swarmplc(dir.path(), &["run", "e.toml", "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{toml}: {err}");
        assert!(err.lines().next().unwrap_or("").contains(words), "{toml}: {err}");
        assert!(!dir.path().join("results").exists());
    }
}

#[test]
fn every_shipped_experiment_parses_and_is_in_the_readme() {
    let readme = fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let mut n = 0;
    for entry in fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Experiment::load(&path, &[]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let name = path.file_name().unwrap().to_string_lossy();
            assert!(readme.contains(&format!("| `{name}` |")), "README.md's table of experiments lacks {name}");
            n += 1;
        }
    }
    assert_eq!(n, 11);
}
