//! `swarmplc bench`: robot-steps per second on the paper configuration (n = 10, 210 steps, the
//! ideal twin plus one lossy cell at α = 0.2), for several batch sizes and both engines side by
//! side, no files written; with `--robots`, the same against the swarm's size. A robot-step is
//! one robot's whole update in one run.

use crate::engine::Engine;
use crate::model::conceal::LinkMemory;
use crate::model::params::{Consts, SwarmParams};
use crate::model::real::{Precision, Real};
use crate::model::scheme::{with_memory, Scheme};
use crate::report::cost::{self, SchemeCost};
use crate::report::figures::Named;
use crate::report::plot::{style_of, Figure, Look, Panel, Series};
use crate::report::tables::{read_all, GroupKey, Layout, Record, SummaryRow};
use crate::report::{figure_files, OutFile, ReportChoices};
use crate::run::rebuild::{add_files, rebuild, COST_FIGURE};
use crate::run::runner::{run_chunks, RunOptions};
use crate::spec::schemes::to_toml;
use crate::spec::Experiment;
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The swarm of the paper, which `bench` times unless `--robots` says otherwise.
pub const PAPER_ROBOTS: usize = 10;

/// The benchmark's experiment: the paper's swarm of `robots`, `scheme` at α = 0.2.
pub fn bench_experiment(trials: u64, scheme: Scheme, robots: usize) -> Experiment {
    let mut text = format!(
        "name = \"bench\"\ntrials = {trials}\nseed = 1\nschemes = [\"{scheme}\"]\n[swarm]\nrobots = {robots}\n[channel]\nalpha = [0.2]\n"
    );
    if scheme.program().is_some() {
        let tables = toml::Table::from_iter([("scheme".to_string(), toml::Value::Table(to_toml(&[scheme])))]);
        text += &toml::to_string(&tables).expect("a scheme's table is TOML");
    }
    Experiment::parse(&text, "bench", "bench").expect("the bench experiment is valid")
}

/// The best of `repeat` runs of one batch size on one engine.
#[derive(Clone, Debug)]
pub struct BenchRow {
    pub engine: &'static str,
    pub trials: u64,
    pub robot_steps: u64,
    pub best_s: f64,
    pub upload_s: f64,
    pub compute_s: f64,
    pub readback_s: f64,
    /// The kernels' time by timestamp queries, where the adapter has them.
    pub kernel_s: Option<f64>,
}

impl BenchRow {
    pub fn rate(&self) -> f64 {
        self.robot_steps as f64 / self.best_s
    }
}

pub fn bench(
    engine: &Engine,
    exp: &Experiment,
    precision: Precision,
    opts: &RunOptions,
    repeat: usize,
) -> Result<BenchRow> {
    let plan = exp.plan();
    let mut best: Option<BenchRow> = None;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let mut checksum = 0.0;
        let info = run_chunks(engine, &plan, plan.trials.start, precision, opts, |trials| {
            // Touch the results so the work cannot be skipped.
            checksum += trials.iter().map(|t| t.cells[0].l.last().copied().unwrap_or(0.0)).sum::<f64>();
            Ok(())
        })?;
        std::hint::black_box(checksum);
        let row = BenchRow {
            engine: engine.label(),
            trials: exp.trials,
            robot_steps: exp.robot_steps(),
            best_s: start.elapsed().as_secs_f64(),
            upload_s: info.gpu_upload_s,
            compute_s: info.gpu_compute_s,
            readback_s: info.gpu_readback_s,
            kernel_s: info.gpu_kernel_s,
        };
        if best.as_ref().is_none_or(|b| row.best_s < b.best_s) {
            best = Some(row);
        }
    }
    Ok(best.expect("at least one repetition"))
}

/// One engine at one swarm size (`bench --robots`).
#[derive(Clone, Debug)]
pub struct SizeRow {
    pub robots: usize,
    pub row: BenchRow,
    /// Trials the engine runs at once (its threads × its lanes, at most the trials).
    pub in_flight: u64,
    /// The most heap bytes the run held at once beyond what was live before it (`heap`);
    /// None where the counting allocator is not installed, and for the GPU engine (whose
    /// trials live in device memory).
    pub peak_bytes: Option<u64>,
}

impl SizeRow {
    /// Wall-clock nanoseconds per link update (one robot's view of one other robot).
    pub fn ns_per_link(&self) -> f64 {
        1e9 / (self.row.rate() * (self.robots - 1) as f64)
    }

    pub fn bytes_per_trial(&self) -> Option<f64> {
        self.peak_bytes.map(|b| b as f64 / self.in_flight as f64)
    }
}

/// Trials of the size sweep at n robots: `trials` at the paper's n, as many link updates at
/// every other n (∝ 1/n², a robot-step at n robots updates n − 1 links), and at least `least`.
pub fn trials_at(trials: u64, robots: usize, least: u64) -> u64 {
    let scaled = trials as f64 * (PAPER_ROBOTS as f64 / robots as f64).powi(2);
    (scaled.round() as u64).max(least).max(1)
}

/// Worker threads a CPU run uses.
pub fn threads(opts: &RunOptions) -> usize {
    opts.threads.unwrap_or_else(rayon::current_num_threads)
}

/// Trials a CPU engine runs at once: its threads × its lanes (one lane a thread counted for the
/// GPU, whose trials live in its own memory and have no heap figure).
pub fn in_flight(engine: &Engine, precision: Precision, opts: &RunOptions) -> u64 {
    let lanes = match engine {
        Engine::Cpu(c) => c.lanes(precision),
        Engine::Gpu(_) => 1,
    };
    (threads(opts) * lanes) as u64
}

/// `bench` of one engine at one size, with the memory it took.
pub fn bench_size(
    engine: &Engine,
    exp: &Experiment,
    robots: usize,
    precision: Precision,
    opts: &RunOptions,
    repeat: usize,
) -> Result<SizeRow> {
    let (row, peak_bytes) = crate::heap::peak_since(|| bench(engine, exp, precision, opts, repeat));
    let row = row?;
    let peak_bytes = peak_bytes.filter(|_| matches!(engine, Engine::Cpu(_)));
    Ok(SizeRow { robots, in_flight: in_flight(engine, precision, opts).min(exp.trials), peak_bytes, row })
}

/// `cost_vs_robots.csv` and `fig_cost_vs_robots` (SVG, PNG, PDF) of a size sweep.
pub fn size_files(rows: &[SizeRow], note: &str) -> Result<Vec<OutFile>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "engine",
        "robots",
        "trials",
        "robot_steps",
        "wall_s",
        "robot_steps_per_s",
        "ns_per_link",
        "peak_mib",
        "mib_per_trial",
    ])?;
    let mib = |b: Option<f64>| b.map_or(String::new(), |b| format!("{:.3}", b / 1048576.0));
    for r in rows {
        w.write_record([
            r.row.engine.to_string(),
            r.robots.to_string(),
            r.row.trials.to_string(),
            r.row.robot_steps.to_string(),
            r.row.best_s.to_string(),
            format!("{:.4e}", r.row.rate()),
            format!("{:.3}", r.ns_per_link()),
            mib(r.peak_bytes.map(|b| b as f64)),
            mib(r.bytes_per_trial()),
        ])?;
    }
    let csv = w.into_inner().map_err(|e| anyhow::anyhow!("writing cost_vs_robots.csv: {e}"))?;
    let mut engines: Vec<&str> = Vec::new();
    for r in rows {
        if !engines.contains(&r.row.engine) {
            engines.push(r.row.engine);
        }
    }
    let styles = [Scheme::Zoh, Scheme::Linear, Scheme::Ee];
    let panel = |title: &str, y: &str, value: &dyn Fn(&SizeRow) -> Option<f64>| {
        let series = engines
            .iter()
            .zip(styles.iter().cycle())
            .map(|(&e, &s)| Series {
                label: e.into(),
                style: style_of(s),
                points: rows
                    .iter()
                    .filter(|r| r.row.engine == e)
                    .filter_map(|r| Some((r.robots as f64, value(r)?)))
                    .collect(),
                band: Vec::new(),
            })
            .collect();
        Panel { x_log: true, ..Panel::lines(title, "robots n", y, series) }
    };
    let panels = vec![
        panel("Throughput", "robot-steps/s", &|r| Some(r.row.rate())),
        panel("Cost per link", "ns per link update", &|r| Some(r.ns_per_link())),
        panel("Memory", "MiB per trial in flight", &|r| r.bytes_per_trial().map(|b| b / 1048576.0)),
    ];
    let figure = Figure::grid("Cost against swarm size", panels, 3, note);
    let mut files =
        figure_files(&[Named { stem: SIZE_FIGURE.into(), figure, caption: String::new() }], Look::default())?;
    files.push(OutFile { name: SIZE_TABLE.into(), bytes: csv });
    Ok(files)
}

pub const SIZE_FIGURE: &str = "fig_cost_vs_robots";
pub const SIZE_TABLE: &str = "cost_vs_robots.csv";

/// Times `calls` concealments and as many arrivals per scheme, single threaded, on memories
/// that have seen eight samples of a converging motion.
pub fn scheme_costs(calls: usize) -> Vec<SchemeCost> {
    fn cost<R: Real, M: LinkMemory<R>>(calls: usize) -> (f64, f64) {
        let k = Consts::<R>::new(&SwarmParams::defaults(10));
        let x = |i: usize, t: usize| {
            R::c(0.5 + (i % 17) as f64 * 0.1 + 0.8f64.powi(t as i32) * (1.0 + (i % 5) as f64 * 0.3))
        };
        let memories: Vec<M> = (0..1024)
            .map(|i| {
                let mut m = M::start(x(i, 0), &k);
                (1..8).for_each(|t| {
                    m.advance(Some(x(i, t)), &k);
                });
                m
            })
            .collect();
        let time = |received: Option<R>| {
            let start = Instant::now();
            let mut acc = R::zero();
            for c in 0..calls {
                let mut m = std::hint::black_box(memories[c & 1023]);
                acc = acc + m.advance(received, &k);
            }
            std::hint::black_box(acc);
            start.elapsed().as_secs_f64() * 1e9 / calls as f64
        };
        (time(None), time(Some(R::c(1.0))))
    }
    Scheme::ALL
        .into_iter()
        .map(|s| {
            let (ns_conceal, ns_arrival) = with_memory!(s, f32, cost::<f32>(calls));
            SchemeCost { scheme: s, ns_conceal, ns_arrival, words_per_link: 2 * s.memory_words() }
        })
        .collect()
}

/// Cost against accuracy: one panel per α of the result folder `dir`, each scheme one point at
/// its nanoseconds per concealment and its mean l_mean there. Adds `fig_cost_vs_accuracy`
/// (SVG, PNG, PDF) and `cost.csv` to `dir`, rebuilds its report (whose cost claim now quotes
/// the measurement) and returns the figure's path.
pub fn write_cost_plot(dir: &Path, costs: &[SchemeCost]) -> Result<PathBuf> {
    add_files(dir, &[SummaryRow::FILE], |m| {
        let layout = Layout::of(&m.experiment);
        let summary: Vec<SummaryRow> =
            read_all(&dir.join(SummaryRow::FILE), &layout.sweep, layout.cells.iter().cloned())?;
        let panels = layout
            .groups
            .iter()
            .map(|g| {
                let series = costs
                    .iter()
                    .filter_map(|c| {
                        let row = summary.iter().find(|r| GroupKey::of(&r.cell) == *g && r.cell.scheme == c.scheme)?;
                        let points = vec![(c.ns_conceal, row.l_mean.mean?)];
                        Some(Series {
                            label: c.scheme.name().into(),
                            style: style_of(c.scheme),
                            points,
                            band: Vec::new(),
                        })
                    })
                    .collect();
                let (x, y) = ("ns per concealment (f32, one core)", "mean l_mean (d_u)");
                Panel { scatter: true, ..Panel::lines(g.words(), x, y, series) }
            })
            .collect();
        let figure = Figure::grid(
            "Cost against accuracy",
            panels,
            3,
            "Each point is a scheme: further left is cheaper, lower is closer to the lossless swarm.",
        );
        let mut files =
            figure_files(&[Named { stem: COST_FIGURE.into(), figure, caption: String::new() }], m.report.look)?;
        files.push(OutFile { name: cost::FILE.into(), bytes: cost::to_csv(costs)? });
        Ok(files)
    })?;
    rebuild(dir, ReportChoices::default())?;
    Ok(dir.join(format!("{COST_FIGURE}.svg")))
}
